//! (eval: not written yet.)
