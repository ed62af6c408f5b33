//! (timing: not written yet.)
