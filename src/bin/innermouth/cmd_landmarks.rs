//! `innermouth landmarks`.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use innermouth::face::smooth::OneEuroParams;
use innermouth::face::{FaceChoice, TrackerConfig};
use innermouth::pipeline::landmarks::{self, LandmarksJob};
use innermouth::video::FrameRate;

use crate::progress::FrameBar;

/// `innermouth landmarks`.
#[derive(Debug, Args)]
pub struct LandmarksArgs {
    /// A video (anything ffmpeg reads), a PNG/JPEG image, or a folder of frames.
    pub input: PathBuf,
    /// Write the landmarks as JSON here (schema: the library's
    /// `pipeline::landmarks` docs).
    #[arg(long, value_name = "FILE.json")]
    pub out: Option<PathBuf>,
    /// Draw the landmarks over the frames: a video (.mp4/.mkv/.mov), a
    /// folder of PNGs, or a .png for a single-image input.
    #[arg(long, value_name = "OUT.mp4|DIR")]
    pub overlay: Option<PathBuf>,
    /// The dlib 68-point model [default: $INNERMOUTH_LANDMARK_MODEL, else
    /// /usr/share/dlib/shape_predictor_68_face_landmarks.dat].
    #[arg(long, value_name = "FILE.dat")]
    pub model: Option<PathBuf>,
    /// Smooth landmarks over time (One-Euro filter; off by default).
    #[arg(long)]
    pub smooth: bool,
    /// Re-detect the face every N frames (0: only when tracking is lost).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub redetect_every: u32,
    /// Frame rate of image and folder inputs.
    #[arg(long, value_name = "FPS", default_value = "25")]
    pub fps: String,
    /// The faces listed: `largest` (at the start, followed), `left` or
    /// `right` (at the first frame with a face), a face's number N (its
    /// `face_id`), or `all` [default: largest; an image: all].
    #[arg(long, value_name = "largest|left|right|N|all")]
    pub face: Option<String>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: LandmarksArgs) -> anyhow::Result<()> {
    let still_rate = FrameRate::parse(&a.fps).with_context(|| {
        format!(
            "--fps {:?}: expected a positive number or a fraction like 30000/1001",
            a.fps
        )
    })?;
    let job = LandmarksJob {
        input: a.input.clone(),
        json: a.out.clone(),
        overlay: a.overlay.clone(),
        model: a.model.clone(),
        tracker: TrackerConfig {
            redetect_every: a.redetect_every,
            smoothing: a.smooth.then(OneEuroParams::default),
            fps: 25.0,
        },
        still_rate,
        face: a.face.as_deref().map(FaceChoice::parse).transpose()?,
    };
    let bar = FrameBar::new("landmarks", a.quiet);
    let started = std::time::Instant::now();
    let report = landmarks::run(&job, &mut |p| bar.update(p))
        .with_context(|| format!("landmarks of {}", a.input.display()))?;
    bar.finish();
    let secs = started.elapsed().as_secs_f64();
    if !a.quiet {
        eprintln!(
            "{} frames ({}x{}) in {:.1} s ({:.1} frames/s); face detector ran on {} frames",
            report.frames,
            report.width,
            report.height,
            secs,
            report.frames as f64 / secs.max(1e-9),
            report.detected_frames
        );
        if report.faces_seen > 1 {
            eprintln!("{} faces seen", report.faces_seen);
        }
    }
    if !report.frames_without_face.is_empty() {
        eprintln!(
            "no face in {} of {} frames (passed through untouched): {}",
            report.frames_without_face.len(),
            report.frames,
            summarize(&report.frames_without_face)
        );
    }
    if let Some(p) = &a.out {
        if !a.quiet {
            eprintln!("wrote {}", p.display());
        }
    }
    if let Some(p) = &a.overlay {
        if !a.quiet {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `0-4, 9, 12-13` for a sorted list of frame numbers.
fn summarize(frames: &[u64]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let start = frames[i];
        let mut end = start;
        while i + 1 < frames.len() && frames[i + 1] == end + 1 {
            i += 1;
            end = frames[i];
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    parts.join(", ")
}
