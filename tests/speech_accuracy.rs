//! Accuracy of the speech timing against real references: the six
//! `speech/*.align.json` clips (with their words as transcripts, and
//! without) and the four StyleTalk clips (per-frame phonemes, without a
//! transcript). Prints the table; asserts floors the engine reaches on
//! every clip.

mod common;

use innermouth::timing::speech::score::{
    agreement, plan_agreement, read_align_json, read_phoneme_ids, Agreement, PlanAgreement,
};
use innermouth::timing::speech::{Engine, Transcript};

/// Floors on every clip (the aim is 0.80 / 0.88 with a
/// transcript and 0.55 / 0.75 without; these are what is reached).
const ALIGNED_PHONE: f64 = 0.70;
const ALIGNED_CLASS: f64 = 0.75;
const RECOGNISED_PHONE: f64 = 0.40;
const RECOGNISED_CLASS: f64 = 0.62;

fn row(name: &str, mode: &str, a: &Agreement, p: &PlanAgreement) -> String {
    format!(
        "| {name} | {mode} | {:.3} | {:.3} | {:.3} | {:.3} | {}/{} |",
        a.phone, a.class, p.frames, p.grouped, p.hyp_groups, p.reference_groups
    )
}

#[test]
fn speech_timing_agrees_with_the_references() {
    let Some(speech) = common::shared("data/speech") else {
        return;
    };
    let Some(talking) = common::shared("data/talking") else {
        return;
    };
    let mut engine = Engine::new().expect("speech model (scripts/deps.sh installs it)");
    let mut names: Vec<_> = std::fs::read_dir(&speech)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".align.json"))
        .collect();
    names.sort();
    assert_eq!(
        names.len(),
        6,
        "six reference clips in {}",
        speech.display()
    );
    let mut table = vec![
        "| clip | mode | phone | class | plan (same group) | plan (grouped) | groups |".to_string(),
        "|---|---|---:|---:|---:|---:|---:|".to_string(),
    ];
    let mut failures = Vec::new();
    let mut check = |name: &str, mode: &str, a: &Agreement, phone: f64, class: f64| {
        if a.phone < phone || a.class < class {
            failures.push(format!(
                "{name} {mode}: phone {:.3} (floor {phone}), class {:.3} (floor {class})",
                a.phone, a.class
            ));
        }
    };
    for p in &names {
        let reference = read_align_json(p).unwrap();
        let wav = std::path::PathBuf::from(p.to_string_lossy().replace(".align.json", ".wav"));
        let name = wav.file_stem().unwrap().to_string_lossy().into_owned();
        let audio = innermouth::video::audio::read(&wav).unwrap();
        let transcript = Transcript::parse(&reference.words.join(" "), "reference").unwrap();
        let al = engine
            .align(&audio.samples, &transcript, &mut |_, _| {})
            .unwrap();
        let (a, pa) = (
            agreement(&reference.frames, &al.frame_phones()),
            plan_agreement(&reference.frames, &al.frame_phones()),
        );
        table.push(row(&name, "transcript", &a, &pa));
        check(&name, "transcript", &a, ALIGNED_PHONE, ALIGNED_CLASS);
        let rec = engine.recognise(&audio.samples, &mut |_, _| {}).unwrap();
        let (a, pa) = (
            agreement(&reference.frames, &rec.frame_phones()),
            plan_agreement(&reference.frames, &rec.frame_phones()),
        );
        table.push(row(&name, "no transcript", &a, &pa));
        check(
            &name,
            "no transcript",
            &a,
            RECOGNISED_PHONE,
            RECOGNISED_CLASS,
        );
    }
    for name in ["sty_li", "sty_ng", "sty_noem", "sty_reagan"] {
        let reference = read_phoneme_ids(
            &talking.join(format!("{name}.phonemes.json")),
            &talking.join("sty_phindex.json"),
            30.0,
        )
        .unwrap();
        let audio = innermouth::video::audio::read(&talking.join(format!("{name}.wav"))).unwrap();
        let rec = engine.recognise(&audio.samples, &mut |_, _| {}).unwrap();
        let (a, pa) = (
            agreement(&reference, &rec.frame_phones()),
            plan_agreement(&reference, &rec.frame_phones()),
        );
        table.push(row(name, "no transcript", &a, &pa));
        check(
            name,
            "no transcript",
            &a,
            RECOGNISED_PHONE,
            RECOGNISED_CLASS,
        );
    }
    println!("{}", table.join("\n"));
    assert!(failures.is_empty(), "below the floors: {failures:#?}");
}
