//! The procedural tongue and the tongue plan name the 149 syllable groups
//! the same way: every group the planner can ask for, the built-in tongue
//! can draw.

use std::collections::BTreeSet;

use innermouth::phonetics::Catalogue;
use innermouth::tongue::procedural::{all_group_names, Group};

#[test]
fn builtin_tongue_covers_every_planned_group() {
    let planned: BTreeSet<String> = Catalogue::full(60).keys().map(|k| k.name()).collect();
    let drawn: BTreeSet<String> = all_group_names().into_iter().collect();
    assert_eq!(planned.len(), 149);
    assert_eq!(planned, drawn);
    for name in &planned {
        assert!(Group::parse(name).is_some(), "{name}");
    }
}
