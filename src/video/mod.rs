//! (video: not written yet.)
