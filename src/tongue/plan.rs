//! The clip-level tongue plan (METHOD 4.3): which database group plays
//! over which frames, and which of its images each frame shows.
//!
//! [`TonguePlan::new`] takes a [`Timeline`], the video's frame count and
//! the [`Catalogue`] of the database at hand, and:
//!
//! 1. splits the syllables into *phrases* at pauses of at least
//!    [`PHRASE_PAUSE_SECONDS`] (a group never bridges a pause: its images
//!    would crawl over the silence);
//! 2. groups each phrase ([`group_syllables`]; the rules for runs of
//!    visible syllables and for phrases starting or ending visible are
//!    documented there and reported as warnings);
//! 3. gives each group the frame span from its first syllable's start to
//!    its last syllable's end;
//! 4. looks the group up in the catalogue; a group the database lacks is
//!    replaced by the nearest held one ([`Catalogue::nearest`]: same form
//!    and neighbouring places first) and reported as a [`Substitution`];
//! 5. maps the span's I_N frames onto the group's D_N images with eq. 2,
//!    `N_n = ceil(n * D_N / I_N)`, n = 1..I_N ([`eq2_image`]);
//! 6. and, beyond the paper, maps them slot by slot ([`Mapping::Slots`]):
//!    the group's images are split evenly among its slots (a recorded
//!    group is its syllables said one after the other, and the built-in
//!    one moves through its slots' poses in turn) and eq. 2 maps each
//!    slot's images onto its own syllables' frames. Over the whole span,
//!    eq. 2 shows a group's visible slot wherever it falls in the span's
//!    middle: "book and" as `D,A(e),D` showed the tongue for /e/ during
//!    the /k/ of "book" and the pause after it, and hid it again by the
//!    /ae/ of "and". By slot it shows while its syllable is said.
//!    A slot the syllables lack (a group starting or ending visible)
//!    shares the frames of the slot next to it.
//!
//! ```
//! use innermouth::phonetics::{Catalogue, NOMINAL_GROUP_IMAGES};
//! use innermouth::timing::{self, Format};
//! use innermouth::tongue::TonguePlan;
//!
//! let timeline = timing::load("examples/timing/i_take_a_yellow_book_and.txt", Format::Auto, 30.0)?;
//! let plan = TonguePlan::new(&timeline, 75, &Catalogue::full(NOMINAL_GROUP_IMAGES))?;
//! let entries: Vec<&str> = plan.groups.iter().map(|g| g.entry.as_str()).collect();
//! assert_eq!(entries, ["D,A(te),D", "D,A(je),B(ta)", "D,A(e),D"]);
//! // Frame 10 lies in the first group's span 4..24.
//! assert_eq!(plan.at_frame(10).map(|t| t.group), Some(0));
//! # Ok::<(), innermouth::Error>(())
//! ```
//!
//! Frames outside every group show no tongue (it is hidden there), which
//! is also what the paper's groups start and end with.
//!
//! # JSON
//!
//! [`TonguePlan::to_json`] (also `serde::Serialize`) writes
//! `{"fps", "frames", "groups": [{"syllables", "classes", "entry",
//! "start_frame", "end_frame", "db_images", "slot_images", "db_length"}], "substitutions":
//! [{"group", "wanted", "used"}], "warnings": [..]}`. `entry` is the used
//! group's name as [`GroupKey::name`] spells it (`D,A(te),D`); `classes`
//! are the syllables' own classes; frames are 0-based video frames with
//! `end_frame` exclusive; `db_images[k]` is the 0-based index of the
//! group's image shown at frame `start_frame + k`, that is
//! `ceil((k+1) * D_N / I_N) - 1`; `slot_images[k]` is the image shown
//! there by slot; `db_length` is D_N.

use std::fmt;

use crate::error::{Error, Result};
use crate::phonetics::{group_syllables, Catalogue, GroupInput, GroupKey, SyllableClass};
use crate::timing::Timeline;

/// A pause between syllables at least this long ends a phrase (no group
/// spans it): 0.3 s, longer than any stop closure within running speech.
pub const PHRASE_PAUSE_SECONDS: f64 = 0.3;

/// Eq. 2 (METHOD 4.3): the 1-based database image `N_n = ceil(n * D_N / I_N)`
/// shown at the 1-based frame `n` of a span of `i_n` frames, for a group of
/// `d_n` images. Duplicates images when `i_n > d_n`, drops some when
/// `i_n < d_n`.
///
/// # Panics
///
/// If `n` is 0 or larger than `i_n` (the callers iterate `1..=i_n`).
#[must_use]
pub fn eq2_image(n: u32, i_n: u32, d_n: u32) -> u32 {
    assert!(n >= 1 && n <= i_n, "frame {n} outside 1..={i_n}");
    let v = (u64::from(n) * u64::from(d_n)).div_ceil(u64::from(i_n));
    // v <= d_n because n <= i_n.
    v as u32
}

/// How a group's images are spread over its frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mapping {
    /// Eq. 2 over the group's whole span (the paper's).
    Group,
    /// Eq. 2 per slot, over the slot's own syllables (module docs).
    #[default]
    Slots,
}

/// A slot the syllables lack plays over a share of the frames of the slot
/// next to it, weighted this against the present slot's 1: a quarter of
/// them. The syllable is the present slot's; the missing slot only takes
/// the tongue from or back to hidden (a group that starts visible shows
/// its visible pose from the syllable's first quarter on).
pub const MISSING_SLOT_WEIGHT: f32 = 1.0 / 3.0;

/// The images of a group of `d_n` images over the frames `start..end` by
/// slot: `starts` holds each slot's first frame (None: a slot the
/// syllables lack). Slot `j` of `k` owns images `j * d_n / k ..
/// (j + 1) * d_n / k` and the frames from its start to the next present
/// slot's (the first from `start`, the last to `end`); a missing slot takes
/// a share of its nearest present slot's frames, on its side
/// ([`MISSING_SLOT_WEIGHT`]).
#[must_use]
pub fn by_slot(starts: &[Option<u32>], start: u32, end: u32, d_n: u32) -> Vec<u32> {
    let k = starts.len();
    let present: Vec<usize> = (0..k).filter(|&j| starts[j].is_some()).collect();
    if k == 0 || present.is_empty() || d_n == 0 {
        let i_n = end.saturating_sub(start);
        return (1..=i_n)
            .map(|n| eq2_image(n, i_n, d_n.max(1)) - 1)
            .collect();
    }
    // Each present slot with the missing slots that share its frames, in
    // slot order.
    let owner = |j: usize| {
        present
            .iter()
            .copied()
            .min_by_key(|&n| n.abs_diff(j))
            .unwrap_or(j)
    };
    let mut frames = vec![(start, start); k];
    for (pi, &n) in present.iter().enumerate() {
        let s = if pi == 0 {
            start
        } else {
            starts[n].unwrap_or(start).clamp(start, end)
        };
        let e = present
            .get(pi + 1)
            .and_then(|&m| starts[m])
            .unwrap_or(end)
            .clamp(s, end);
        let sharing: Vec<usize> = (0..k).filter(|&j| owner(j) == n).collect();
        let weight = |j: usize| if j == n { 1.0 } else { MISSING_SLOT_WEIGHT };
        let total: f32 = sharing.iter().map(|&j| weight(j)).sum();
        let mut at = 0.0f32;
        let frame_at = |w: f32| s + ((e - s) as f32 * w / total).round() as u32;
        for &j in &sharing {
            let from = frame_at(at);
            at += weight(j);
            frames[j] = (from, frame_at(at).min(e));
        }
    }
    let mut out = Vec::with_capacity(end.saturating_sub(start) as usize);
    for (j, &(s, e)) in frames.iter().enumerate() {
        let first = j as u32 * d_n / k as u32;
        let len = ((j as u32 + 1) * d_n / k as u32)
            .saturating_sub(first)
            .max(1);
        let i_n = e - s;
        out.extend((1..=i_n).map(|n| first + eq2_image(n, i_n, len) - 1));
    }
    out
}

/// One group placed on the video's frames.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct PlannedGroup {
    /// The syllables, as the timeline labels them.
    pub syllables: Vec<String>,
    /// The syllables' classes.
    pub classes: Vec<SyllableClass>,
    /// The group the syllables call for.
    #[serde(skip)]
    pub wanted: GroupKey,
    /// The group used (differs from `wanted` for a substitution).
    #[serde(skip)]
    pub used: GroupKey,
    /// `used`'s name, e.g. `D,A(te),D`.
    pub entry: String,
    /// First frame (0-based).
    pub start_frame: u32,
    /// One past the last frame.
    pub end_frame: u32,
    /// The 0-based database image for each frame of the span (eq. 2).
    pub db_images: Vec<u32>,
    /// The same by slot ([`Mapping::Slots`]).
    pub slot_images: Vec<u32>,
    /// D_N, the number of images of the used group.
    pub db_length: u32,
}

/// A group the database lacks, replaced by the nearest it holds.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Substitution {
    /// Index into [`TonguePlan::groups`].
    pub group: usize,
    /// The group the syllables call for.
    pub wanted: String,
    /// The group used instead.
    pub used: String,
}

/// What the tongue does at one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameTongue {
    /// Index into [`TonguePlan::groups`].
    pub group: usize,
    /// 0-based image of that group.
    pub image: u32,
}

/// The tongue plan of a clip; see the module docs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TonguePlan {
    /// Frames per second of the video.
    pub fps: f64,
    /// Number of video frames.
    pub frames: u32,
    /// The groups in time order, not overlapping.
    pub groups: Vec<PlannedGroup>,
    /// Groups replaced because the database lacks them.
    pub substitutions: Vec<Substitution>,
    /// What was done about open cases and soft input problems (the
    /// timeline's warnings come first).
    pub warnings: Vec<String>,
}

impl TonguePlan {
    /// Plans the tongue for `timeline` on a video of `frames` frames with
    /// the groups `catalogue` holds.
    ///
    /// Fails if a syllable starts at or after the video's last frame, if
    /// syllables overlap or go backwards, or if the catalogue is empty
    /// while some group is needed. A syllable that runs past the end is
    /// cut at the end with a warning.
    pub fn new(timeline: &Timeline, frames: u32, catalogue: &Catalogue) -> Result<TonguePlan> {
        let mut warnings = timeline.warnings.clone();
        let src = timeline.source.display();
        let mut spans: Vec<(u32, u32)> = Vec::with_capacity(timeline.syllables.len());
        for (k, s) in timeline.syllables.iter().enumerate() {
            if s.end_frame < s.start_frame {
                return Err(Error::Timing {
                    path: timeline.source.clone(),
                    what: format!(
                        "syllable '{}' ends at frame {} before it starts at {}",
                        s.label, s.end_frame, s.start_frame
                    ),
                });
            }
            if let Some(&(_, prev_end)) = spans.last() {
                if s.start_frame < prev_end {
                    return Err(Error::Timing {
                        path: timeline.source.clone(),
                        what: format!(
                            "syllable '{}' starts at frame {}, before the previous one ends ({prev_end}): times go backwards",
                            s.label, s.start_frame
                        ),
                    });
                }
            }
            if s.start_frame >= frames {
                return Err(Error::Timing {
                    path: timeline.source.clone(),
                    what: format!(
                        "syllable {} '{}' starts at frame {}, outside the video's {frames} frames (0..={})",
                        k + 1,
                        s.label,
                        s.start_frame,
                        frames.saturating_sub(1)
                    ),
                });
            }
            let mut end = s.end_frame;
            if end > frames {
                warnings.push(format!(
                    "{src}: syllable '{}' ends at frame {end}, past the video's {frames} frames: cut at {frames}",
                    s.label
                ));
                end = frames;
            }
            spans.push((s.start_frame, end));
        }

        let pause = (PHRASE_PAUSE_SECONDS * timeline.fps).round().max(1.0) as u32;
        let mut groups = Vec::new();
        let mut substitutions = Vec::new();
        let mut phrase_start = 0;
        let n = spans.len();
        for k in 0..=n {
            let boundary = k == n || (k > 0 && spans[k].0 - spans[k - 1].1 >= pause);
            if !boundary || k == phrase_start {
                continue;
            }
            let range = phrase_start..k;
            phrase_start = k;
            let input: Vec<GroupInput> = range
                .clone()
                .map(|i| GroupInput {
                    label: &timeline.syllables[i].label,
                    pattern: timeline.syllables[i].syllable.pattern(),
                    frames: spans[i].1 - spans[i].0,
                })
                .collect();
            let grouping = group_syllables(&input);
            warnings.extend(grouping.warnings.iter().map(|w| format!("{src}: {w}")));
            for m in grouping.groups {
                let first = range.start + m.syllables.start;
                let last = range.start + m.syllables.end - 1;
                let (start_frame, end_frame) = (spans[first].0, spans[last].1);
                let (used, d_n) = match catalogue.images(&m.key).filter(|&d| d > 0) {
                    Some(d) => (m.key.clone(), d),
                    None => {
                        let (k2, d) = catalogue.nearest(&m.key).ok_or_else(|| Error::Plan {
                            what: format!(
                                "group {} is needed but the tongue database holds no groups with images",
                                m.key
                            ),
                        })?;
                        substitutions.push(Substitution {
                            group: groups.len(),
                            wanted: m.key.name(),
                            used: k2.name(),
                        });
                        (k2.clone(), d)
                    }
                };
                let i_n = end_frame - start_frame;
                if i_n == 0 {
                    warnings.push(format!(
                        "{src}: group {} at frame {start_frame} has no frames: nothing is shown",
                        m.key
                    ));
                }
                let db_images = (1..=i_n).map(|nn| eq2_image(nn, i_n, d_n) - 1).collect();
                let starts: Vec<Option<u32>> = m
                    .slots
                    .iter()
                    .map(|sl| {
                        (!sl.syllables.is_empty())
                            .then(|| spans[range.start + sl.syllables.start].0)
                    })
                    .collect();
                let slot_images = by_slot(&starts, start_frame, end_frame, d_n);
                groups.push(PlannedGroup {
                    syllables: (first..=last)
                        .map(|i| timeline.syllables[i].label.clone())
                        .collect(),
                    classes: (first..=last)
                        .map(|i| timeline.syllables[i].syllable.class())
                        .collect(),
                    entry: used.name(),
                    wanted: m.key,
                    used,
                    start_frame,
                    end_frame,
                    db_images,
                    slot_images,
                    db_length: d_n,
                });
            }
        }
        Ok(TonguePlan {
            fps: timeline.fps,
            frames,
            groups,
            substitutions,
            warnings,
        })
    }

    /// The group and image shown at `frame` by eq. 2 over the group
    /// ([`Mapping::Group`], the paper's), `None` where the tongue is hidden
    /// (no group).
    #[must_use]
    pub fn at_frame(&self, frame: u32) -> Option<FrameTongue> {
        self.at_frame_by(frame, Mapping::Group)
    }

    /// The group and image shown at `frame` with `mapping`.
    #[must_use]
    pub fn at_frame_by(&self, frame: u32, mapping: Mapping) -> Option<FrameTongue> {
        let k = self.groups.partition_point(|g| g.end_frame <= frame);
        let g = self.groups.get(k)?;
        if frame < g.start_frame {
            return None;
        }
        let images = match mapping {
            Mapping::Group => &g.db_images,
            Mapping::Slots => &g.slot_images,
        };
        Some(FrameTongue {
            group: k,
            image: images[(frame - g.start_frame) as usize],
        })
    }

    /// The plan as the JSON document of the module docs, pretty-printed,
    /// keys in the documented order.
    #[must_use]
    pub fn to_json(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

impl fmt::Display for TonguePlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "tongue plan: {} frames at {} fps, {} groups, {} substitutions",
            self.frames,
            self.fps,
            self.groups.len(),
            self.substitutions.len()
        )?;
        for (k, g) in self.groups.iter().enumerate() {
            let classes: Vec<&str> = g.classes.iter().map(|c| c.letter()).collect();
            let images = match (g.db_images.first(), g.db_images.last()) {
                (Some(a), Some(b)) => format!("images {a}..={b} of {}", g.db_length),
                _ => "no frames".to_string(),
            };
            writeln!(
                f,
                "  {:>3}  frames {:>5}..{:<5} [{}] [{}] -> {}  ({images})",
                k + 1,
                g.start_frame,
                g.end_frame,
                g.syllables.join(", "),
                classes.join(", "),
                g.entry
            )?;
        }
        for s in &self.substitutions {
            writeln!(
                f,
                "  substitution: group {} wants {}, uses {}",
                s.group + 1,
                s.wanted,
                s.used
            )?;
        }
        for w in &self.warnings {
            writeln!(f, "  warning: {w}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::{parse_syllable_spelling, Syllable, NOMINAL_GROUP_IMAGES};
    use crate::timing::{Format, TimedSyllable};
    use proptest::prelude::*;

    #[test]
    fn eq2_hand_computed() {
        // Stretching: I_N = 6 frames, D_N = 4 images: ceil(n*4/6) = 1,2,2,3,4,4
        let v: Vec<u32> = (1..=6).map(|n| eq2_image(n, 6, 4)).collect();
        assert_eq!(v, [1, 2, 2, 3, 4, 4]);
        // Compressing: I_N = 4, D_N = 10: ceil(n*10/4) = 3,5,8,10
        let v: Vec<u32> = (1..=4).map(|n| eq2_image(n, 4, 10)).collect();
        assert_eq!(v, [3, 5, 8, 10]);
        // Equal lengths: identity.
        let v: Vec<u32> = (1..=5).map(|n| eq2_image(n, 5, 5)).collect();
        assert_eq!(v, [1, 2, 3, 4, 5]);
        // One frame shows the last image.
        assert_eq!(eq2_image(1, 1, 60), 60);
    }

    proptest! {
        #[test]
        fn eq2_is_the_ceiling_and_monotone(i_n in 1u32..500, d_n in 1u32..500) {
            let v: Vec<u32> = (1..=i_n).map(|n| eq2_image(n, i_n, d_n)).collect();
            for (k, &x) in v.iter().enumerate() {
                let n = k as f64 + 1.0;
                let want = (n * f64::from(d_n) / f64::from(i_n) - 1e-9).ceil() as u32;
                prop_assert_eq!(x, want);
                prop_assert!(x >= 1 && x <= d_n);
            }
            prop_assert!(v.windows(2).all(|w| w[0] <= w[1]));
            prop_assert_eq!(*v.last().unwrap(), d_n);
        }
    }

    fn timeline(entries: &[(&str, u32, u32)]) -> Timeline {
        Timeline {
            fps: 30.0,
            syllables: entries
                .iter()
                .map(|(l, a, b)| TimedSyllable {
                    label: l.to_string(),
                    syllable: Syllable::from_phonemes(&parse_syllable_spelling(l).unwrap())
                        .unwrap(),
                    start_frame: *a,
                    end_frame: *b,
                })
                .collect(),
            warnings: vec![],
            source: "t.txt".into(),
            format: Format::Sentence,
        }
    }

    #[test]
    fn spans_and_images_follow_the_syllables() {
        let t = timeline(&[("ai", 0, 6), ("te", 6, 12), ("ik", 12, 18), ("a", 18, 24)]);
        let cat = Catalogue::full(9);
        let p = TonguePlan::new(&t, 30, &cat).unwrap();
        assert_eq!(p.groups.len(), 1);
        let g = &p.groups[0];
        assert_eq!((g.start_frame, g.end_frame), (0, 18));
        assert_eq!(g.entry, "D,A(te),D");
        // I_N = 18, D_N = 9: every image twice.
        assert_eq!(
            g.db_images,
            [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8]
        );
        assert_eq!(p.at_frame(3), Some(FrameTongue { group: 0, image: 1 }));
        assert_eq!(p.at_frame(20), None);
    }

    #[test]
    fn by_slot_each_slot_plays_its_own_third_over_its_own_frames() {
        // Three slots starting at frames 0, 4 and 10 of 0..16, 9 images:
        // slot j owns images 3j..3j+3.
        let v = by_slot(&[Some(0), Some(4), Some(10)], 0, 16, 9);
        assert_eq!(v, [0, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8]);
        // A missing first slot takes the first quarter of the second's frames.
        let v = by_slot(&[None, Some(0), Some(6)], 0, 12, 9);
        assert_eq!(v, [1, 2, 3, 4, 5, 5, 6, 6, 7, 7, 8, 8]);
        // A missing last slot takes the last quarter of the one before.
        let v = by_slot(&[Some(0), Some(6), None], 0, 12, 6);
        assert_eq!(v, [0, 0, 0, 1, 1, 1, 2, 2, 3, 3, 3, 5]);
    }

    proptest! {
        #[test]
        fn by_slot_covers_the_span_in_order_within_each_slots_images(
            gaps in prop::collection::vec(0u32..20, 1..4),
            missing_first in any::<bool>(),
            missing_last in any::<bool>(),
            tail in 0u32..20,
            d_n in 1u32..80,
        ) {
            let mut starts = Vec::new();
            let mut at = 5u32;
            for g in &gaps {
                starts.push(Some(at));
                at += g;
            }
            let end = at + tail;
            if missing_first {
                starts.insert(0, None);
            }
            if missing_last {
                starts.push(None);
            }
            let v = by_slot(&starts, 5, end, d_n);
            prop_assert_eq!(v.len() as u32, end - 5);
            prop_assert!(v.windows(2).all(|w| w[0] <= w[1]), "{:?}", v);
            prop_assert!(v.iter().all(|&i| i < d_n));
            // A present slot's frames show only its own images and those of
            // the missing slots next to it, which share its frames.
            let k = starts.len() as u32;
            let part = |j: usize| {
                let lo = j as u32 * d_n / k;
                (lo, ((j as u32 + 1) * d_n / k).max(lo + 1))
            };
            let present: Vec<usize> = (0..starts.len()).filter(|&j| starts[j].is_some()).collect();
            for (pi, &j) in present.iter().enumerate() {
                let s = if pi == 0 { 5 } else { starts[j].unwrap() };
                let e = present.get(pi + 1).map_or(end, |&n| starts[n].unwrap());
                let first = if j > 0 && starts[j - 1].is_none() { j - 1 } else { j };
                let last = if j + 1 < starts.len() && starts[j + 1].is_none() { j + 1 } else { j };
                let (lo, hi) = (part(first).0, part(last).1);
                for f in s..e {
                    let i = v[(f - 5) as usize];
                    prop_assert!(i >= lo && i < hi, "slot {} frame {} image {} not in {}..{}", j, f, i, lo, hi);
                }
            }
        }
    }

    #[test]
    fn by_slot_the_visible_slot_plays_while_its_syllable_is_said() {
        // "book and": a long hidden syllable, a pause, a short visible one
        // that ends the phrase (the closing hidden slot shares its frames).
        let t = timeline(&[("buk", 0, 15), ("end", 20, 32)]);
        let p = TonguePlan::new(&t, 40, &Catalogue::full(60)).unwrap();
        let g = &p.groups[0];
        assert_eq!(g.entry, "D,A(e),D");
        // By slot, the visible slot's images (20..40) play over the first
        // half of "end"; over the span, they had played during "buk" and
        // the pause, and "end" showed the closing slot's.
        for f in 20..26 {
            let i = p.at_frame_by(f, Mapping::Slots).unwrap().image;
            assert!((20..40).contains(&i), "frame {f}: image {i}");
            assert!(
                p.at_frame_by(f, Mapping::Group).unwrap().image >= 37,
                "frame {f}"
            );
        }
        assert!(p.at_frame_by(10, Mapping::Slots).unwrap().image < 20);
        assert_eq!(p.at_frame(21), p.at_frame_by(21, Mapping::Group));
    }

    #[test]
    fn missing_pattern_is_substituted_and_reported() {
        let t = timeline(&[("a", 0, 6), ("the", 6, 12), ("a", 12, 18)]);
        let cat = Catalogue::new([(GroupKey::parse("D,A(te),D").unwrap(), 20)]);
        let p = TonguePlan::new(&t, 18, &cat).unwrap();
        assert_eq!(p.groups[0].entry, "D,A(te),D");
        assert_eq!(
            p.substitutions,
            [Substitution {
                group: 0,
                wanted: "D,A(the),D".into(),
                used: "D,A(te),D".into()
            }]
        );
        assert!(TonguePlan::new(&t, 18, &Catalogue::new([])).is_err());
    }

    #[test]
    fn frames_outside_the_video_and_backwards_times() {
        let t = timeline(&[("te", 0, 6), ("a", 40, 50)]);
        let e = TonguePlan::new(&t, 30, &Catalogue::full(NOMINAL_GROUP_IMAGES)).unwrap_err();
        assert!(e.to_string().contains("outside the video"), "{e}");
        let t = timeline(&[("te", 0, 6), ("a", 25, 50)]);
        let p = TonguePlan::new(&t, 30, &Catalogue::full(NOMINAL_GROUP_IMAGES)).unwrap();
        assert!(p.warnings.iter().any(|w| w.contains("cut at 30")));
        let t = timeline(&[("te", 10, 16), ("a", 5, 8)]);
        assert!(TonguePlan::new(&t, 30, &Catalogue::full(60)).is_err());
    }

    #[test]
    fn a_pause_splits_phrases() {
        // te | long pause | a: two phrases, "te" starts and ends visible.
        let t = timeline(&[("a", 0, 6), ("te", 6, 12), ("a", 40, 46)]);
        let p = TonguePlan::new(&t, 60, &Catalogue::full(60)).unwrap();
        assert_eq!(p.groups.len(), 1);
        assert_eq!((p.groups[0].start_frame, p.groups[0].end_frame), (0, 12));
        assert!(p
            .warnings
            .iter()
            .any(|w| w.contains("end with the tongue visible")));
    }
}
