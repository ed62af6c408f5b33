//! The emptied mouth: a real talking video with its inner mouth filled with
//! a dark flat colour (the inner-lip polygon dilated by 3 px), as a poor
//! animation shows it. The evaluation protocol and the demo start from it,
//! so the filter's output can be compared with the real frames.

use std::path::Path;

use super::Progress;
use crate::error::Result;
use crate::face::mouth::empty_inner_mouth;
use crate::face::{DlibLandmarks, FaceTracker, TrackerConfig};
use crate::output::ensure_not_input;
use crate::raster::RgbImage;
use crate::video::{self, FrameRate};

/// Empties the inner mouth of every frame of `input` into `out`; returns
/// (frames, frames without a face).
pub fn run(
    input: &Path,
    out: &Path,
    model: Option<&Path>,
    progress: &mut dyn FnMut(Progress),
) -> Result<(u64, u64)> {
    ensure_not_input(out, &[input])?;
    let mut src = video::open(input, FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let mut tracker = FaceTracker::new(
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
        match tracker.next_frame(&frame) {
            Some(t) => {
                empty_inner_mouth(&mut frame, &t.face.landmarks);
            }
            None => missing += 1,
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
