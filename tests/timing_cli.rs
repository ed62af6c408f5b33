//! `innermouth timing` through the real binary: speech made by espeak-ng
//! (installed by scripts/deps.sh), a transcript, and the bad inputs.

mod common;

use std::path::Path;
use std::process::Command;

use assert_cmd::prelude::*;

fn speak(text: &str, out: &Path) -> bool {
    let ok = Command::new("espeak-ng")
        .args(["-v", "en-us", "-s", "140", "-w"])
        .arg(out)
        .arg(text)
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        common::skip("espeak-ng is not installed (scripts/deps.sh installs it)");
    }
    ok
}

fn timing() -> Command {
    Command::cargo_bin("innermouth").unwrap()
}

#[test]
fn aligns_a_spoken_sentence_into_a_textgrid_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let wav = dir.path().join("book.wav");
    if !speak("I take a yellow book and", &wav) {
        return;
    }
    let tg = dir.path().join("book.TextGrid");
    let out = timing()
        .arg("timing")
        .arg(&wav)
        .args(["--transcript", "I take a yellow book and", "--out"])
        .arg(&tg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&tg).unwrap();
    for w in ["\"I\"", "\"take\"", "\"yellow\"", "\"book\"", "\"and\""] {
        assert!(text.contains(w), "{w} in\n{text}");
    }
    assert!(text.contains("name = \"phones\"") && text.contains("\"Y\""));
    let timeline = innermouth::timing::load(&tg, innermouth::timing::Format::Auto, 30.0).unwrap();
    assert!(timeline.syllables.len() >= 6, "{:?}", timeline.syllables);
    let json = dir.path().join("book.json");
    let out = timing()
        .arg("timing")
        .arg(&wav)
        .arg("--out")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["mode"], "recognised");
    assert!(v["phones"].as_array().unwrap().len() > 5);
}

/// Slow synthetic speech with gaps between the words (as the README demo
/// speaks its sentence): every aligned word lies on its own speech, and no
/// stretch of speech is left as silence between words. Synthetic vowels
/// can score worse under the transcript's phones than under silence; the
/// alignment used to squeeze "take" into its burst and call its vowel
/// silence, and put "a" into the pause after it.
#[test]
fn every_word_of_slow_speech_lies_on_its_speech() {
    let dir = tempfile::tempdir().unwrap();
    let wav = dir.path().join("slow.wav");
    let sentence = "I take a yellow book and";
    let ok = Command::new("espeak-ng")
        .args(["-v", "en-us", "-s", "100", "-g", "8", "-w"])
        .arg(&wav)
        .arg(sentence)
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        common::skip("espeak-ng is not installed (scripts/deps.sh installs it)");
        return;
    }
    let audio = innermouth::video::audio::read(&wav).unwrap();
    let mut engine = innermouth::timing::speech::Engine::new().unwrap();
    let transcript = innermouth::timing::speech::Transcript::parse(sentence, "test").unwrap();
    let timing = engine
        .align(&audio.samples, &transcript, &mut |_, _| {})
        .unwrap();
    // Loud 10 ms frames: within 25 dB of the loudest (espeak's pauses are
    // digital silence).
    let level: Vec<f64> = audio
        .samples
        .chunks(160)
        .map(|c| {
            let e = c.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>() / c.len() as f64;
            10.0 * (e + 1.0).log10()
        })
        .collect();
    let top = level.iter().copied().fold(0.0, f64::max);
    let loud: Vec<bool> = level.iter().map(|&l| l > top - 25.0).collect();
    let loud_share = |s: u32, e: u32| {
        let r = (s as usize).min(loud.len())..(e as usize).min(loud.len());
        let n = r.len().max(1);
        r.filter(|&t| loud[t]).count() as f64 / n as f64
    };
    assert_eq!(timing.words.len(), 6, "{:?}", timing.words);
    let speech_frames = loud.iter().filter(|&&l| l).count() as u32;
    let mut covered = 0;
    for w in &timing.words {
        let share = loud_share(w.start, w.end);
        assert!(
            share > 0.6,
            "{} at {}..{} is {:.0} % speech: {:?}",
            w.word,
            w.start,
            w.end,
            100.0 * share,
            timing.words
        );
        covered += (w.start..w.end.min(loud.len() as u32))
            .filter(|&t| loud[t as usize])
            .count() as u32;
    }
    assert!(
        f64::from(covered) > 0.85 * f64::from(speech_frames),
        "the words cover {covered} of {speech_frames} speech frames: {:?}",
        timing.words
    );
}

#[test]
fn bad_inputs_get_clear_messages() {
    let dir = tempfile::tempdir().unwrap();
    let wav = dir.path().join("s.wav");
    if !speak("I take a yellow book", &wav) {
        return;
    }
    let out_path = dir.path().join("o.TextGrid");
    // Words outside the dictionary are named.
    let out = timing()
        .arg("timing")
        .arg(&wav)
        .args(["--transcript", "I take a yellow zorblaxt", "--out"])
        .arg(&out_path)
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("zorblaxt"), "{err}");
    // An empty transcript.
    let out = timing()
        .arg("timing")
        .arg(&wav)
        .args(["--transcript", " ... ", "--out"])
        .arg(&out_path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("transcript"));
    // Unreadable audio names the file.
    let junk = dir.path().join("junk.wav");
    std::fs::write(&junk, b"not audio at all").unwrap();
    let out = timing()
        .arg("timing")
        .arg(&junk)
        .arg("--out")
        .arg(&out_path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("junk.wav"));
    // The output may not be the input.
    let out = timing()
        .arg("timing")
        .arg(&wav)
        .arg("--out")
        .arg(&wav)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(std::fs::metadata(&wav).unwrap().len() > 1000, "input kept");
}

#[test]
fn a_transcript_that_does_not_match_is_reported_with_its_stretch() {
    let dir = tempfile::tempdir().unwrap();
    let wav = dir.path().join("m.wav");
    if !speak(
        "I take a yellow book and read it slowly by the window every morning",
        &wav,
    ) {
        return;
    }
    let out = timing()
        .arg("timing")
        .arg(&wav)
        .args([
            "--transcript",
            "I take a yellow book and sing songs about purple elephants tonight",
            "--out",
        ])
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not match the speech at"), "{err}");
}

/// `apply --timing auto` runs on a clip's own audio, and tells a video
/// without audio or with silence only from one with speech.
#[test]
fn apply_finds_the_timing_in_the_videos_own_audio() {
    let (Some(clip), Some(teeth)) = (
        common::shared("data/talking/hdtf_rd_radio2.mp4"),
        common::shared("data/teeth/lacamoire_smile.jpg"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    // 3 s of the HDTF clip with its speech, the same without audio, and the
    // same with a silent track.
    let clip = clip.to_string_lossy().into_owned();
    common::ffmpeg(&[
        "-i",
        &clip,
        "-t",
        "3",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-c:a",
        "aac",
        &p("speech.mp4"),
    ]);
    common::ffmpeg(&[
        "-i",
        &p("speech.mp4"),
        "-an",
        "-c:v",
        "copy",
        &p("mute.mp4"),
    ]);
    common::ffmpeg(&[
        "-i",
        &p("mute.mp4"),
        "-f",
        "lavfi",
        "-i",
        "anullsrc=r=16000:cl=mono",
        "-shortest",
        "-c:v",
        "copy",
        "-c:a",
        "aac",
        &p("silent.mp4"),
    ]);
    let run = |video: &str| {
        let out = timing()
            .args(["apply", "--timing", "auto", "--video", video, "--teeth"])
            .arg(&teeth)
            .args(["--out", &p("out.mp4")])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{video}: {text}");
        let tongue: u32 = text
            .split(" with a tongue")
            .next()
            .and_then(|s| s.rsplit(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no tongue count in {text}"));
        (tongue, text)
    };
    let (tongue, _) = run(&p("speech.mp4"));
    assert!(
        tongue >= 20,
        "{tongue} of 75 frames with a tongue from the speech"
    );
    let (tongue, text) = run(&p("mute.mp4"));
    assert_eq!(tongue, 0);
    assert!(text.contains("mute.mp4 has no audio track"), "{text}");
    let (tongue, text) = run(&p("silent.mp4"));
    assert_eq!(tongue, 0);
    assert!(
        text.contains("the audio track of") && text.contains("is silent"),
        "{text}"
    );
}
