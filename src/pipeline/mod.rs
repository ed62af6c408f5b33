//! Whole jobs over a video, built from the stages below.
//!
//! * [`animate`]: a photo and a timing file -> the poor speech animation
//!   the filter is shown on;
//! * [`apply`]: the filter (tongue plan, then per frame [`render`]: layers,
//!   re-synthesis, Poisson), with [`tongue_source`] for the tongue layers;
//! * [`deflicker`]: temporal smoothing of the re-synthesised mouth, and
//!   [`lipcolour`]: the input's lip colour kept through re-synthesis, both
//!   in [`render`];
//! * [`colourspace`]: re-synthesis in colour statistics the footage and the
//!   lip database share;
//! * [`lighting`]: the footage's light on the inserted teeth and tongue,
//!   from the skin around the mouth in the frame against the teeth photo's;
//! * [`debug`]: per-frame PNGs of the layers and landmarks (`apply --debug`);
//! * [`filter`]: the per-frame step shared by `apply` and the evaluation;
//! * [`empty`]: a real video with its inner mouth emptied (the protocol's
//!   and the demo's poor input);
//! * [`landmarks`]: decode -> track the face -> landmarks JSON and an
//!   overlay video (the `innermouth landmarks` command).
//!
//! * [`sheet`]: mouth contact sheets of a video, to look at results.
//!
//! Jobs stream: one frame is decoded, processed and encoded at a time, so
//! memory does not grow with the video's length. They report progress
//! through a callback, so the library stays free of terminal code.

pub mod animate;
pub mod apply;
pub mod colourspace;
pub mod debug;
pub mod deflicker;
pub mod empty;
pub(crate) mod faces;
pub mod filter;
pub mod frame_filter;
pub mod landmarks;
pub mod lighting;
pub mod lip_floor;
pub mod lipcolour;
pub mod render;
pub mod settings;
pub mod sheet;
pub mod tongue_source;

/// How far a job has got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Frames done.
    pub done: u64,
    /// Frames expected, when the input says.
    pub total: Option<u64>,
}

/// A flag a caller sets (e.g. from a Ctrl-C handler) to stop a job between
/// frames; the job then returns [`Error::Cancelled`](crate::error::Error::Cancelled)
/// and its outputs are removed, never left half-written under their names.
pub type CancelFlag = std::sync::Arc<std::sync::atomic::AtomicBool>;

/// [`Error::Cancelled`](crate::error::Error::Cancelled) when `flag` is set.
pub fn check_cancel(flag: Option<&CancelFlag>) -> crate::error::Result<()> {
    match flag {
        Some(f) if f.load(std::sync::atomic::Ordering::Relaxed) => {
            Err(crate::error::Error::Cancelled)
        }
        _ => Ok(()),
    }
}
