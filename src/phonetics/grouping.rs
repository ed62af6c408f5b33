//! Splitting a syllable sequence into database groups (METHOD 4.3).
//!
//! A group is `start, [A], end`: a start syllable of class C or D, at most
//! one visible A slot, and an end syllable of class B or D, in one of the
//! four recorded forms ([`GROUP_FORMS`](super::catalogue::GROUP_FORMS)). The
//! sequence is read left to right, greedily:
//!
//! - a D syllable that is followed by neither A nor B shows no tongue and
//!   joins no group (a *rest*: the tongue stays hidden);
//! - otherwise a C or D syllable opens a group, the following A syllables
//!   fill its A slot, and a following B or D syllable closes it.
//!
//! The paper's example comes out as the paper prints it:
//! `ai te ik a je lou buk e nd` = D A D D A B D A D ->
//! `[D, A(te), D] [D, A(je), B(ta)] [D, A(e), D]`.
//!
//! # What the paper leaves open, and what is done here
//!
//! - **A run of several visible syllables** (`D A A D`): the database has
//!   one A slot per group, so one slot spans the whole run and takes the
//!   pattern of the run's longest syllable (the first on ties); a warning
//!   names the run and the pattern kept.
//! - **A group that starts visible** (the sequence, or a phrase, starts
//!   with A or B, or an A/B follows a group that has just closed): the
//!   group's hidden start slot is missing. The group is matched as if it
//!   began with D (`D,A(..),..` or `D,B(..)`) and its images are spread
//!   over the syllables it does have; a warning says so.
//! - **A group that ends visible** (the sequence ends in A or C, or a C
//!   follows an A): the hidden end slot is missing; the group is matched as
//!   if it ended with D and a warning says so.
//! - A pattern that the database at hand lacks is handled by the tongue
//!   planner (`tongue::plan`), which uses the nearest held group and
//!   reports a substitution.

use std::ops::Range;

use super::catalogue::GroupKey;
use super::syllable::{Pattern, SyllableClass};

/// One syllable as the grouping sees it.
#[derive(Debug, Clone, Copy)]
pub struct GroupInput<'a> {
    /// The syllable as written (for messages).
    pub label: &'a str,
    /// Its Table-3 pattern.
    pub pattern: Pattern,
    /// Its length in frames (to pick the pattern of a run of A syllables).
    pub frames: u32,
}

/// One slot of a matched group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Slot {
    /// The pattern the slot uses.
    pub pattern: Pattern,
    /// The syllables it covers (indices into the input); empty for a slot
    /// the sequence lacks (a group starting or ending visible).
    pub syllables: Range<usize>,
}

/// A group of consecutive syllables matched to a catalogue key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GroupMatch {
    /// The syllables of the group (indices into the input).
    pub syllables: Range<usize>,
    /// The slots, in order; `key` is their patterns.
    pub slots: Vec<Slot>,
    /// The catalogue key of the group.
    pub key: GroupKey,
}

/// The result of grouping one syllable sequence.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Grouping {
    /// The groups in order.
    pub groups: Vec<GroupMatch>,
    /// Syllables in no group (hidden rests).
    pub rests: Vec<usize>,
    /// What was done for the open cases (module docs), in words.
    pub warnings: Vec<String>,
}

fn labels(input: &[GroupInput<'_>], r: Range<usize>) -> String {
    input[r]
        .iter()
        .map(|s| format!("'{}'", s.label))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Splits `input` into groups by the rule in the module docs.
#[must_use]
pub fn group_syllables(input: &[GroupInput<'_>]) -> Grouping {
    use SyllableClass::*;
    let class = |i: usize| input[i].pattern.class();
    let n = input.len();
    let mut out = Grouping::default();
    let mut i = 0;
    while i < n {
        let c = class(i);
        if c == D && (i + 1 >= n || matches!(class(i + 1), C | D)) {
            out.rests.push(i);
            i += 1;
            continue;
        }
        let first = i;
        let mut slots = Vec::new();
        if matches!(c, C | D) {
            slots.push(Slot {
                pattern: input[i].pattern,
                syllables: i..i + 1,
            });
            i += 1;
        } else {
            slots.push(Slot {
                pattern: Pattern::D,
                syllables: i..i,
            });
        }
        let run_start = i;
        while i < n && class(i) == A {
            i += 1;
        }
        if i > run_start {
            let best = (run_start..i)
                .max_by_key(|&k| (input[k].frames, std::cmp::Reverse(k)))
                .unwrap_or(run_start);
            if i - run_start > 1 {
                out.warnings.push(format!(
                    "syllables {} are a run of {} visible (A) syllables: one A slot spans them \
                     with the pattern of the longest, '{}' {}",
                    labels(input, run_start..i),
                    i - run_start,
                    input[best].label,
                    input[best].pattern
                ));
            }
            slots.push(Slot {
                pattern: input[best].pattern,
                syllables: run_start..i,
            });
        }
        if i < n && matches!(class(i), B | D) {
            slots.push(Slot {
                pattern: input[i].pattern,
                syllables: i..i + 1,
            });
            i += 1;
        } else {
            slots.push(Slot {
                pattern: Pattern::D,
                syllables: i..i,
            });
        }
        let key = GroupKey(slots.iter().map(|s| s.pattern).collect());
        let covered = labels(input, first..i);
        if slots[0].syllables.is_empty() {
            out.warnings.push(format!(
                "syllables {covered} start with the tongue visible: matched as {key}, whose \
                 leading hidden slot is played within their frames"
            ));
        }
        if slots[slots.len() - 1].syllables.is_empty() {
            out.warnings.push(format!(
                "syllables {covered} end with the tongue visible: matched as {key}, whose \
                 closing hidden slot is played within their frames"
            ));
        }
        out.groups.push(GroupMatch {
            syllables: first..i,
            slots,
            key,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::phoneme::parse_syllable_spelling;
    use crate::phonetics::syllable::Syllable;

    fn run(sylls: &[&str]) -> (Vec<String>, Vec<Vec<usize>>, Grouping) {
        let pats: Vec<Pattern> = sylls
            .iter()
            .map(|s| {
                Syllable::from_phonemes(&parse_syllable_spelling(s).unwrap())
                    .unwrap()
                    .pattern()
            })
            .collect();
        let input: Vec<GroupInput> = sylls
            .iter()
            .zip(&pats)
            .map(|(l, p)| GroupInput {
                label: l,
                pattern: *p,
                frames: 6,
            })
            .collect();
        let g = group_syllables(&input);
        let names = g.groups.iter().map(|m| m.key.name()).collect();
        let spans = g
            .groups
            .iter()
            .map(|m| m.syllables.clone().collect())
            .collect();
        (names, spans, g)
    }

    #[test]
    fn the_papers_example_exactly() {
        let (names, spans, g) = run(&["ai", "te", "ik", "a", "je", "lou", "buk", "e", "nd"]);
        assert_eq!(names, ["D,A(te),D", "D,A(je),B(ta)", "D,A(e),D"]);
        assert_eq!(spans, [vec![0, 1, 2], vec![3, 4, 5], vec![6, 7, 8]]);
        assert!(g.warnings.is_empty());
        assert!(g.rests.is_empty());
    }

    #[test]
    fn rests_and_short_forms() {
        let (names, _, g) = run(&["a", "pa", "pe", "ta", "ka", "ta"]);
        // a: rest (next D); pa: rest (next C); pe ta -> C(pe),B(ta); ka ta -> D,B(ta)
        assert_eq!(names, ["C(pe),B(ta)", "D,B(ta)"]);
        assert_eq!(g.rests, vec![0, 1]);
    }

    #[test]
    fn run_of_visible_syllables_takes_the_longest() {
        let pats = [Pattern::D, Pattern::ATE, Pattern::AJE, Pattern::D];
        let frames = [5, 4, 9, 5];
        let input: Vec<GroupInput> = pats
            .iter()
            .zip(frames)
            .map(|(p, f)| GroupInput {
                label: "x",
                pattern: *p,
                frames: f,
            })
            .collect();
        let g = group_syllables(&input);
        assert_eq!(g.groups.len(), 1);
        assert_eq!(g.groups[0].key.name(), "D,A(je),D");
        assert_eq!(g.groups[0].slots[1].syllables, 1..3);
        assert_eq!(g.warnings.len(), 1);
        assert!(g.warnings[0].contains("run of 2"));
    }

    #[test]
    fn starts_and_ends_visible() {
        let (names, _, g) = run(&["te", "ik", "pe"]);
        assert_eq!(names, ["D,A(te),D", "C(pe),D"]);
        assert_eq!(g.groups[0].slots[0].syllables, 0..0);
        assert_eq!(g.groups[1].slots[1].syllables, 3..3);
        assert_eq!(g.warnings.len(), 2);
        let (names, _, _) = run(&["ta"]);
        assert_eq!(names, ["D,B(ta)"]);
        let (names, _, _) = run(&["a", "te", "pe", "a"]);
        assert_eq!(names, ["D,A(te),D", "C(pe),D"]);
    }

    #[test]
    fn every_key_is_a_recorded_form_and_every_syllable_used_once() {
        // Exhaustive over all class sequences up to length 6.
        let reps = [Pattern::ATE, Pattern::BTA, Pattern::CPE, Pattern::D];
        for len in 0..=6u32 {
            for code in 0..4u32.pow(len) {
                let mut c = code;
                let input: Vec<GroupInput> = (0..len)
                    .map(|_| {
                        let p = reps[(c % 4) as usize];
                        c /= 4;
                        GroupInput {
                            label: "s",
                            pattern: p,
                            frames: 1,
                        }
                    })
                    .collect();
                let g = group_syllables(&input);
                let mut used = vec![0; input.len()];
                for m in &g.groups {
                    assert!(m.key.is_recorded_form(), "{}", m.key);
                    for k in m.syllables.clone() {
                        used[k] += 1;
                    }
                    // A group shows the tongue somewhere.
                    assert!(m.key.0.iter().any(|p| p.class() != SyllableClass::D));
                }
                for &r in &g.rests {
                    used[r] += 1;
                    assert_eq!(input[r].pattern, Pattern::D);
                }
                assert!(used.iter().all(|&u| u == 1), "{used:?}");
            }
        }
    }
}
