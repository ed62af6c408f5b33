//! (synthesis: not written yet.)
