//! Whole jobs over a video, built from the stages below.
//!
//! * [`landmarks`]: decode -> track the face -> landmarks JSON and an
//!   overlay video (the `innermouth landmarks` command).
//!
//! Jobs stream: one frame is decoded, processed and encoded at a time, so
//! memory does not grow with the video's length. They report progress
//! through a callback, so the library stays free of terminal code.

pub mod landmarks;

/// How far a job has got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Frames done.
    pub done: u64,
    /// Frames expected, when the input says.
    pub total: Option<u64>,
}
