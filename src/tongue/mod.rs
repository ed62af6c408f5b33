//! (tongue: not written yet.)

pub mod procedural;
pub mod segment;
