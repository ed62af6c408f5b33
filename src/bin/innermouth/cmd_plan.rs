//! `innermouth plan`: read a timing file, print the tongue plan, and
//! optionally write it as JSON (schema: `innermouth::tongue::plan`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use innermouth::phonetics::{Catalogue, NOMINAL_GROUP_IMAGES};
use innermouth::timing::{self, Format, LoadOptions};
use innermouth::tongue::TonguePlan;

/// Arguments of `innermouth plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The timing file (sentence text, TextGrid, Rhubarb, Papagayo,
    /// phoneme ids, GRID .align, timed words, transcript).
    #[arg(long)]
    pub timing: PathBuf,
    /// Its format: auto, sentence, textgrid, rhubarb-tsv, rhubarb-json,
    /// moho-dat, papagayo, phoneme-ids, grid-align, words, transcript.
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// Frames per second of the video.
    #[arg(long)]
    pub fps: f64,
    /// Number of frames of the video.
    #[arg(long)]
    pub frames: u32,
    /// Write the plan as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Id table for a per-frame phoneme id list (default: a phindex.json
    /// beside it, else StyleTalk's table).
    #[arg(long)]
    pub id_table: Option<PathBuf>,
    /// Frame rate of a MOHO .dat file (default: --fps).
    #[arg(long)]
    pub dat_fps: Option<f64>,
    /// Images per database group when planning without a database.
    #[arg(long, default_value_t = NOMINAL_GROUP_IMAGES)]
    pub db_images: u32,
}

/// Runs `innermouth plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<()> {
    let format = Format::from_name(&args.format)?;
    let opts = LoadOptions {
        fps: args.fps,
        id_table: args.id_table.clone(),
        dat_fps: args.dat_fps,
        frames: Some(args.frames),
    };
    let timeline = timing::load_with(&args.timing, format, &opts)
        .with_context(|| format!("reading timing {}", args.timing.display()))?;
    let catalogue = Catalogue::full(args.db_images);
    let plan =
        TonguePlan::new(&timeline, args.frames, &catalogue).context("planning the tongue")?;
    // Write through a handle so that a closed pipe is an error, not a panic.
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{}: {} syllables read as {}",
        args.timing.display(),
        timeline.syllables.len(),
        timeline.format.name()
    )?;
    write!(out, "{plan}")?;
    if let Some(json) = &args.json {
        let mut inputs = vec![args.timing.clone()];
        inputs.extend(args.id_table.clone());
        innermouth::output::ensure_not_input(json, &inputs)?;
        let text = plan.to_json();
        innermouth::output::write_atomic(json, format!("{text}\n").as_bytes())?;
        writeln!(out, "wrote {}", json.display())?;
    }
    Ok(())
}
