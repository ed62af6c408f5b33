//! `innermouth apply`: the filter.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use innermouth::pipeline::apply::{self, ApplyJob};
use innermouth::pipeline::settings::Preset;
use innermouth::timing::Format;

use crate::progress::FrameBar;

/// `innermouth apply`.
#[derive(Debug, Args)]
pub struct ApplyArgs {
    /// The speech animation to fix (any video ffmpeg reads).
    #[arg(long)]
    pub video: PathBuf,
    /// The syllable timing (sentence text, TextGrid, Rhubarb, Papagayo, ...),
    /// or `auto`: found in the video's own audio track (guided by
    /// `--transcript`); without it no tongue is inserted.
    #[arg(long, value_name = "FILE|auto")]
    pub timing: Option<PathBuf>,
    /// The words spoken (the text, or a file holding it), for `--timing
    /// auto`: forced alignment instead of phone recognition.
    #[arg(long, value_name = "TEXT|FILE")]
    pub transcript: Option<String>,
    /// Timing format.
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// The teeth: a frontal photo showing them, or a teeth database
    /// (`innermouth teeth build`). With `--face all`, once per face, left
    /// to right at the first frame showing them all.
    #[arg(long)]
    pub teeth: Vec<PathBuf>,
    /// With `--face all`, give every face the one `--teeth`.
    #[arg(long)]
    pub same_teeth: bool,
    #[command(flatten)]
    pub face: crate::args::FaceArg,
    /// The closed-mouth frame the teeth are anchored at (default: found).
    #[arg(long)]
    pub reference_frame: Option<usize>,
    /// The lip database (.imdb, `innermouth db lip build`); without it the
    /// mouth is not re-synthesised.
    #[arg(long)]
    pub lips: Option<PathBuf>,
    /// Leave this person's entries out of the lip database.
    #[arg(long)]
    pub exclude_person: Option<String>,
    /// A tongue database (.imdb); default: the built-in procedural tongue.
    #[arg(long)]
    pub tongue: Option<PathBuf>,
    /// Brightness of the tongue (1 = as built or captured).
    #[arg(long, default_value_t = 1.0)]
    pub tongue_brightness: f32,
    /// Hue turn of the tongue in degrees (negative: redder/purpler,
    /// positive: towards orange), built-in or database.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub tongue_hue: f32,
    /// The output video.
    #[arg(long)]
    pub out: PathBuf,
    /// Write input | output side by side.
    #[arg(long)]
    pub side_by_side: bool,
    /// `paper` (the paper's exact settings) or `default` (the improved
    /// filter: minimum-error seams, temporal coherence, boundary smoothing).
    #[arg(long, default_value = "default")]
    pub preset: String,
    /// Write each frame's layers and landmarks as PNG into this folder.
    #[arg(long)]
    pub debug: Option<PathBuf>,
    #[command(flatten)]
    pub filter: crate::args::FilterArgs,
    /// The dlib 68-point model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: ApplyArgs) -> anyhow::Result<()> {
    let mut overrides = a.filter.overrides()?;
    overrides.tongue_brightness = Some(a.tongue_brightness);
    overrides.tongue_hue = Some(a.tongue_hue);
    let settings = Preset::from_name(&a.preset)?.settings().with(&overrides);
    let mut job = ApplyJob::new(&a.video, &a.out)
        .format(Format::from_name(&a.format)?)
        .side_by_side(a.side_by_side)
        .settings(settings)
        .cancel(crate::cancel::flag());
    job.timing = a.timing;
    job.transcript = a.transcript;
    let mut teeth = a.teeth.into_iter();
    job.teeth = teeth.next();
    job.more_teeth = teeth.collect();
    job.same_teeth = a.same_teeth;
    job.face = a.face.choice()?;
    job.reference_frame = a.reference_frame;
    job.lips = a.lips;
    job.exclude_person = a.exclude_person;
    job.tongue = a.tongue;
    job.model = a.model;
    job.debug = a.debug;
    let bar = FrameBar::new("apply", a.quiet);
    let started = std::time::Instant::now();
    let r = apply::run(&job, &mut |p| bar.update(p))
        .with_context(|| format!("applying the filter to {}", a.video.display()))?;
    bar.finish();
    for n in &r.notes {
        eprintln!("note: {n}");
    }
    if !r.frames_without_face.is_empty() {
        eprintln!(
            "no face in {} of {} frames (passed through untouched)",
            r.frames_without_face.len(),
            r.frames
        );
    }
    {
        let processed: Vec<String> = r
            .frames_by_face
            .iter()
            .map(|(id, n)| format!("face {id} in {n} frames"))
            .collect();
        eprintln!(
            "faces: {} seen (at most {} in one frame); processed: {}",
            r.faces_seen,
            r.most_faces_in_a_frame,
            if processed.is_empty() {
                "none".to_string()
            } else {
                processed.join(", ")
            }
        );
    }
    if !a.quiet {
        let secs = started.elapsed().as_secs_f64();
        eprintln!(
            "wrote {} ({} frames, {} with teeth, {} with a tongue) in {secs:.1} s ({:.1} frames/s)",
            a.out.display(),
            r.frames,
            r.teeth_frames,
            r.tongue_frames,
            r.frames as f64 / secs.max(1e-9)
        );
        let per_frame: Vec<String> = r
            .times
            .stages()
            .iter()
            .skip(1)
            .filter(|(_, s)| *s > 0.0)
            .map(|(n, s)| format!("{n} {:.1}", s * 1e3 / r.frames.max(1) as f64))
            .collect();
        eprintln!(
            "set-up {:.1} s; per frame (ms): {}",
            r.times.setup,
            per_frame.join(", ")
        );
    }
    Ok(())
}
