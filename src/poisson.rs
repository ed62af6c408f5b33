//! (poisson: not written yet.)
