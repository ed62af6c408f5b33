//! `innermouth empty`: a real video with its inner mouth emptied.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use innermouth::pipeline::empty;

use crate::progress::FrameBar;

/// `innermouth empty`.
#[derive(Debug, Args)]
pub struct EmptyArgs {
    /// The real talking video.
    #[arg(long)]
    pub video: PathBuf,
    /// The output video.
    #[arg(long)]
    pub out: PathBuf,
    /// The dlib 68-point model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub face: crate::args::FaceArg,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: EmptyArgs) -> anyhow::Result<()> {
    let bar = FrameBar::new("empty", a.quiet);
    let face = a.face.choice()?;
    let (n, missing) = empty::run(&a.video, &a.out, a.model.as_deref(), face, &mut |p| {
        bar.update(p)
    })
    .with_context(|| format!("emptying the mouth of {}", a.video.display()))?;
    bar.finish();
    if missing > 0 {
        eprintln!("no face in {missing} of {n} frames (passed through untouched)");
    }
    if !a.quiet {
        eprintln!("wrote {} ({n} frames)", a.out.display());
    }
    Ok(())
}
