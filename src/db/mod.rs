//! (db: not written yet.)
