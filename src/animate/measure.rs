//! How far real speakers open their mouths per phoneme: the measurement the
//! viseme table of [`super::viseme_for`] is set from.
//!
//! A hand-set table opened the poor animation only slightly, so the
//! filter's teeth and tongue had little opening to be seen in. Talking
//! video with per-frame phonemes (the StyleTalk clips and their
//! `.phonemes.json`) says how far a speaker really opens, in units any face
//! shares: every measure is in inter-eye distances, along the face's own
//! vertical and eye line (roll removed), relative to the same speaker's
//! closed mouth where a rest position matters.
//!
//! Per frame ([`MouthShape::of`]): the inner-lip opening (landmarks 62-66,
//! as [`crate::teeth::place::normalized_opening`] measures it), the mouth
//! width (corners 48-54), and the heights below the nose tip (30, which
//! does not move with the jaw) of the inner upper lip (62), the inner lower
//! lip (66) and the chin (8).
//!
//! Per clip ([`clip_samples`]): the neutral is the median shape of the
//! closed-mouth frames (opening below [`CLOSED_OPENING`]; the least open
//! tenth when there are none). Each run of frames with one phoneme gives
//! one [`PhonemeSample`], the mean over the middle third of the run: the
//! animation reaches a viseme at its span's centre
//! ([`super::viseme_track`]), and the run's ends are transitions to the
//! neighbours.
//!
//! The phonemes of an audio aligner are a few frames off the picture; the
//! labels are first shifted to the alignment that best separates open
//! vowels from bilabials ([`best_label_shift`]).
//!
//! Over all clips ([`PhonemeOpenings::of_clips`]): per phoneme and per
//! [`PhonemeClass`] the median and quartiles of the pooled samples, and the
//! shares of the opening the lower lip and the chin take ([`JawShares`]:
//! per clip least-squares slopes through the origin, median over clips),
//! which the animation uses to move the jaw, not only the lips.

use std::path::Path;

use crate::error::{Error, Result};
use crate::face::{idx, DlibLandmarks, FaceTracker, Landmarks, TrackerConfig};
use crate::phonetics::phoneme::{Manner, VowelKind};
use crate::phonetics::{Phoneme, Place};
use crate::raster::{Point, RgbImage};
use crate::timing::phoneme_ids::IdTable;
use crate::video::{self, FrameRate};

/// Below this inner-lip opening (inter-eye distances) a frame counts as a
/// closed mouth for the neutral pose. dlib puts the inner lips of a closed
/// mouth 0-1 px apart at an inter-eye distance of 60-70 px (the StyleTalk
/// clips), so 0.02 (about 1.3 px there) holds closed mouths only.
pub const CLOSED_OPENING: f32 = 0.02;

/// Fewer phoneme runs than this give too uncertain a median for the
/// viseme table: such a phoneme takes its class's (at five runs the
/// median's standard error is about half the quartile spread).
pub const MIN_RUNS: usize = 5;

/// One frame's mouth, in inter-eye distances, in the face's frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MouthShape {
    /// Inner-lip opening (62 to 66).
    pub opening: f32,
    /// Mouth width (corner 48 to corner 54).
    pub width: f32,
    /// Inner upper lip (62) below the nose tip (30).
    pub upper_lip: f32,
    /// Inner lower lip (66) below the nose tip.
    pub lower_lip: f32,
    /// Chin (8) below the nose tip.
    pub chin: f32,
}

impl MouthShape {
    /// The shape of the face `lm`.
    #[must_use]
    pub fn of(lm: &Landmarks) -> MouthShape {
        let eye = lm.inter_eye_distance().max(1e-3);
        let roll = lm.eye_roll();
        let down = Point::new(-roll.sin(), roll.cos());
        let nose = lm.get(idx::NOSE_TIP);
        let below = |i: usize| {
            let p = lm.get(i);
            ((p.x - nose.x) * down.x + (p.y - nose.y) * down.y) / eye
        };
        MouthShape {
            opening: lm.inner_opening() / eye,
            width: lm
                .get(idx::MOUTH_CORNER_L)
                .distance(lm.get(idx::MOUTH_CORNER_R))
                / eye,
            upper_lip: below(idx::INNER_UPPER_MID),
            lower_lip: below(idx::INNER_LOWER_MID),
            chin: below(idx::CHIN),
        }
    }

    fn mean(shapes: &[MouthShape]) -> MouthShape {
        let n = shapes.len().max(1) as f32;
        let mut m = MouthShape::default();
        for s in shapes {
            m.opening += s.opening / n;
            m.width += s.width / n;
            m.upper_lip += s.upper_lip / n;
            m.lower_lip += s.lower_lip / n;
            m.chin += s.chin / n;
        }
        m
    }

    fn median(shapes: &[MouthShape]) -> MouthShape {
        let med = |f: fn(&MouthShape) -> f32| {
            let v: Vec<f32> = shapes.iter().map(f).collect();
            quantile(&v, 0.5).unwrap_or(0.0)
        };
        MouthShape {
            opening: med(|s| s.opening),
            width: med(|s| s.width),
            upper_lip: med(|s| s.upper_lip),
            lower_lip: med(|s| s.lower_lip),
            chin: med(|s| s.chin),
        }
    }
}

/// One phoneme as one speaker said it once, relative to their closed mouth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhonemeSample {
    /// The phoneme.
    pub phoneme: Phoneme,
    /// Inner-lip opening, inter-eye distances.
    pub opening: f32,
    /// Mouth width over the neutral's (1 = as wide as the closed mouth).
    pub width_ratio: f32,
    /// How far the inner lower lip went down from the neutral, inter-eye
    /// distances.
    pub lower_drop: f32,
    /// How far the chin went down from the neutral, inter-eye distances.
    pub chin_drop: f32,
}

/// The samples of one clip: `labels` and `lms` per frame (a label `None` is
/// silence or unknown; a frame without a face is `None`), aligned from
/// frame 0 (the shorter decides). Empty when no frame has a face.
#[must_use]
pub fn clip_samples(labels: &[Option<Phoneme>], lms: &[Option<Landmarks>]) -> Vec<PhonemeSample> {
    let n = labels.len().min(lms.len());
    let shapes: Vec<Option<MouthShape>> = lms[..n]
        .iter()
        .map(|l| l.map(|l| MouthShape::of(&l)))
        .collect();
    let all: Vec<MouthShape> = shapes.iter().flatten().copied().collect();
    if all.is_empty() {
        return Vec::new();
    }
    let mut closed: Vec<MouthShape> = all
        .iter()
        .filter(|s| s.opening < CLOSED_OPENING)
        .copied()
        .collect();
    if closed.is_empty() {
        let openings: Vec<f32> = all.iter().map(|s| s.opening).collect();
        let tenth = quantile(&openings, 0.1).unwrap_or(0.0);
        closed = all.iter().filter(|s| s.opening <= tenth).copied().collect();
    }
    let neutral = MouthShape::median(&closed);
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        let start = k;
        while k < n && labels[k] == labels[start] {
            k += 1;
        }
        let Some(phoneme) = labels[start] else {
            continue;
        };
        let (lo, hi) = middle_third(start, k);
        let mid: Vec<MouthShape> = shapes[lo..hi].iter().flatten().copied().collect();
        if mid.is_empty() {
            continue;
        }
        let m = MouthShape::mean(&mid);
        out.push(PhonemeSample {
            phoneme,
            opening: m.opening,
            width_ratio: m.width / neutral.width.max(1e-3),
            lower_drop: m.lower_lip - neutral.lower_lip,
            chin_drop: m.chin - neutral.chin,
        });
    }
    out
}

/// `labels` moved `shift` frames later (negative: earlier), frames moved in
/// from outside the list being silence; `frames` long.
#[must_use]
pub fn shift_labels(labels: &[Option<Phoneme>], shift: i32, frames: usize) -> Vec<Option<Phoneme>> {
    (0..frames)
        .map(|f| {
            let k = f as i64 - i64::from(shift);
            usize::try_from(k)
                .ok()
                .and_then(|k| labels.get(k).copied().flatten())
        })
        .collect()
}

/// The shift of `labels` (within `-max_shift..=max_shift` frames) that best
/// aligns them with the video's mouth: the one that opens the open vowels
/// most against the bilabials, which close the lips (median openings of
/// their samples). Per-frame phonemes from an audio aligner are a few
/// frames off the picture (measured on the StyleTalk clips: 0 to 4 frames
/// early), and unaligned, the bilabials come out as open as the vowels.
/// Ties go to the smaller shift; `0` when no shift has both classes.
#[must_use]
pub fn best_label_shift(
    labels: &[Option<Phoneme>],
    lms: &[Option<Landmarks>],
    max_shift: i32,
) -> i32 {
    let mut best: Option<(f32, i32)> = None;
    let mut shifts: Vec<i32> = (-max_shift..=max_shift).collect();
    shifts.sort_by_key(|s| s.abs());
    for shift in shifts {
        let samples = clip_samples(&shift_labels(labels, shift, lms.len()), lms);
        let class_median = |c: PhonemeClass| {
            let v: Vec<f32> = samples
                .iter()
                .filter(|s| PhonemeClass::of(s.phoneme) == c)
                .map(|s| s.opening)
                .collect();
            quantile(&v, 0.5)
        };
        if let (Some(open), Some(closed)) = (
            class_median(PhonemeClass::OpenVowel),
            class_median(PhonemeClass::Bilabial),
        ) {
            let contrast = open - closed;
            if best.map_or(true, |(b, _)| contrast > b) {
                best = Some((contrast, shift));
            }
        }
    }
    best.map_or(0, |(_, s)| s)
}

/// The phonemes' labels aligned with the face track and their samples:
/// [`best_label_shift`] within [`MAX_LABEL_SHIFT`], then [`clip_samples`].
/// Returns the shift too.
#[must_use]
pub fn aligned_samples(
    labels: &[Option<Phoneme>],
    lms: &[Option<Landmarks>],
) -> (i32, Vec<PhonemeSample>) {
    let shift = best_label_shift(labels, lms, MAX_LABEL_SHIFT);
    let samples = clip_samples(&shift_labels(labels, shift, lms.len()), lms);
    (shift, samples)
}

/// The largest misalignment of per-frame phonemes searched, frames (a
/// fifth of a second at 30 fps: beyond it the search could lock onto a
/// neighbouring syllable).
pub const MAX_LABEL_SHIFT: i32 = 6;

/// The middle third of frames `start..end` (at least the centre frame).
fn middle_third(start: usize, end: usize) -> (usize, usize) {
    let len = end - start;
    let lo = start + len / 3;
    let hi = (end - len / 3).max(lo + 1);
    (lo, hi)
}

/// The tracked landmarks of the first `frames` frames of `video` (`None`
/// where no face was found).
pub fn track_clip(
    video: &Path,
    frames: usize,
    detector: DlibLandmarks,
) -> Result<Vec<Option<Landmarks>>> {
    let mut src = video::open(video, FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let mut frame = RgbImage::new(info.width, info.height);
    let mut tracker = FaceTracker::new(detector, TrackerConfig::default());
    let mut lms = Vec::with_capacity(frames);
    while lms.len() < frames && src.read_frame(&mut frame)? {
        lms.push(tracker.next_frame(&frame).map(|t| t.face.landmarks));
    }
    Ok(lms)
}

/// Tracks the face through `video` (the labels' length and a few frames
/// more) and returns the [`aligned_samples`] with the shift.
pub fn measure_clip(
    video: &Path,
    labels: &[Option<Phoneme>],
    detector: DlibLandmarks,
) -> Result<(i32, Vec<PhonemeSample>)> {
    let lms = track_clip(video, labels.len() + MAX_LABEL_SHIFT as usize, detector)?;
    Ok(aligned_samples(labels, &lms))
}

/// The per-frame phonemes of a per-frame id list (StyleTalk's
/// `.phonemes.json`, see [`crate::timing::phoneme_ids`]) with its id table
/// (given, else found beside the list): `None` for silence and labels that
/// are not ARPAbet.
pub fn frame_phonemes(list: &Path, table: Option<&Path>) -> Result<Vec<Option<Phoneme>>> {
    let table = IdTable::find(list, table)?;
    let bytes = std::fs::read(list).map_err(|e| Error::io("reading", list, e))?;
    let ids: Vec<i64> = serde_json::from_slice(&bytes).map_err(|e| Error::TimingParse {
        path: list.to_path_buf(),
        line: e.line().max(1),
        what: e.to_string(),
        expected: "a JSON list of integer phoneme ids, one per video frame".into(),
    })?;
    Ok(ids
        .iter()
        .map(|&id| table.label(id).and_then(Phoneme::from_arpabet))
        .collect())
}

/// Groups of phonemes that open the mouth alike: vowels by height,
/// consonants by place of articulation (Table 2 of the paper), with the
/// rounded /w/ and the sibilant palato-alveolars apart from their places.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PhonemeClass {
    /// /i ɪ u ʊ/ (IY IH UW UH).
    CloseVowel,
    /// /eɪ ɛ ɝ ʌ oʊ/ (EY EH ER AH OW).
    MidVowel,
    /// /ɑ æ ɔ aʊ aɪ ɔɪ/ (AA AE AO AW AY OY).
    OpenVowel,
    /// /p b m/.
    Bilabial,
    /// /w/.
    Labiovelar,
    /// /f v/.
    Labiodental,
    /// /θ ð/.
    Dental,
    /// /t d n l s z/.
    Alveolar,
    /// /r/.
    Rhotic,
    /// /ʃ ʒ tʃ dʒ/.
    PostalveolarSibilant,
    /// /j/.
    Palatal,
    /// /k g ŋ/.
    Velar,
    /// /h/.
    Glottal,
}

impl PhonemeClass {
    /// Every class, in table order.
    pub const ALL: [PhonemeClass; 13] = [
        PhonemeClass::CloseVowel,
        PhonemeClass::MidVowel,
        PhonemeClass::OpenVowel,
        PhonemeClass::Bilabial,
        PhonemeClass::Labiovelar,
        PhonemeClass::Labiodental,
        PhonemeClass::Dental,
        PhonemeClass::Alveolar,
        PhonemeClass::Rhotic,
        PhonemeClass::PostalveolarSibilant,
        PhonemeClass::Palatal,
        PhonemeClass::Velar,
        PhonemeClass::Glottal,
    ];

    /// The class of `p`.
    #[must_use]
    pub fn of(p: Phoneme) -> PhonemeClass {
        use Phoneme as P;
        match p {
            P::IY | P::IH | P::UW | P::UH => PhonemeClass::CloseVowel,
            P::EY | P::EH | P::ER | P::AH | P::OW => PhonemeClass::MidVowel,
            P::W => PhonemeClass::Labiovelar,
            P::R => PhonemeClass::Rhotic,
            _ => match p.manner() {
                Manner::Vowel(VowelKind::FrontClose) => PhonemeClass::CloseVowel,
                Manner::Vowel(_) => PhonemeClass::OpenVowel,
                Manner::Consonant(place) => match place {
                    Place::Bilabial => PhonemeClass::Bilabial,
                    Place::Labiodental => PhonemeClass::Labiodental,
                    Place::Dental => PhonemeClass::Dental,
                    Place::Alveolar => PhonemeClass::Alveolar,
                    Place::PalatoAlveolar => PhonemeClass::PostalveolarSibilant,
                    Place::Palatal => PhonemeClass::Palatal,
                    Place::Velar => PhonemeClass::Velar,
                    Place::Glottal => PhonemeClass::Glottal,
                },
            },
        }
    }

    /// A short name for tables.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            PhonemeClass::CloseVowel => "close vowels (IY IH UW UH)",
            PhonemeClass::MidVowel => "mid vowels (EY EH ER AH OW)",
            PhonemeClass::OpenVowel => "open vowels (AA AE AO AW AY OY)",
            PhonemeClass::Bilabial => "bilabials (P B M)",
            PhonemeClass::Labiovelar => "labio-velar (W)",
            PhonemeClass::Labiodental => "labiodentals (F V)",
            PhonemeClass::Dental => "dentals (TH DH)",
            PhonemeClass::Alveolar => "alveolars (T D N L S Z)",
            PhonemeClass::Rhotic => "palato-alveolar (R)",
            PhonemeClass::PostalveolarSibilant => "post-alveolar sibilants (SH ZH CH JH)",
            PhonemeClass::Palatal => "palatal (Y)",
            PhonemeClass::Velar => "velars (K G NG)",
            PhonemeClass::Glottal => "glottal (HH)",
        }
    }
}

/// The statistics of a set of samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpeningStats {
    /// Samples (phoneme runs).
    pub runs: usize,
    /// Median inner-lip opening, inter-eye distances.
    pub opening: f32,
    /// First quartile of the opening.
    pub opening_q1: f32,
    /// Third quartile of the opening.
    pub opening_q3: f32,
    /// Median mouth width over the neutral's.
    pub width_ratio: f32,
    /// Median drop of the chin from the neutral, inter-eye distances.
    pub chin_drop: f32,
    /// Median drop of the inner lower lip from the neutral, inter-eye
    /// distances.
    pub lower_drop: f32,
}

impl OpeningStats {
    /// The statistics of `samples`; `None` when empty.
    #[must_use]
    pub fn of(samples: &[&PhonemeSample]) -> Option<OpeningStats> {
        let open: Vec<f32> = samples.iter().map(|s| s.opening).collect();
        let width: Vec<f32> = samples.iter().map(|s| s.width_ratio).collect();
        let chin: Vec<f32> = samples.iter().map(|s| s.chin_drop).collect();
        let lower: Vec<f32> = samples.iter().map(|s| s.lower_drop).collect();
        Some(OpeningStats {
            runs: samples.len(),
            opening: quantile(&open, 0.5)?,
            opening_q1: quantile(&open, 0.25)?,
            opening_q3: quantile(&open, 0.75)?,
            width_ratio: quantile(&width, 0.5)?,
            chin_drop: quantile(&chin, 0.5)?,
            lower_drop: quantile(&lower, 0.5)?,
        })
    }

    /// The standard error of the median opening, from the interquartile
    /// range as a normal spread would give it (sigma ~ IQR / 1.349, the
    /// median's error ~ 1.253 sigma / sqrt(n)).
    #[must_use]
    pub fn median_error(&self) -> f32 {
        let sigma = (self.opening_q3 - self.opening_q1) / 1.349;
        1.253 * sigma / (self.runs.max(1) as f32).sqrt()
    }
}

/// How the jaw shares an opening: per unit of inner-lip opening, how far
/// the inner lower lip and the chin go down (the rest of the opening is
/// the upper lip going up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawShares {
    /// Lower-lip drop per unit of opening.
    pub lower_lip: f32,
    /// Chin drop per unit of opening.
    pub chin: f32,
}

impl JawShares {
    /// Least-squares slopes through the origin of the lower-lip and chin
    /// drops on the opening; `None` without an open sample.
    #[must_use]
    pub fn of(samples: &[PhonemeSample]) -> Option<JawShares> {
        let slope = |f: fn(&PhonemeSample) -> f32| {
            let (mut xy, mut xx) = (0.0f64, 0.0f64);
            for s in samples {
                xy += f64::from(s.opening) * f64::from(f(s));
                xx += f64::from(s.opening).powi(2);
            }
            (xx > 0.0).then(|| (xy / xx) as f32)
        };
        Some(JawShares {
            lower_lip: slope(|s| s.lower_drop)?,
            chin: slope(|s| s.chin_drop)?,
        })
    }
}

/// The measurement over any number of clips.
#[derive(Debug, Clone, PartialEq)]
pub struct PhonemeOpenings {
    /// Per phoneme with samples, in ARPAbet order.
    pub phonemes: Vec<(Phoneme, OpeningStats)>,
    /// Per class with samples, in [`PhonemeClass::ALL`] order.
    pub classes: Vec<(PhonemeClass, OpeningStats)>,
    /// The jaw's shares over all samples (`None`: no open sample).
    pub jaw: Option<JawShares>,
}

impl PhonemeOpenings {
    /// The statistics of `samples`.
    #[must_use]
    pub fn of(samples: &[PhonemeSample]) -> PhonemeOpenings {
        let phonemes = Phoneme::ALL
            .iter()
            .filter_map(|&p| {
                let s: Vec<&PhonemeSample> = samples.iter().filter(|s| s.phoneme == p).collect();
                OpeningStats::of(&s).map(|st| (p, st))
            })
            .collect();
        let classes = PhonemeClass::ALL
            .iter()
            .filter_map(|&c| {
                let s: Vec<&PhonemeSample> = samples
                    .iter()
                    .filter(|s| PhonemeClass::of(s.phoneme) == c)
                    .collect();
                OpeningStats::of(&s).map(|st| (c, st))
            })
            .collect();
        PhonemeOpenings {
            phonemes,
            classes,
            jaw: JawShares::of(samples),
        }
    }

    /// The statistics of several clips' samples pooled, but the jaw's
    /// shares the median of each clip's: how a speaker shares an opening
    /// between lips and jaw is their own, and one clip with wide openings
    /// would otherwise decide it alone.
    #[must_use]
    pub fn of_clips(clips: &[Vec<PhonemeSample>]) -> PhonemeOpenings {
        let all: Vec<PhonemeSample> = clips.iter().flatten().copied().collect();
        let shares: Vec<JawShares> = clips.iter().filter_map(|c| JawShares::of(c)).collect();
        let lower: Vec<f32> = shares.iter().map(|j| j.lower_lip).collect();
        let chin: Vec<f32> = shares.iter().map(|j| j.chin).collect();
        let jaw = match (quantile(&lower, 0.5), quantile(&chin, 0.5)) {
            (Some(lower_lip), Some(chin)) => Some(JawShares { lower_lip, chin }),
            _ => None,
        };
        PhonemeOpenings {
            jaw,
            ..PhonemeOpenings::of(&all)
        }
    }

    /// The statistics of phoneme `p`, if it has samples.
    #[must_use]
    pub fn phoneme(&self, p: Phoneme) -> Option<&OpeningStats> {
        self.phonemes.iter().find(|(q, _)| *q == p).map(|(_, s)| s)
    }

    /// A markdown table per class, then per phoneme.
    #[must_use]
    pub fn markdown(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::from(
            "| class | runs | median opening | quartiles | width / neutral | chin drop | lower-lip drop |\n|---|---:|---:|---:|---:|---:|---:|\n",
        );
        for (c, st) in &self.classes {
            let _ = writeln!(
                s,
                "| {} | {} | {:.3} | {:.3}-{:.3} | {:.3} | {:.3} | {:.3} |",
                c.name(),
                st.runs,
                st.opening,
                st.opening_q1,
                st.opening_q3,
                st.width_ratio,
                st.chin_drop,
                st.lower_drop
            );
        }
        s.push_str("\n| phoneme | runs | median opening | quartiles | width / neutral | chin drop | lower-lip drop |\n|---|---:|---:|---:|---:|---:|---:|\n");
        for (p, st) in &self.phonemes {
            let _ = writeln!(
                s,
                "| {} | {} | {:.3} | {:.3}-{:.3} | {:.3} | {:.3} | {:.3} |",
                p.arpabet(),
                st.runs,
                st.opening,
                st.opening_q1,
                st.opening_q3,
                st.width_ratio,
                st.chin_drop,
                st.lower_drop
            );
        }
        if let Some(j) = self.jaw {
            let _ = writeln!(
                s,
                "\nPer unit of opening: lower lip down {:.2}, chin down {:.2}.",
                j.lower_lip, j.chin
            );
        }
        s
    }
}

/// The `q` quantile of `v` (linear between order statistics); `None` when
/// `v` has no finite value.
#[must_use]
pub fn quantile(v: &[f32], q: f32) -> Option<f32> {
    let mut s: Vec<f32> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f32::total_cmp);
    let at = q.clamp(0.0, 1.0) * (s.len() - 1) as f32;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    Some(s[lo] + (s[hi] - s[lo]) * (at - lo as f32))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::LANDMARK_COUNT;

    /// A level face (eyes 60 px apart) whose inner lips are `open` px
    /// apart, with the lower lip and chin dropped by `open`.
    fn face(open: f32, width: f32) -> Landmarks {
        let mut p = [Point::new(100.0, 100.0); LANDMARK_COUNT];
        p[36..42].fill(Point::new(70.0, 60.0));
        p[42..48].fill(Point::new(130.0, 60.0));
        p[idx::NOSE_TIP] = Point::new(100.0, 100.0);
        p[idx::MOUTH_CORNER_L] = Point::new(100.0 - width / 2.0, 125.0);
        p[idx::MOUTH_CORNER_R] = Point::new(100.0 + width / 2.0, 125.0);
        p[idx::INNER_UPPER_MID] = Point::new(100.0, 124.0);
        p[idx::INNER_LOWER_MID] = Point::new(100.0, 124.0 + open);
        p[idx::CHIN] = Point::new(100.0, 160.0 + 0.5 * open);
        Landmarks(p)
    }

    #[test]
    fn shapes_are_in_inter_eye_units() {
        let s = MouthShape::of(&face(12.0, 48.0));
        assert!((s.opening - 0.2).abs() < 1e-5);
        assert!((s.width - 0.8).abs() < 1e-5);
        assert!((s.lower_lip - 36.0 / 60.0).abs() < 1e-5);
    }

    #[test]
    fn samples_take_the_middle_of_each_run_relative_to_the_closed_mouth() {
        // 3 closed frames, then AA over 9 frames (opening 3, 12 x3, 3 px
        // at its ends), then M closed.
        let sil = None;
        let aa = Some(Phoneme::AA);
        let m = Some(Phoneme::M);
        let mut labels = vec![sil; 3];
        labels.extend([aa; 9]);
        labels.extend([m; 3]);
        let mut lms: Vec<Option<Landmarks>> = vec![Some(face(0.0, 48.0)); 3];
        for k in 0..9 {
            let open = if (3..6).contains(&k) { 12.0 } else { 3.0 };
            lms.push(Some(face(open, 54.0)));
        }
        lms.extend([Some(face(0.0, 48.0)); 3]);
        let s = clip_samples(&labels, &lms);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].phoneme, Phoneme::AA);
        assert!((s[0].opening - 0.2).abs() < 1e-5, "{:?}", s[0]);
        assert!((s[0].width_ratio - 54.0 / 48.0).abs() < 1e-4);
        assert!((s[0].lower_drop - 0.2).abs() < 1e-5);
        assert!((s[0].chin_drop - 0.1).abs() < 1e-5);
        assert_eq!(s[1].phoneme, Phoneme::M);
        assert!(s[1].opening.abs() < 1e-6 && (s[1].width_ratio - 1.0).abs() < 1e-6);
        // Labels one frame late are moved back by the alignment.
        let late = shift_labels(&labels, 1, lms.len());
        assert_eq!(late[3], None);
        assert_eq!(late[4], aa);
        assert_eq!(best_label_shift(&late, &lms, 3), -1);
        let t = PhonemeOpenings::of(&s);
        let j = t.jaw.unwrap();
        assert!((j.lower_lip - 1.0).abs() < 1e-4 && (j.chin - 0.5).abs() < 1e-4);
        assert_eq!(t.phoneme(Phoneme::AA).unwrap().runs, 1);
        assert!(t.markdown().contains("open vowels"));
    }

    #[test]
    fn a_run_without_faces_in_its_middle_gives_no_sample() {
        let labels = vec![Some(Phoneme::P); 3];
        let lms = vec![Some(face(0.0, 48.0)), None, Some(face(0.0, 48.0))];
        assert!(clip_samples(&labels, &lms).is_empty());
        assert!(clip_samples(&labels, &[None, None, None]).is_empty());
    }

    #[test]
    fn every_phoneme_has_a_class_and_quantiles_interpolate() {
        for &p in Phoneme::ALL {
            assert!(PhonemeClass::ALL.contains(&PhonemeClass::of(p)));
        }
        assert_eq!(PhonemeClass::of(Phoneme::AE), PhonemeClass::OpenVowel);
        assert_eq!(PhonemeClass::of(Phoneme::IY), PhonemeClass::CloseVowel);
        assert_eq!(PhonemeClass::of(Phoneme::T), PhonemeClass::Alveolar);
        assert_eq!(quantile(&[4.0, 1.0, 3.0, 2.0], 0.5), Some(2.5));
        assert_eq!(quantile(&[1.0, f32::NAN], 0.25), Some(1.0));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
