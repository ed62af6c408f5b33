//! (teeth: not written yet.)
