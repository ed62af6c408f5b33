//! Measures the inner-lip opening per phoneme over talking clips with
//! per-frame phonemes (the StyleTalk clips), as the viseme table of
//! `innermouth animate` is set from:
//! `cargo run --release --example measure_openings -- CLIP.mp4 CLIP.phonemes.json ...`.

use std::path::Path;

use innermouth::animate::measure::{frame_phonemes, measure_clip, PhonemeOpenings};
use innermouth::face::DlibLandmarks;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() || args.len() % 2 != 0 {
        return Err("give pairs: CLIP.mp4 CLIP.phonemes.json ...".into());
    }
    let mut all = Vec::new();
    for pair in args.chunks(2) {
        let labels = frame_phonemes(Path::new(&pair[1]), None)?;
        let (shift, samples) =
            measure_clip(Path::new(&pair[0]), &labels, DlibLandmarks::new(None)?)?;
        eprintln!(
            "{}: {} phoneme runs, labels shifted {shift:+} frames",
            pair[0],
            samples.len()
        );
        println!(
            "## {}\n\n{}",
            pair[0],
            PhonemeOpenings::of(&samples).markdown()
        );
        all.push(samples);
    }
    println!(
        "## all clips\n\n{}",
        PhonemeOpenings::of_clips(&all).markdown()
    );
    Ok(())
}
