//! (face: not written yet.)
