//! Phonetics of the tongue: which phonemes show the tongue, how syllables
//! are classed, and how a syllable sequence maps onto the recorded groups
//! of the tongue database (METHOD 3.1 and 4.3).
//!
//! The data flow is: phonemes ([`phoneme`], Tables 1 and 2) -> syllables
//! with a class A/B/C/D and one of the 14 patterns ([`syllable`], Table 3)
//! -> groups of syllables matched to the 149 database groups
//! ([`grouping`], [`catalogue`]).
//!
//! Design: everything here is pure data and pure functions over it, with no
//! knowledge of files or frames, so that every timing format
//! ([`crate::timing`]) and the tongue planner ([`crate::tongue::plan`])
//! share one definition of the paper's tables. The tables are code
//! (`match`es on enums) rather than data files so that the compiler checks
//! that every phoneme and pattern is covered.

pub mod catalogue;
pub mod grouping;
pub mod phoneme;
pub mod syllable;

pub use catalogue::{Catalogue, GroupKey, NOMINAL_GROUP_IMAGES, PAPER_GROUP_COUNT};
pub use grouping::{group_syllables, GroupInput, GroupMatch, Grouping, Slot};
pub use phoneme::{is_silence_label, parse_syllable_spelling, Phoneme, Place, Visibility};
pub use syllable::{syllabify, syllabify_lengths, Pattern, Syllable, SyllableClass};
