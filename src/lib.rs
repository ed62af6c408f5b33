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
//!    buffers), [`video`] (ffmpeg in and out), [`timing`] (every timing
//!    format normalised into one `Timeline`), [`phonetics`] (phonemes,
//!    tongue-visibility states, syllable classes and groups);
//! 2. models: [`face`] (detection, the 68 dlib landmarks, tracking), [`db`]
//!    (the on-disk image databases);
//! 3. stages: [`teeth`], [`tongue`], [`synthesis`] (extended
//!    Visio-lization), [`poisson`] (blending back into the frame);
//! 4. [`pipeline`]: a clip-level plan and a per-frame render;
//! 5. the `innermouth` binary (feature `cli`), which uses only this public API.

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
