//! The speech-animation job: one frontal photo and a timing file in, the
//! poor base animation out (see [`crate::animate`]).

use std::path::PathBuf;

use super::Progress;
use crate::animate::{phone_spans, viseme_track, Animator};
use crate::error::{Error, Result};
use crate::face::DlibLandmarks;
use crate::raster::{read_rgb, RgbImage};
use crate::timing::{self, Format};
use crate::video::{self, FrameRate};

/// What to render.
#[derive(Debug, Clone)]
pub struct AnimateJob {
    /// The frontal photo.
    pub photo: PathBuf,
    /// The timing file.
    pub timing: PathBuf,
    /// Its format (`Auto` detects).
    pub format: Format,
    /// Frame rate of the animation.
    pub rate: FrameRate,
    /// Frames to render; default: to the end of the timeline plus half a second.
    pub frames: Option<u32>,
    /// The output video (or PNG folder).
    pub out: PathBuf,
    /// The landmark model.
    pub model: Option<PathBuf>,
    /// How far each phoneme opens the mouth, relative to the measured
    /// median speaker (1; see [`crate::animate::viseme_for`]). A speaker who
    /// articulates clearly, as an animator's key poses do, opens about
    /// 1.5x as wide: the upper quartile of the measured openings is 1.5 to
    /// 2 times the median in every vowel and alveolar class.
    pub articulation: f32,
}

/// The widest [`AnimateJob::articulation`].
pub const MAX_ARTICULATION: f32 = 3.0;

/// What was rendered.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimateReport {
    /// Frames written.
    pub frames: u32,
    /// Phonemes animated.
    pub phonemes: usize,
    /// Warnings from reading the timing file.
    pub warnings: Vec<String>,
}

/// Renders the animation.
pub fn run(job: &AnimateJob, progress: &mut dyn FnMut(Progress)) -> Result<AnimateReport> {
    crate::output::ensure_not_input(&job.out, &[&job.photo, &job.timing])?;
    if !(job.articulation > 0.0 && job.articulation <= MAX_ARTICULATION) {
        return Err(Error::Invalid {
            what: "articulation",
            value: job.articulation.to_string(),
            expected: format!("more than 0, at most {MAX_ARTICULATION}"),
        });
    }
    let photo = read_rgb(&job.photo)?;
    let mut dlib = DlibLandmarks::new(job.model.as_deref())?;
    let face = *dlib.faces(&photo).first().ok_or_else(|| Error::NoFace {
        path: job.photo.clone(),
    })?;
    let timeline = timing::load(&job.timing, job.format, job.rate.fps())?;
    let spans = phone_spans(&timeline);
    let last = timeline.end_frame();
    let frames = job
        .frames
        .unwrap_or(last + (job.rate.fps() / 2.0).ceil() as u32);
    let mut track = viseme_track(&spans, frames);
    for v in &mut track {
        v.open *= job.articulation;
    }
    let anim = Animator::new(photo, face.landmarks);
    let (w, h) = anim.dimensions();
    let mut sink = video::create_sink(&job.out, w, h, job.rate, None)?;
    let mut frame = RgbImage::new(w, h);
    for (i, v) in track.iter().enumerate() {
        anim.render_into(*v, &mut frame);
        sink.write_frame(&frame)?;
        progress(Progress {
            done: i as u64 + 1,
            total: Some(frames as u64),
        });
    }
    sink.finish()?;
    Ok(AnimateReport {
        frames,
        phonemes: spans.len(),
        warnings: timeline.warnings,
    })
}
