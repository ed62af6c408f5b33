//! The tongue stage (METHOD 3.1 and 4.3).
//!
//! The tongue is driven by the sentence text, not by the image: which
//! syllable is spoken when decides which recorded tongue sequence of the
//! database plays over which frames. The stage has two parts:
//!
//! - [`plan`]: clip-level planning, done once per clip before any frame is
//!   rendered. A [`Timeline`](crate::timing::Timeline) is split into
//!   syllable groups, each group is matched to a database group (with the
//!   nearest one substituted when the database lacks it), and eq. 2 maps
//!   every video frame of a group's span to one of its database images.
//!   The result, [`plan::TonguePlan`], answers "which group and image at
//!   frame f" and is written as JSON by `innermouth plan`.
//! - [`procedural`]: the built-in tongue database, all 149 groups drawn
//!   from a parametric tongue, for users without a tongue capture;
//! - [`learn`]: the built-in tongue's colour, layout, outline and
//!   texture, measured on real tongue photos;
//! - [`segment`]: tongue / teeth / lips / cavity segmentation of mouth
//!   images, used to build a tongue database from a capture.
//!
//! Planning needs the whole timeline (groups span several syllables), so it
//! sits in the pipeline's clip-level phase; the per-frame render only asks
//! the plan.

pub mod learn;
pub mod plan;
pub mod procedural;
pub mod segment;

pub use plan::{eq2_image, FrameTongue, PlannedGroup, Substitution, TonguePlan};
