//! Measuring the filter against real footage.
//!
//! The protocol (see `innermouth eval`) takes a real talking video, empties
//! its inner mouth as a poor animation shows it (the inner-lip polygon and
//! the real inner mouth the teeth segmentation finds,
//! [`protocol::emptied_region`]), re-generates it, and compares the result
//! with the real frames in that hole and in the mouth ellipse, with the
//! measures of [`metrics`] and the realism test of [`c2st`]; with the
//! clip's phoneme timing, also where real and output show a tongue and how
//! alike in colour ([`tongue`]). [`protocol`]
//! runs it; [`inpaint`] has the classical fills it compares the filter
//! with.
//!
//! The protocol's parts, each using only those before it: `job` (what to
//! run), `hole` (what is emptied and compared), `measure` (per frame and
//! per clip), `scan` (the first pass over a clip and what is set up from
//! it), `report` (`eval.json`, `eval.md`, the contact sheets), then
//! `protocol` itself, the run, which re-exports the parts' public items.

pub mod c2st;
mod hole;
pub mod inpaint;
mod job;
mod measure;
pub mod metrics;
pub mod protocol;
mod report;
mod scan;
pub mod tongue;

pub use crate::face::mouth::{
    empty_inner_mouth, inner_mouth_mask, mouth_ellipse_mask, EMPTY_COLOUR, EMPTY_DILATION,
};
