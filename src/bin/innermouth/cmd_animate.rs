//! `innermouth animate`: the built-in speech-animation generator.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use innermouth::pipeline::animate::{self, AnimateJob};
use innermouth::timing::Format;
use innermouth::video::FrameRate;

use crate::progress::FrameBar;

/// `innermouth animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// One frontal photo of the face (PNG/JPEG).
    #[arg(long)]
    pub photo: PathBuf,
    /// The timing file (sentence text, TextGrid, Rhubarb, Papagayo, ...).
    #[arg(long)]
    pub timing: PathBuf,
    /// Timing format (auto detects).
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// Frame rate of the animation.
    #[arg(long, default_value = "30")]
    pub fps: String,
    /// Number of frames (default: the timeline plus half a second).
    #[arg(long)]
    pub frames: Option<u32>,
    /// The output video (.mp4) or a folder for PNG frames.
    #[arg(long)]
    pub out: PathBuf,
    /// The dlib 68-point model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// How wide each phoneme opens the mouth, relative to the measured
    /// median speaker (1.5: a speaker who articulates clearly).
    #[arg(long, default_value_t = 1.0)]
    pub articulation: f32,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: AnimateArgs) -> anyhow::Result<()> {
    let rate = FrameRate::parse(&a.fps).with_context(|| format!("--fps {:?}", a.fps))?;
    let job = AnimateJob {
        photo: a.photo,
        timing: a.timing,
        format: Format::from_name(&a.format)?,
        rate,
        frames: a.frames,
        out: a.out.clone(),
        model: a.model,
        articulation: a.articulation,
    };
    let bar = FrameBar::new("animate", a.quiet);
    let r = animate::run(&job, &mut |p| bar.update(p)).context("speech animation")?;
    bar.finish();
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    if !a.quiet {
        eprintln!(
            "wrote {} ({} frames, {} phonemes)",
            a.out.display(),
            r.frames,
            r.phonemes
        );
    }
    Ok(())
}
