//! (pipeline: not written yet.)
