//! The emptied mouth: a real talking video with its inner mouth filled with
//! a dark flat colour (the inner-lip polygon dilated by 3 px), as a poor
//! animation shows it. The evaluation protocol and the demo start from it,
//! so the filter's output can be compared with the real frames.

use std::path::Path;

use super::Progress;
use crate::error::Result;
use crate::face::mouth::empty_inner_mouth;
use crate::face::{DlibLandmarks, FaceChoice, FaceSelector, MultiFaceTracker, TrackerConfig};
use crate::output::ensure_not_input;
use crate::raster::RgbImage;
use crate::video::{self, FrameRate};

/// Empties the inner mouth of the faces `face` chooses in every frame of
/// `input` into `out`; returns (frames, frames without a face chosen).
pub fn run(
    input: &Path,
    out: &Path,
    model: Option<&Path>,
    face: FaceChoice,
    progress: &mut dyn FnMut(Progress),
) -> Result<(u64, u64)> {
    ensure_not_input(out, &[input])?;
    let mut src = video::open(input, FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let mut selector = FaceSelector::new(face);
    let mut tracker = MultiFaceTracker::new(
        DlibLandmarks::new(model)?,
        TrackerConfig {
            fps: info.rate.fps(),
            ..TrackerConfig::default()
        },
    );
    let mut sink = video::create_sink(out, info.width, info.height, info.rate, Some(&info))?;
    let mut frame = RgbImage::new(info.width, info.height);
    let (mut n, mut missing) = (0u64, 0u64);
    while src.read_frame(&mut frame)? {
        let chosen: Vec<_> = selector
            .select(tracker.next_frame(&frame))
            .iter()
            .map(|f| *f.landmarks())
            .collect();
        if chosen.is_empty() {
            missing += 1;
        }
        for lm in &chosen {
            empty_inner_mouth(&mut frame, lm);
        }
        sink.write_frame(&frame)?;
        n += 1;
        progress(Progress {
            done: n,
            total: info.frames,
        });
    }
    sink.finish()?;
    Ok((n, missing))
}
