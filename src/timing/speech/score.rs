//! Scoring a speech timing against a reference, per 10 ms frame, as the
//! accuracy test, the bench and `eval` share it.
//!
//! - **phone agreement**: frames where both give the same phone (silence
//!   counts as a phone);
//! - **tongue-class agreement**: frames where both give the same
//!   [`TongueClass`]: vowel, tongue-visible consonant (TH DH L N T D S Z),
//!   other consonant, silence;
//! - **plan agreement**: the tongue plan's syllable groups
//!   ([`crate::phonetics::grouping`]) made from both phone sequences;
//!   frames where both are in a group with the same catalogue key, or both
//!   in none.
//!
//! References are read by [`read_align_json`] (word and phone alignments in
//! 10 ms frames, `speech/*.align.json`) and [`read_phoneme_ids`] (one
//! phone id per video frame, StyleTalk's `*.phonemes.json`).

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::phonetics::{group_syllables, GroupInput, Phoneme};
use crate::timing::{timeline_from_phones, Format, PhoneSpan};

/// The tongue classes scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum TongueClass {
    /// A vowel.
    Vowel,
    /// TH DH L N T D S Z: the tongue tip shows.
    Visible,
    /// Any other consonant.
    Consonant,
    /// Silence.
    Silence,
}

impl TongueClass {
    /// All four, in table order.
    pub const ALL: [TongueClass; 4] = [
        TongueClass::Vowel,
        TongueClass::Visible,
        TongueClass::Consonant,
        TongueClass::Silence,
    ];

    /// The class of a phone (`None`: silence).
    #[must_use]
    pub fn of(p: Option<Phoneme>) -> TongueClass {
        use Phoneme::*;
        match p {
            None => TongueClass::Silence,
            Some(p) if p.is_vowel() => TongueClass::Vowel,
            Some(TH | DH | L | N | T | D | S | Z) => TongueClass::Visible,
            Some(_) => TongueClass::Consonant,
        }
    }

    /// Short name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            TongueClass::Vowel => "vowel",
            TongueClass::Visible => "visible",
            TongueClass::Consonant => "consonant",
            TongueClass::Silence => "silence",
        }
    }
}

/// Agreement of a hypothesis with a reference.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Agreement {
    /// Frames compared (the shorter of the two).
    pub frames: usize,
    /// Fraction of frames with the same phone.
    pub phone: f64,
    /// Fraction of frames with the same tongue class.
    pub class: f64,
    /// Frame counts `[reference][hypothesis]` in [`TongueClass::ALL`] order.
    pub class_confusion: [[usize; 4]; 4],
    /// Frames per (reference phone, hypothesis phone) where they differ,
    /// `"SIL"` for silence.
    pub phone_confusion: HashMap<(String, String), usize>,
}

fn label(p: Option<Phoneme>) -> String {
    p.map_or_else(|| "SIL".to_string(), |p| p.arpabet().to_string())
}

/// Per-frame agreement of `hyp` with `reference`.
#[must_use]
pub fn agreement(reference: &[Option<Phoneme>], hyp: &[Option<Phoneme>]) -> Agreement {
    let n = reference.len().min(hyp.len());
    let mut a = Agreement {
        frames: n,
        ..Agreement::default()
    };
    let (mut same, mut same_class) = (0usize, 0usize);
    let ci = |c: TongueClass| TongueClass::ALL.iter().position(|&x| x == c).unwrap_or(0);
    for (r, h) in reference.iter().zip(hyp) {
        let (rc, hc) = (TongueClass::of(*r), TongueClass::of(*h));
        a.class_confusion[ci(rc)][ci(hc)] += 1;
        if rc == hc {
            same_class += 1;
        }
        if r == h {
            same += 1;
        } else {
            *a.phone_confusion.entry((label(*r), label(*h))).or_default() += 1;
        }
    }
    if n > 0 {
        a.phone = same as f64 / n as f64;
        a.class = same_class as f64 / n as f64;
    }
    a
}

/// The plan groups of a per-frame phone sequence: the catalogue key name of
/// the group covering each frame (`None`: no group).
#[must_use]
pub fn plan_frames(frames: &[Option<Phoneme>]) -> Vec<Option<String>> {
    let mut spans = Vec::new();
    let mut t = 0;
    while t < frames.len() {
        let s = t;
        while t < frames.len() && frames[t] == frames[s] {
            t += 1;
        }
        spans.push(PhoneSpan {
            phone: frames[s],
            start: s as f64,
            end: t as f64,
            word: None,
        });
    }
    let timeline = timeline_from_phones(&spans, 100.0, Path::new("plan"), Format::Speech, vec![]);
    let inputs: Vec<GroupInput> = timeline
        .syllables
        .iter()
        .map(|s| GroupInput {
            label: &s.label,
            pattern: s.syllable.pattern(),
            frames: s.frames(),
        })
        .collect();
    let grouping = group_syllables(&inputs);
    let mut out = vec![None; frames.len()];
    for g in &grouping.groups {
        let (Some(first), Some(last)) = (
            timeline.syllables.get(g.syllables.start),
            g.syllables
                .end
                .checked_sub(1)
                .and_then(|k| timeline.syllables.get(k)),
        ) else {
            continue;
        };
        let name = g.key.name();
        for f in first.start_frame..last.end_frame.min(frames.len() as u32) {
            out[f as usize] = Some(name.clone());
        }
    }
    out
}

/// Plan comparison of `hyp` with `reference`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanAgreement {
    /// Groups planned from the reference.
    pub reference_groups: usize,
    /// Groups planned from the hypothesis.
    pub hyp_groups: usize,
    /// Fraction of frames in a group of the same key in both, or in none.
    pub frames: f64,
    /// Fraction of frames where both are in some group, or both in none
    /// (whether the tongue shows at all).
    pub grouped: f64,
}

fn count_groups(p: &[Option<String>]) -> usize {
    let mut n = 0;
    for (k, g) in p.iter().enumerate() {
        if g.is_some() && (k == 0 || p[k - 1] != *g) {
            n += 1;
        }
    }
    n
}

/// Compares the tongue plans made from both sequences.
#[must_use]
pub fn plan_agreement(reference: &[Option<Phoneme>], hyp: &[Option<Phoneme>]) -> PlanAgreement {
    let n = reference.len().min(hyp.len());
    let (r, h) = (plan_frames(&reference[..n]), plan_frames(&hyp[..n]));
    let same = r.iter().zip(&h).filter(|(a, b)| a == b).count();
    let grouped = r
        .iter()
        .zip(&h)
        .filter(|(a, b)| a.is_some() == b.is_some())
        .count();
    PlanAgreement {
        reference_groups: count_groups(&r),
        hyp_groups: count_groups(&h),
        frames: if n > 0 { same as f64 / n as f64 } else { 0.0 },
        grouped: if n > 0 {
            grouped as f64 / n as f64
        } else {
            0.0
        },
    }
}

/// A reference alignment: its words (the transcript) and a phone per 10 ms
/// frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The words in order, silence left out.
    pub words: Vec<String>,
    /// The phone of every 10 ms frame (`None`: silence).
    pub frames: Vec<Option<Phoneme>>,
}

fn ref_err(path: &Path, what: impl Into<String>) -> Error {
    Error::TimingParse {
        path: path.to_path_buf(),
        line: 1,
        what: what.into(),
        expected: "a reference alignment".into(),
    }
}

/// Reads `[{"word", "phones": [{"ph", "bg", "ed"}]}]` (frames of 10 ms,
/// the word `sil` and phones `SIL`, `NSN`, `SPN` for silence).
pub fn read_align_json(path: &Path) -> Result<Reference> {
    #[derive(serde::Deserialize)]
    struct Ph {
        ph: String,
        bg: u32,
        ed: u32,
    }
    #[derive(serde::Deserialize)]
    struct Word {
        word: String,
        phones: Vec<Ph>,
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
    let words: Vec<Word> = serde_json::from_str(&text).map_err(|source| Error::Json {
        path: path.to_path_buf(),
        source,
    })?;
    let end = words
        .iter()
        .flat_map(|w| w.phones.iter().map(|p| p.ed))
        .max()
        .unwrap_or(0);
    if end > 10_000_000 {
        return Err(ref_err(path, format!("frame {end}")));
    }
    let mut frames = vec![None; end as usize];
    let mut list = Vec::new();
    for w in &words {
        if !crate::phonetics::is_silence_label(&w.word) {
            list.push(w.word.clone());
        }
        for p in &w.phones {
            let ph = Phoneme::from_arpabet(&p.ph);
            for f in p.bg.min(end)..p.ed.min(end) {
                frames[f as usize] = ph;
            }
        }
    }
    Ok(Reference {
        words: list,
        frames,
    })
}

/// Reads a list of phone ids, one per video frame at `fps`, with the id
/// table `table` (`{"AA": 0, ...}`), as 10 ms frames.
pub fn read_phoneme_ids(path: &Path, table: &Path, fps: f64) -> Result<Vec<Option<Phoneme>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
    let ids: Vec<i64> = serde_json::from_str(&text).map_err(|source| Error::Json {
        path: path.to_path_buf(),
        source,
    })?;
    let ttext = std::fs::read_to_string(table).map_err(|e| Error::io("reading", table, e))?;
    let names: HashMap<String, i64> =
        serde_json::from_str(&ttext).map_err(|source| Error::Json {
            path: table.to_path_buf(),
            source,
        })?;
    let by_id: HashMap<i64, Option<Phoneme>> = names
        .iter()
        .map(|(n, &i)| (i, Phoneme::from_arpabet(n)))
        .collect();
    if !(fps > 0.0 && fps <= 1000.0) {
        return Err(ref_err(path, format!("fps {fps}")));
    }
    let n = (ids.len() as f64 * 100.0 / fps).round() as usize;
    Ok((0..n)
        .map(|f| {
            let v = ((f as f64 + 0.5) * fps / 100.0) as usize;
            ids.get(v).and_then(|i| by_id.get(i).copied().flatten())
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use Phoneme::*;

    #[test]
    fn classes_are_vowel_tongue_visible_other_and_silence() {
        assert_eq!(TongueClass::of(Some(DH)), TongueClass::Visible);
        assert_eq!(TongueClass::of(Some(R)), TongueClass::Consonant);
        assert_eq!(TongueClass::of(Some(EY)), TongueClass::Vowel);
        assert_eq!(TongueClass::of(None), TongueClass::Silence);
    }

    #[test]
    fn agreement_counts_frames() {
        let r = [None, Some(T), Some(T), Some(EY), Some(K)];
        let h = [None, Some(D), Some(T), Some(EY), Some(G)];
        let a = agreement(&r, &h);
        assert_eq!(a.frames, 5);
        assert!((a.phone - 0.6).abs() < 1e-9);
        assert!((a.class - 1.0).abs() < 1e-9);
        assert_eq!(a.phone_confusion[&("T".into(), "D".into())], 1);
    }

    #[test]
    fn identical_phones_give_identical_plans() {
        let mut r = vec![None; 10];
        for p in [T, EH, L, OW, B, UH, K] {
            r.extend(std::iter::repeat(Some(p)).take(8));
        }
        r.extend(vec![None; 10]);
        let p = plan_agreement(&r, &r);
        assert!(p.reference_groups > 0);
        assert_eq!(p.reference_groups, p.hyp_groups);
        assert!((p.frames - 1.0).abs() < 1e-9);
    }
}
