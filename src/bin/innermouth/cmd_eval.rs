//! `innermouth eval`: the evaluation protocol on real talking videos.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use innermouth::eval::protocol::{self, EvalClip, EvalJob, LandmarkSource, Method};

use crate::progress::FrameBar;

/// `innermouth eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Real talking videos: each is emptied, re-generated and compared with
    /// its own frames.
    #[arg(required = true)]
    pub clips: Vec<PathBuf>,
    /// The face scored in each clip; with `all`, every face the clip's
    /// first 50 frames show, each as an entry of its own ("clip (face N)").
    #[command(flatten)]
    pub face: crate::args::FaceArg,
    /// The lip database (`innermouth db lip build ... --person NAME`); the
    /// entries of each clip's person are left out.
    #[arg(long)]
    pub lips: PathBuf,
    /// The person of each clip, in order (once per clip, or not at all to
    /// use the file stems); must match the lip database's person names.
    #[arg(long)]
    pub person: Vec<String>,
    /// A teeth photo per clip, in order (default: of the clip's widest
    /// inner-mouth openings after the evaluated frames, the frame showing
    /// the most teeth stands in for the user's photo).
    #[arg(long)]
    pub teeth: Vec<PathBuf>,
    /// A timing file per clip, in order (once per clip, or not at all):
    /// the filter methods then insert the tongue it plans, as `apply
    /// --timing` does (e.g. the per-frame phoneme ids of the StyleTalk
    /// clips, with the id table beside them). `auto` (once for all
    /// clips, or per clip): the timing is found in the clip's own audio
    /// track, guided by `--transcript`.
    #[arg(long, value_name = "FILE|auto")]
    pub timing: Vec<PathBuf>,
    /// The words spoken in each clip, in order (the text or a file
    /// holding it), for `--timing auto`.
    #[arg(long, value_name = "TEXT|FILE")]
    pub transcript: Vec<String>,
    /// Use at most N frames of each clip (from the start).
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,
    /// Methods, comma-separated: emptied, harmonic, telea, paper, default.
    #[arg(long, default_value = "emptied,harmonic,telea,paper,default")]
    pub methods: String,
    /// Give the filter the real frames' landmarks instead of tracking the
    /// emptied frames (an upper bound: perfect landmarks).
    #[arg(long)]
    pub real_landmarks: bool,
    /// Measure the teeth edges every N frames (the slowest measure).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub teeth_every: u32,
    /// Sampled frames per clip in the contact sheet.
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub sheet_rows: usize,
    /// The output folder: eval.json, eval.md, sheet.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write every evaluated frame's mouth box as PNG into this folder
    /// (real, emptied, the compared hole, each method's output), to score
    /// other tools on the same frames.
    #[arg(long, value_name = "DIR")]
    pub dump: Option<PathBuf>,
    /// The filter methods' settings, as `apply`'s.
    #[command(flatten)]
    pub filter: crate::args::FilterArgs,
    /// The dlib 68-point model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let n = a.clips.len();
    if !a.person.is_empty() && a.person.len() != n {
        anyhow::bail!(
            "{} --person names for {n} clips (give one per clip, in order, or none)",
            a.person.len()
        );
    }
    if !a.teeth.is_empty() && a.teeth.len() != n {
        anyhow::bail!(
            "{} --teeth photos for {n} clips (give one per clip, in order, or none)",
            a.teeth.len()
        );
    }
    let all_auto =
        a.timing.len() == 1 && innermouth::timing::speech::is_auto(&a.timing[0]) && n > 1;
    if !a.timing.is_empty() && a.timing.len() != n && !all_auto {
        anyhow::bail!(
            "{} --timing files for {n} clips (give one per clip, in order, or none)",
            a.timing.len()
        );
    }
    if a.frames == Some(0) {
        anyhow::bail!("--frames 0: give at least 1 frame per clip");
    }
    let clips = a
        .clips
        .iter()
        .enumerate()
        .map(|(i, v)| EvalClip {
            video: v.clone(),
            person: a.person.get(i).cloned().unwrap_or_else(|| {
                v.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| format!("person{i}"))
            }),
            teeth: a.teeth.get(i).cloned(),
            timing: if all_auto {
                a.timing.first().cloned()
            } else {
                a.timing.get(i).cloned()
            },
            transcript: a.transcript.get(i).cloned(),
        })
        .collect();
    let job = EvalJob {
        clips,
        lips: a.lips.clone(),
        methods: Method::parse_list(&a.methods)?,
        max_frames: a.frames,
        landmarks: if a.real_landmarks {
            LandmarkSource::Real
        } else {
            LandmarkSource::Emptied
        },
        teeth_every: a.teeth_every.max(1),
        sheet_rows: a.sheet_rows,
        model: a.model,
        overrides: a.filter.overrides()?,
        dump: a.dump.clone(),
        cancel: Some(crate::cancel::flag()),
        face: a.face.choice()?,
    };
    let started = std::time::Instant::now();
    let mut bar: Option<(usize, FrameBar)> = None;
    let report = protocol::run(&job, &mut |ci, p| {
        if bar.as_ref().map_or(true, |(c, _)| *c != ci) {
            if let Some((_, b)) = &bar {
                b.finish();
            }
            let name = job.clips[ci].video.display().to_string();
            bar = Some((
                ci,
                FrameBar::new(&format!("eval {}/{n} {name}", ci + 1), a.quiet),
            ));
        }
        if let Some((_, b)) = &bar {
            b.update(p);
        }
    })
    .context("evaluating")?;
    if let Some((_, b)) = &bar {
        b.finish();
    }
    report
        .write(&a.out)
        .with_context(|| format!("writing the results into {}", a.out.display()))?;
    print!("{}", report.markdown());
    if !a.quiet {
        eprintln!(
            "wrote {}/eval.json, eval.md, sheet.png in {:.1} s",
            a.out.display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
