//! `innermouth landmarks`.

use anyhow::Context;
use innermouth::face::smooth::OneEuroParams;
use innermouth::face::{FaceChoice, TrackerConfig};
use innermouth::pipeline::landmarks::{self, LandmarksJob};
use innermouth::video::FrameRate;

use crate::args::LandmarksArgs;
use crate::progress::FrameBar;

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
