//! # innermouth
//!
//! A photorealistic inner mouth (teeth and a moving tongue) for speech
//! animations, after Kawai, Iwao, Maejima and Morishima, *Automatic
//! Generation of Photorealistic Inner Mouth Animation Driven By Data Stream*.
//!
//! ## Layers
//!
//! Modules import only downwards:
//!
//! 1. foundations: [`error`], [`output`] (atomic files), [`raster`] (image
//!    buffers, masks, warps), [`video`] (ffmpeg in and out), [`timing`]
//!    (every timing format normalised into one [`timing::Timeline`] by
//!    [`timing::load`]), [`phonetics`] (phonemes, tongue-visibility states,
//!    syllable classes A/B/C/D, the 149 syllable groups);
//! 2. models: [`face`] (detection, the 68 dlib landmarks, tracking every
//!    face with a name kept across frames, the
//!    face-aligned [`face::MouthCrop`] every stage works in), [`db`] (the
//!    memory-mapped `.imdb` image databases, lip database building);
//! 3. stages: [`teeth`] (teeth database from one photo, skull-constant
//!    placement), [`tongue`] (the tongue plan of eq. 2, the procedural
//!    tongue, segmentation), [`synthesis`] (extended Visio-lization),
//!    [`poisson`] (blending back into the frame), [`animate`] (a poor speech
//!    animation to demonstrate on);
//! 4. [`pipeline`]: whole jobs. The filter ([`pipeline::apply`]) has a
//!    clip-level phase (timing -> [`tongue::TonguePlan`], teeth database and
//!    skull anchors) and a streaming per-frame phase
//!    ([`pipeline::render`]: landmarks -> teeth and tongue layers ->
//!    re-synthesis -> Poisson -> encode);
//! 5. [`eval`]: measures against real footage;
//! 6. the `innermouth` binary (feature `cli`), which uses only this public API.
//!
//! `ARCHITECTURE.md` follows one frame through the layers and says which
//! file holds which part of the paper.
//!
//! ## Use
//!
//! A whole video: [`ApplyJob`] and [`pipeline::apply::run`]. Frames in
//! memory: [`FrameFilter`] with [`FilterInputs`]. Both take
//! [`FilterSettings`], a [`Preset`]'s settings with [`Overrides`].
//!
//! ```no_run
//! # fn main() -> innermouth::Result<()> {
//! let job = innermouth::ApplyJob::new("talk.mp4", "fixed.mp4")
//!     .teeth("smile.jpg")
//!     .lips("lips.imdb")
//!     .timing("talk.TextGrid");
//! let report = innermouth::pipeline::apply::run(&job, &mut |_| {})?;
//! eprintln!("{} frames, {} with teeth", report.frames, report.teeth_frames);
//! # Ok(()) }
//! ```

pub mod animate;
pub mod db;
pub mod error;
pub mod eval;
pub mod face;
pub mod output;
pub mod phonetics;
pub mod pipeline;
pub mod poisson;
pub mod raster;
pub mod synthesis;
pub mod teeth;
pub mod timing;
pub mod tongue;
pub mod video;

pub use error::{Error, Result};
pub use pipeline::apply::{ApplyJob, ApplyReport};
pub use pipeline::frame_filter::{FilterInputs, FrameFilter};
pub use pipeline::settings::{FilterSettings, Overrides, Preset};
