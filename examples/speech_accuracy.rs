//! Speech timing accuracy on the shared references, with settings from the
//! environment (`SPEECH_<FIELD>=value`, e.g. `SPEECH_BIGRAM_WEIGHT=4`), for
//! tuning the engine: `cargo run --release --example speech_accuracy`.

use std::path::PathBuf;
use std::time::Instant;

use innermouth::timing::speech::score::{
    agreement, plan_agreement, read_align_json, read_phoneme_ids,
};
use innermouth::timing::speech::{Engine, Transcript};

fn env(name: &str, v: &mut f32) {
    if let Ok(s) = std::env::var(name) {
        *v = s.parse().expect(name);
    }
}

fn main() -> innermouth::Result<()> {
    let shared = std::env::var_os("INNERMOUTH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("../shared"))
        .join("data");
    let mut engine = Engine::new()?;
    let s = &mut engine.settings;
    env("SPEECH_ALIGN_BEAM", &mut s.align_beam);
    env("SPEECH_ACOUSTIC_SCALE", &mut s.acoustic_scale);
    env("SPEECH_SILENCE_LP", &mut s.silence_lp);
    env("SPEECH_BIGRAM_WEIGHT", &mut s.bigram_weight);
    env("SPEECH_PHONE_INSERTION", &mut s.phone_insertion);
    env("SPEECH_MISMATCH_NATS", &mut s.mismatch_nats);
    if let Ok(v) = std::env::var("SPEECH_DELAY_FRAMES") {
        s.delay_frames = v.parse().expect("SPEECH_DELAY_FRAMES");
    }
    eprintln!("{:?}", engine.settings);
    let mut names: Vec<PathBuf> = std::fs::read_dir(shared.join("speech"))
        .map_err(|e| innermouth::Error::io("listing", shared.join("speech"), e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".align.json"))
        .collect();
    names.sort();
    let mut total_audio = 0.0;
    let mut total_time = 0.0;
    let only_rec = std::env::var_os("SPEECH_ONLY_REC").is_some();
    for p in &names {
        let reference = read_align_json(p)?;
        let wav = PathBuf::from(p.to_string_lossy().replace(".align.json", ".wav"));
        let audio = innermouth::video::audio::read(&wav)?;
        let t0 = Instant::now();
        let rec = engine.recognise(&audio.samples, &mut |_, _| {})?;
        let tr = t0.elapsed().as_secs_f64();
        let ra = agreement(&reference.frames, &rec.frame_phones());
        let rp = plan_agreement(&reference.frames, &rec.frame_phones());
        let mut line = format!(
            "{:40} rec phone {:.3} class {:.3} plan {:.3} ({}/{}) {:.0}x",
            wav.file_name().unwrap().to_string_lossy(),
            ra.phone,
            ra.class,
            rp.frames,
            rp.hyp_groups,
            rp.reference_groups,
            audio.seconds() / tr
        );
        if !only_rec {
            let transcript = Transcript::parse(&reference.words.join(" "), "reference")?;
            let t1 = Instant::now();
            let al = engine.align(&audio.samples, &transcript, &mut |_, _| {})?;
            let ta = t1.elapsed().as_secs_f64();
            total_audio += audio.seconds();
            total_time += ta;
            let aa = agreement(&reference.frames, &al.frame_phones());
            let ap = plan_agreement(&reference.frames, &al.frame_phones());
            line += &format!(
                " | align phone {:.3} class {:.3} plan {:.3} ({}/{}) {:.0}x warn {}",
                aa.phone,
                aa.class,
                ap.frames,
                ap.hyp_groups,
                ap.reference_groups,
                audio.seconds() / ta,
                al.warnings.len()
            );
            if std::env::var_os("SPEECH_SHIFTS").is_some() {
                let h = al.frame_phones();
                let mut sh = String::new();
                for k in -6i32..=6 {
                    let shifted: Vec<_> = (0..h.len() as i32)
                        .map(|t| h.get((t + k).max(0) as usize).copied().flatten())
                        .collect();
                    sh += &format!(" {k}:{:.3}", agreement(&reference.frames, &shifted).phone);
                }
                eprintln!("  shifts{sh}");
                let mut conf: Vec<_> = aa.phone_confusion.iter().collect();
                conf.sort_by(|a, b| b.1.cmp(a.1));
                eprintln!("  confusions {:?}", &conf[..conf.len().min(8)]);
                eprintln!(
                    "  classes [reference][hypothesis] vowel visible consonant silence: {:?}",
                    aa.class_confusion
                );
            }
            for w in &al.warnings {
                eprintln!("  {w}");
            }
        }
        println!("{line}");
    }
    for name in ["sty_li", "sty_ng", "sty_noem", "sty_reagan"] {
        let t = shared.join("talking");
        let reference = read_phoneme_ids(
            &t.join(format!("{name}.phonemes.json")),
            &t.join("sty_phindex.json"),
            30.0,
        )?;
        let audio = innermouth::video::audio::read(&t.join(format!("{name}.wav")))?;
        let rec = engine.recognise(&audio.samples, &mut |_, _| {})?;
        let ra = agreement(&reference, &rec.frame_phones());
        let rp = plan_agreement(&reference, &rec.frame_phones());
        println!(
            "{name:40} rec phone {:.3} class {:.3} plan {:.3} ({}/{}) frames {} vs {}",
            ra.phone,
            ra.class,
            rp.frames,
            rp.hyp_groups,
            rp.reference_groups,
            reference.len(),
            rec.frames
        );
    }
    if total_time > 0.0 {
        println!("align speed {:.1}x real time", total_audio / total_time);
    }
    Ok(())
}
