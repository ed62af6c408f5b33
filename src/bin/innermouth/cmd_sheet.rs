//! `innermouth sheet`: a mouth contact sheet of a video.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use innermouth::pipeline::sheet::{self, SheetOptions};

use crate::progress::FrameBar;

/// `innermouth sheet`.
#[derive(Debug, Args)]
pub struct SheetArgs {
    /// The video (e.g. an `apply --side-by-side` output).
    pub video: PathBuf,
    /// The PNG to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Every n-th frame.
    #[arg(long, default_value_t = 10)]
    pub every: u64,
    /// Panels side by side in each frame (the face is found in the first).
    #[arg(long, default_value_t = 1)]
    pub panels: u32,
    /// At most this many rows.
    #[arg(long, default_value_t = 12)]
    pub rows: usize,
    /// Row height in px.
    #[arg(long, default_value_t = 160)]
    pub row_height: u32,
    /// The dlib 68-point model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: SheetArgs) -> anyhow::Result<()> {
    let opts = SheetOptions {
        every: a.every,
        panels: a.panels,
        max_rows: a.rows,
        row_height: a.row_height,
        ..SheetOptions::default()
    };
    let bar = FrameBar::new("sheet", a.quiet);
    let rows = sheet::run(&a.video, &a.out, &opts, a.model.as_deref(), &mut |p| {
        bar.update(p)
    })
    .with_context(|| format!("making a mouth sheet of {}", a.video.display()))?;
    bar.finish();
    if !a.quiet {
        eprintln!("wrote {} ({rows} rows)", a.out.display());
    }
    Ok(())
}
