//! (tongue: not written yet.)
