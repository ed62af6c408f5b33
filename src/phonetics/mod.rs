//! (phonetics: not written yet.)
