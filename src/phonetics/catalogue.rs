//! The catalogue of tongue-database groups (METHOD 3.1).
//!
//! The database holds one recorded image sequence per *syllable group*: a
//! group starts with the tongue hidden, becomes visible and ends hidden.
//! The paper records only the forms `C,(B|D)`, `C,A,(B|D)`, `D,B` and
//! `D,A,(B|D)`; with 4 C, 5 A, 4 B and 1 D pattern that is
//! 4x5 + 4x5x5 + 1x4 + 1x5x5 = 149 groups. [`Catalogue::full`] generates
//! them from the forms (nothing is typed in by hand).
//!
//! # Entry names
//!
//! A [`GroupKey`] is written as its slots joined by commas without spaces;
//! a slot is the class letter followed by the pattern in parentheses for A,
//! B and C, and a bare `D` for D: `D,A(te),D`, `C(pe),A(je),B(ta)`,
//! `D,B(tha)`. Pattern spellings are the paper's syllables without slashes
//! or spaces: `e the te re je` (A), `tha ta ra ja` (B), `pe fe ke he` (C),
//! where `the`/`tha` stand for /θ e/ and /θ a/. [`GroupKey::parse`] reads
//! the same spelling back.
//!
//! A database at hand may hold only some groups, each with its own number
//! of images D_N; [`Catalogue`] records that.

use std::collections::BTreeMap;
use std::fmt;

use super::syllable::{Pattern, SyllableClass};

/// The number of groups the paper's database holds (METHOD 3.1).
pub const PAPER_GROUP_COUNT: usize = 149;

/// Images per group when no database is at hand: the paper records
/// "about 2 s" per group at 29.97 fps (METHOD 3.1), so 60 images.
pub const NOMINAL_GROUP_IMAGES: u32 = 60;

/// The four group forms of METHOD 3.1, as class sequences with `None`
/// marking the optional middle A absent. Each inner slice lists the
/// classes allowed in that slot.
pub const GROUP_FORMS: [&[&[SyllableClass]]; 4] = {
    use SyllableClass::*;
    [
        &[&[C], &[B, D]],
        &[&[C], &[A], &[B, D]],
        &[&[D], &[B]],
        &[&[D], &[A], &[B, D]],
    ]
};

/// A group's patterns, one per slot (2 or 3 slots).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GroupKey(pub Vec<Pattern>);

impl GroupKey {
    /// The slots' classes.
    #[must_use]
    pub fn classes(&self) -> Vec<SyllableClass> {
        self.0.iter().map(|p| p.class()).collect()
    }

    /// Whether the key has one of the four recorded forms.
    #[must_use]
    pub fn is_recorded_form(&self) -> bool {
        let classes = self.classes();
        GROUP_FORMS.iter().any(|form| {
            form.len() == classes.len() && form.iter().zip(&classes).all(|(ok, c)| ok.contains(c))
        })
    }

    /// Whether any of the group's patterns brings the tongue's tip between
    /// the teeth ([`Pattern::tip_between_teeth`]).
    #[must_use]
    pub fn tip_between_teeth(&self) -> bool {
        self.0.iter().any(|p| p.tip_between_teeth())
    }

    /// The entry name (see the module docs), e.g. `D,A(te),D`.
    #[must_use]
    pub fn name(&self) -> String {
        self.0
            .iter()
            .map(|p| p.slot_label())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Parses an entry name as written by [`name`](Self::name).
    /// Returns the offending slot on failure.
    pub fn parse(name: &str) -> Result<GroupKey, String> {
        let mut slots = Vec::new();
        for slot in name.split(',') {
            let slot = slot.trim();
            let found = Pattern::ALL.iter().find(|p| p.slot_label() == slot);
            match found {
                Some(p) => slots.push(*p),
                None => return Err(slot.to_string()),
            }
        }
        Ok(GroupKey(slots))
    }

    /// Distance used to pick a substitute: the sum of slot distances
    /// ([`Pattern::distance`]); keys of different length are 1000 apart
    /// per missing slot plus the distance of the aligned ends.
    #[must_use]
    pub fn distance(&self, other: &GroupKey) -> u32 {
        let (a, b) = (&self.0, &other.0);
        if a.len() == b.len() {
            return a.iter().zip(b).map(|(x, y)| x.distance(*y)).sum();
        }
        let (short, long) = if a.len() < b.len() { (a, b) } else { (b, a) };
        // Align first with first and last with last.
        let first = short
            .first()
            .zip(long.first())
            .map_or(0, |(x, y)| x.distance(*y));
        let last = short
            .last()
            .zip(long.last())
            .map_or(0, |(x, y)| x.distance(*y));
        1000 * (long.len() - short.len()) as u32 + first + last
    }
}

impl fmt::Display for GroupKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// The groups a tongue database holds, each with its number of images D_N.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Catalogue {
    entries: BTreeMap<GroupKey, u32>,
}

impl Catalogue {
    /// All 149 groups generated from [`GROUP_FORMS`], each with
    /// `images_per_group` images.
    #[must_use]
    pub fn full(images_per_group: u32) -> Catalogue {
        let mut entries = BTreeMap::new();
        for key in all_group_keys() {
            entries.insert(key, images_per_group);
        }
        Catalogue { entries }
    }

    /// A catalogue of the given groups and image counts (a database at hand).
    /// Later duplicates replace earlier ones.
    pub fn new(entries: impl IntoIterator<Item = (GroupKey, u32)>) -> Catalogue {
        Catalogue {
            entries: entries.into_iter().collect(),
        }
    }

    /// Number of groups.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are no groups.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The image count D_N of a group, if the catalogue holds it.
    #[must_use]
    pub fn images(&self, key: &GroupKey) -> Option<u32> {
        self.entries.get(key).copied()
    }

    /// The groups in a stable order.
    pub fn keys(&self) -> impl Iterator<Item = &GroupKey> {
        self.entries.keys()
    }

    /// The held group nearest to `key` ([`GroupKey::distance`], ties to the
    /// first in key order), with its image count; `None` if the catalogue
    /// is empty or holds only groups without images.
    #[must_use]
    pub fn nearest(&self, key: &GroupKey) -> Option<(&GroupKey, u32)> {
        self.entries
            .iter()
            .filter(|(_, &n)| n > 0)
            .min_by_key(|(k, _)| key.distance(k))
            .map(|(k, &n)| (k, n))
    }
}

/// Every group key of the four recorded forms, in form order, generated
/// from [`GROUP_FORMS`] and [`Pattern::of_class`].
#[must_use]
pub fn all_group_keys() -> Vec<GroupKey> {
    let mut out = Vec::new();
    for form in GROUP_FORMS {
        let mut partial: Vec<Vec<Pattern>> = vec![Vec::new()];
        for slot in form {
            let mut next = Vec::new();
            for prefix in &partial {
                for class in *slot {
                    for p in Pattern::of_class(*class) {
                        let mut v = prefix.clone();
                        v.push(p);
                        next.push(v);
                    }
                }
            }
            partial = next;
        }
        out.extend(partial.into_iter().map(GroupKey));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn the_tip_comes_between_the_teeth_in_the_dental_groups_only() {
        let dental: Vec<String> = all_group_keys()
            .iter()
            .filter(|k| k.tip_between_teeth())
            .map(GroupKey::name)
            .collect();
        assert!(dental
            .iter()
            .all(|n| n.contains("(the)") || n.contains("(tha)")));
        // A(the) in 4 C,A,_ x 5 ends + 5 D,A,_ ends; B(tha) ends the
        // others: 4 C,B + 4x4 C,A,B + 1 D,B + 4x1 D,A,B.
        assert_eq!(dental.len(), 4 * 5 + 5 + 4 + 4 * 4 + 1 + 4);
        assert!(GroupKey::parse("D,A(the),D").unwrap().tip_between_teeth());
        assert!(!GroupKey::parse("D,A(te),B(ta)")
            .unwrap()
            .tip_between_teeth());
    }

    #[test]
    fn one_hundred_forty_nine_unique_groups_of_the_four_forms() {
        let keys = all_group_keys();
        assert_eq!(keys.len(), PAPER_GROUP_COUNT);
        let unique: HashSet<_> = keys.iter().collect();
        assert_eq!(unique.len(), PAPER_GROUP_COUNT);
        let names: HashSet<_> = keys.iter().map(|k| k.name()).collect();
        assert_eq!(names.len(), PAPER_GROUP_COUNT);
        assert!(keys.iter().all(GroupKey::is_recorded_form));
        // Per form: 4x5, 4x5x5, 1x4, 1x5x5.
        let count = |f: &str| {
            keys.iter()
                .filter(|k| {
                    let c: String = k.classes().iter().map(|c| c.letter()).collect();
                    let pat = match c.as_str() {
                        "CB" | "CD" => "C,(B|D)",
                        "CAB" | "CAD" => "C,A,(B|D)",
                        "DB" => "D,B",
                        "DAB" | "DAD" => "D,A,(B|D)",
                        _ => "other",
                    };
                    pat == f
                })
                .count()
        };
        assert_eq!(count("C,(B|D)"), 20);
        assert_eq!(count("C,A,(B|D)"), 100);
        assert_eq!(count("D,B"), 4);
        assert_eq!(count("D,A,(B|D)"), 25);
        assert_eq!(Catalogue::full(60).len(), 149);
    }

    #[test]
    fn names_round_trip_and_spelling() {
        for k in all_group_keys() {
            assert_eq!(GroupKey::parse(&k.name()).unwrap(), k);
        }
        let k = GroupKey(vec![Pattern::D, Pattern::ATE, Pattern::D]);
        assert_eq!(k.name(), "D,A(te),D");
        let k = GroupKey(vec![Pattern::CPE, Pattern::AJE, Pattern::BThA]);
        assert_eq!(k.name(), "C(pe),A(je),B(tha)");
        assert!(GroupKey::parse("D,A(xx),D").is_err());
        // D,D and A,D are not recorded forms.
        assert!(!GroupKey(vec![Pattern::D, Pattern::D]).is_recorded_form());
        assert!(!GroupKey(vec![Pattern::ATE, Pattern::D]).is_recorded_form());
    }

    #[test]
    fn nearest_prefers_same_class_neighbouring_place() {
        let want = GroupKey::parse("D,A(the),D").unwrap();
        let cat = Catalogue::new([
            (GroupKey::parse("D,A(te),D").unwrap(), 50),
            (GroupKey::parse("D,A(je),D").unwrap(), 50),
            (GroupKey::parse("D,B(tha)").unwrap(), 50),
        ]);
        assert_eq!(cat.nearest(&want).unwrap().0.name(), "D,A(te),D");
        let want = GroupKey::parse("D,A(je),B(ja)").unwrap();
        assert_eq!(cat.nearest(&want).unwrap().0.name(), "D,A(je),D");
        assert!(Catalogue::new([]).nearest(&want).is_none());
    }
}
