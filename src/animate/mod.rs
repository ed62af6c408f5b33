//! A built-in speech-animation generator: the poor input the filter fixes.
//!
//! The paper demonstrates its filter on the output of earlier
//! image-based speech animation (its refs. [11, 12]): a photo whose lips are
//! warped per phoneme, with a dark, empty inner mouth. This module makes such
//! an animation from one frontal photo and a phoneme track, so the whole
//! method can be shown on its own setting without any other software:
//!
//! * each ARPAbet phoneme has a [`Viseme`]: the inner-lip opening and the
//!   mouth width real speakers show for it ([`viseme_for`], measured by
//!   [`measure`] on talking clips with per-frame phonemes), interpolated
//!   between phoneme centres ([`viseme_track`]) so the mouth moves
//!   continuously;
//! * the photo's mouth is first closed to a neutral pose, then every frame's
//!   landmarks are displaced from it in the face-aligned frame: the opening
//!   in inter-eye distances, shared as speakers share it between the upper
//!   lip going up and the lower lip going down, with the chin and jaw line
//!   following ([`LOWER_LIP_SHARE`], [`CHIN_SHARE`]); the corners move
//!   along the eye line for the width;
//! * the photo is warped to those landmarks with a thin-plate spline
//!   ([`tps`]) and the inner-lip polygon is filled with a dark flat colour.
//!
//! This is deliberately the *poor* animation: teeth are not drawn and the
//! tongue never moves. Making it better is the filter's job, not this one's.

pub mod measure;
pub mod tps;

use crate::face::mouth::EMPTY_COLOUR;
use crate::face::Landmarks;
use crate::raster::warp::sample_bilinear;
use crate::raster::{mask, Point, RgbImage};

/// The mouth of one phoneme, in the units [`measure`] measures real
/// speakers in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viseme {
    /// Inner-lip opening (landmarks 62-66) in inter-eye distances.
    pub open: f32,
    /// Mouth width (corners 48-54) relative to the closed mouth's (1 = as
    /// wide; below 1 rounded, above spread).
    pub width: f32,
}

impl Default for Viseme {
    /// The closed mouth.
    fn default() -> Self {
        Viseme::CLOSED
    }
}

impl Viseme {
    /// The closed, neutral mouth (silence).
    pub const CLOSED: Viseme = Viseme::new(0.0, 1.0);

    const fn new(open: f32, width: f32) -> Self {
        Viseme { open, width }
    }

    fn lerp(a: Viseme, b: Viseme, t: f32) -> Viseme {
        Viseme {
            open: a.open + (b.open - a.open) * t,
            width: a.width + (b.width - a.width) * t,
        }
    }
}

/// The viseme of an ARPAbet phoneme (stress digits ignored, any case);
/// `None` for a label that is not ARPAbet. Silence (`sil`, `sp`, `spn`, ``)
/// is a closed mouth.
///
/// The values are the medians [`measure::PhonemeOpenings::of_clips`] gives
/// over the four StyleTalk clips of `shared/data/talking` (808 phoneme
/// runs, each taken at the middle third of its frames, labels aligned to
/// the picture): opening and width at the phoneme's centre, where
/// [`viseme_track`] reaches it. A phoneme with fewer than
/// [`measure::MIN_RUNS`] runs takes its class's medians (OY, UH, ZH); Y, the
/// only palatal, keeps its own four. The test `visemes_measured` checks
/// the table against the measurement. What the data shows, and a hand-set
/// table did not: bilabials and labiodentals are nearly closed (0.02-0.04),
/// and in running speech the other consonants open about as far as the
/// vowels around them (0.07-0.15), the open vowels and /h/ most.
#[must_use]
pub fn viseme_for(phone: &str) -> Option<Viseme> {
    let p: String = phone
        .trim()
        .chars()
        .filter(|c| !c.is_ascii_digit())
        .collect::<String>()
        .to_ascii_uppercase();
    Some(match p.as_str() {
        "" | "SIL" | "SP" | "SPN" | "<SIL>" => Viseme::CLOSED,
        "AA" => Viseme::new(0.162, 1.016),
        "AE" => Viseme::new(0.156, 1.073),
        "AH" => Viseme::new(0.084, 1.004),
        "AO" => Viseme::new(0.085, 0.928),
        "AW" => Viseme::new(0.136, 1.006),
        "AY" => Viseme::new(0.204, 1.060),
        "B" => Viseme::new(0.036, 1.007),
        "CH" => Viseme::new(0.060, 0.999),
        "D" => Viseme::new(0.094, 1.023),
        "DH" => Viseme::new(0.076, 1.045),
        "EH" => Viseme::new(0.169, 1.042),
        "ER" => Viseme::new(0.070, 1.001),
        "EY" => Viseme::new(0.278, 1.057),
        "F" => Viseme::new(0.033, 1.011),
        "G" => Viseme::new(0.154, 1.014),
        "HH" => Viseme::new(0.222, 1.043),
        "IH" => Viseme::new(0.075, 1.034),
        "IY" => Viseme::new(0.117, 1.010),
        "JH" => Viseme::new(0.115, 0.986),
        "K" => Viseme::new(0.118, 1.045),
        "L" => Viseme::new(0.092, 0.996),
        "M" => Viseme::new(0.036, 0.995),
        "N" => Viseme::new(0.102, 1.023),
        "NG" => Viseme::new(0.093, 1.046),
        "OW" => Viseme::new(0.072, 0.959),
        "OY" => Viseme::new(0.155, 1.043), // open vowels
        "P" => Viseme::new(0.024, 0.975),
        "R" => Viseme::new(0.081, 0.993),
        "S" => Viseme::new(0.112, 1.028),
        "SH" => Viseme::new(0.177, 1.024),
        "T" => Viseme::new(0.106, 1.014),
        "TH" => Viseme::new(0.070, 0.963),
        "UH" => Viseme::new(0.086, 1.018), // close vowels
        "UW" => Viseme::new(0.086, 1.001),
        "V" => Viseme::new(0.042, 1.005),
        "W" => Viseme::new(0.036, 0.946),
        "Y" => Viseme::new(0.152, 1.010),
        "Z" => Viseme::new(0.088, 1.020),
        "ZH" => Viseme::new(0.116, 1.009), // post-alveolar sibilants
        _ => return None,
    })
}

/// One phoneme over frames `start..end` (end exclusive).
#[derive(Debug, Clone, PartialEq)]
pub struct PhoneSpan {
    /// ARPAbet label.
    pub phone: String,
    /// First frame.
    pub start: u32,
    /// One past the last frame.
    pub end: u32,
}

/// Per-frame visemes for `frames` frames: each phoneme's viseme is reached
/// at the centre of its span and interpolated linearly in between (closed
/// before the first and after the last phoneme). Unknown labels count as
/// silence.
#[must_use]
pub fn viseme_track(spans: &[PhoneSpan], frames: u32) -> Vec<Viseme> {
    let mut keys: Vec<(f32, Viseme)> = vec![(-1.0, Viseme::default())];
    for s in spans {
        let c = (s.start as f32 + s.end.max(s.start + 1) as f32 - 1.0) / 2.0;
        keys.push((c, viseme_for(&s.phone).unwrap_or_default()));
    }
    let last_end = spans.iter().map(|s| s.end).max().unwrap_or(0) as f32;
    keys.push((last_end + 1.0, Viseme::default()));
    keys.sort_by(|a, b| a.0.total_cmp(&b.0));
    (0..frames)
        .map(|f| {
            let t = f as f32;
            match keys.windows(2).find(|w| w[0].0 <= t && t <= w[1].0) {
                Some(w) if w[1].0 > w[0].0 => {
                    Viseme::lerp(w[0].1, w[1].1, (t - w[0].0) / (w[1].0 - w[0].0))
                }
                Some(w) => w[1].1,
                None => Viseme::default(),
            }
        })
        .collect()
}

/// The phonemes of a timeline spread over its syllables' frames: within a
/// syllable the vowel gets twice a consonant's share of the frames.
#[must_use]
pub fn phone_spans(timeline: &crate::timing::Timeline) -> Vec<PhoneSpan> {
    let mut out = Vec::new();
    for ts in &timeline.syllables {
        let syl = &ts.syllable;
        let phones: Vec<_> = syl
            .onset
            .iter()
            .chain(syl.nucleus.iter())
            .chain(syl.coda.iter())
            .collect();
        if phones.is_empty() || ts.end_frame <= ts.start_frame {
            continue;
        }
        let weights: Vec<f32> = phones
            .iter()
            .map(|p| if p.is_vowel() { 2.0 } else { 1.0 })
            .collect();
        let total: f32 = weights.iter().sum();
        let len = (ts.end_frame - ts.start_frame) as f32;
        let mut at = 0.0f32;
        for (p, w) in phones.iter().zip(&weights) {
            let start = ts.start_frame + (at / total * len).round() as u32;
            at += w;
            let end = ts.start_frame + (at / total * len).round() as u32;
            out.push(PhoneSpan {
                phone: p.arpabet().to_string(),
                start,
                end: end.max(start + 1).min(ts.end_frame.max(start + 1)),
            });
        }
    }
    out
}

/// The thin gap left between the lips of the neutral (closed) pose,
/// fraction of the inter-eye distance; a viseme opening below it leaves it.
pub const NEUTRAL_GAP: f32 = 0.015;
/// The share of an opening the inner lower lip takes by going down (the
/// rest is the upper lip going up): the median over the StyleTalk clips of
/// each clip's [`measure::JawShares`] (0.44-0.84 per clip).
pub const LOWER_LIP_SHARE: f32 = 0.63;
/// How far the chin goes down per unit of opening: the median over the
/// StyleTalk clips of each clip's [`measure::JawShares`] (0.01-0.92 per
/// clip: dlib's chin point follows some speakers' jaws poorly).
pub const CHIN_SHARE: f32 = 0.52;

/// How landmark `i` follows an opening: (its share of the lower-lip drop,
/// its share of the upper-lip rise). The lips move as a whole with their
/// inner edge, the corners a little; the jaw line follows the chin, less
/// towards the ears (the jaw turns about them).
fn opening_weights(i: usize) -> (f32, f32) {
    let chin = CHIN_SHARE / LOWER_LIP_SHARE;
    match i {
        65..=67 | 56..=58 => (1.0, 0.0),
        55 | 59 => (0.8, 0.0),
        61..=63 | 50..=52 => (0.0, 1.0),
        49 | 53 => (0.0, 0.7),
        48 | 54 | 60 | 64 => (0.25, 0.0),
        8 => (chin, 0.0),
        7 | 9 => (0.9 * chin, 0.0),
        6 | 10 => (0.7 * chin, 0.0),
        5 | 11 => (0.45 * chin, 0.0),
        4 | 12 => (0.2 * chin, 0.0),
        _ => (0.0, 0.0),
    }
}

/// How far landmark `i` moves along the eye line when the mouth narrows
/// or widens, relative to a corner.
fn lateral_weight(i: usize) -> f32 {
    match i {
        48 | 54 | 60 | 64 => 1.0,
        49 | 53 | 59 | 55 | 61 | 63 | 65 | 67 => 0.6,
        50 | 52 | 58 | 56 => 0.25,
        _ => 0.0,
    }
}

/// The least gap between the inner lips the warp is fitted with, as a
/// share of the photo's own (see [`Animator::render_into`]).
pub const FIT_GAP_OF_PHOTO: f32 = 1.0 / 3.0;

/// Fills `cavity` (the photo's open mouth, face `lm`) with its lips'
/// colour: the median colour of the upper lip (inside the outer lip, above
/// the mouth's centre, outside the cavity) at the top of each column's run,
/// the lower lip's at its bottom, blended linearly between. Medians, as
/// the teeth a smile shows often reach past the inner lip.
fn fill_from_the_lips(photo: &mut RgbImage, cavity: &crate::raster::GrayImage, lm: &Landmarks) {
    let (w, h) = photo.dimensions();
    let outer = mask::polygon(w, h, &lm.outer_lip());
    let centre = lm
        .get(crate::face::idx::INNER_UPPER_MID)
        .midpoint(lm.get(crate::face::idx::INNER_LOWER_MID));
    let mut lips: [Vec<[u8; 3]>; 2] = [Vec::new(), Vec::new()];
    for (x, y, p) in photo.enumerate_pixels() {
        if outer.get_pixel(x, y).0[0] >= 128 && cavity.get_pixel(x, y).0[0] < 128 {
            lips[usize::from(y as f32 > centre.y)].push(p.0);
        }
    }
    let median = |v: &mut Vec<[u8; 3]>| -> Option<[f32; 3]> {
        (!v.is_empty()).then(|| {
            std::array::from_fn(|k| {
                let mut c: Vec<u8> = v.iter().map(|p| p[k]).collect();
                c.sort_unstable();
                f32::from(c[c.len() / 2])
            })
        })
    };
    let (Some(above), Some(below)) = (median(&mut lips[0]), median(&mut lips[1])) else {
        return;
    };
    for x in 0..w {
        let mut y = 0;
        while y < h {
            if cavity.get_pixel(x, y).0[0] < 128 {
                y += 1;
                continue;
            }
            let start = y;
            while y < h && cavity.get_pixel(x, y).0[0] >= 128 {
                y += 1;
            }
            let n = (y - start + 1) as f32;
            for (i, yy) in (start..y).enumerate() {
                let t = (i + 1) as f32 / n;
                let c =
                    std::array::from_fn(|k| (above[k] * (1.0 - t) + below[k] * t).round() as u8);
                photo.put_pixel(x, yy, crate::raster::Rgb(c));
            }
        }
    }
}

/// Warps one photo into speech frames.
#[derive(Debug, Clone)]
pub struct Animator {
    photo: RgbImage,
    photo_lm: Landmarks,
    /// The photo's inner-lip gaps (61-67, 62-66, 63-65) along the face's
    /// vertical, px.
    photo_gaps: [f32; 3],
    neutral: Landmarks,
    down: Point,
    along: Point,
    eye: f32,
}

impl Animator {
    /// Prepares the photo with its landmarks: closes its mouth to the
    /// neutral pose the visemes displace.
    #[must_use]
    pub fn new(photo: RgbImage, lm: Landmarks) -> Self {
        let roll = lm.eye_roll();
        let along = Point::new(roll.cos(), roll.sin());
        let down = Point::new(-roll.sin(), roll.cos());
        let eye = lm.inter_eye_distance().max(1.0);
        // The photo's inner-lip gap along the face's vertical, per column
        // (left, middle, right); each lower-lip point closes by its own
        // column's gap so the lips meet without crossing, keeping a thin
        // line open (a fully shut polygon would fold the warp).
        let gap_of = |u: usize, l: usize| {
            let (a, b) = (lm.get(u), lm.get(l));
            ((b.x - a.x) * down.x + (b.y - a.y) * down.y).max(0.0)
        };
        let min_gap = NEUTRAL_GAP * eye;
        // Each inner lower-lip point goes to just below its upper partner;
        // the outer lower lip and the jaw follow by the same amount.
        let shift = |u: usize, l: usize| {
            let (a, b) = (lm.get(u), lm.get(l));
            Point::new(a.x + down.x * min_gap - b.x, a.y + down.y * min_gap - b.y)
        };
        let cols = [shift(61, 67), shift(62, 66), shift(63, 65)];
        let closing = (gap_of(62, 66) - min_gap).max(0.0);
        let mut neutral = lm;
        for (i, p) in neutral.0.iter_mut().enumerate() {
            let d = match i {
                67 | 58 | 59 => cols[0],
                66 | 57 => cols[1],
                65 | 56 | 55 => cols[2],
                _ => {
                    let w = opening_weights(i).0 * closing;
                    Point::new(-down.x * w, -down.y * w)
                }
            };
            p.x += d.x;
            p.y += d.y;
        }
        // The photo's own inner mouth becomes lip first, blended from the
        // upper lip's colour above to the lower lip's below: a nearly closed
        // frame squeezes it between the lips (`render_into`), and there it
        // reads as the lips meeting. The frame's own opening is painted
        // dark afterwards.
        let mut photo = photo;
        let (pw, ph) = photo.dimensions();
        let cavity = mask::morph(&mask::polygon(pw, ph, &lm.inner_lip()), 2);
        fill_from_the_lips(&mut photo, &cavity, &lm);
        let gaps = [gap_of(61, 67), gap_of(62, 66), gap_of(63, 65)];
        Animator {
            photo,
            photo_lm: lm,
            photo_gaps: gaps,
            neutral,
            down,
            along,
            eye,
        }
    }

    /// Frame size.
    #[must_use]
    pub fn dimensions(&self) -> (u32, u32) {
        self.photo.dimensions()
    }

    /// The landmarks of the frame showing viseme `v`: the inner-lip
    /// opening `v.open` inter-eye distances (at least the neutral's
    /// [`NEUTRAL_GAP`]), the mouth `v.width` times the neutral's width.
    #[must_use]
    pub fn target_landmarks(&self, v: Viseme) -> Landmarks {
        let gap = (v.open - NEUTRAL_GAP).clamp(0.0, 1.0) * self.eye;
        let (down_by, up_by) = (LOWER_LIP_SHARE * gap, (1.0 - LOWER_LIP_SHARE) * gap);
        let half_width = self.neutral.get(48).distance(self.neutral.get(54)) / 2.0;
        let lateral = (v.width.clamp(0.5, 1.5) - 1.0) * half_width;
        let centre = self.neutral.get(48).midpoint(self.neutral.get(54));
        let mut out = self.neutral;
        for (i, p) in out.0.iter_mut().enumerate() {
            let (wd, wu) = opening_weights(i);
            let d = wd * down_by - wu * up_by;
            let side = ((p.x - centre.x) * self.along.x + (p.y - centre.y) * self.along.y).signum();
            let lw = lateral_weight(i) * lateral * side;
            p.x += self.down.x * d + self.along.x * lw;
            p.y += self.down.y * d + self.along.y * lw;
        }
        out
    }

    /// Renders the frame of viseme `v` into `out`; returns its landmarks.
    pub fn render_into(&self, v: Viseme, out: &mut RgbImage) -> Landmarks {
        let target = self.target_landmarks(v);
        out.clone_from(&self.photo);
        let (w, h) = self.photo.dimensions();
        // Control points: the 68 landmarks (target -> photo) and fixed
        // anchors on a ring around the lower face and the frame border.
        // The inner lips are fitted at least a third of the photo's gap
        // apart (the opening itself is painted at the target's): a spline
        // squeezing the photo's whole gap between two points a px apart
        // rang, in rings of the photo's lips on the chin.
        let mut from: Vec<Point> = target.0.to_vec();
        for (k, (u, l)) in [(61, 67), (62, 66), (63, 65)].into_iter().enumerate() {
            let (a, b) = (from[u], from[l]);
            let gap = (b.x - a.x) * self.down.x + (b.y - a.y) * self.down.y;
            let short = FIT_GAP_OF_PHOTO * self.photo_gaps[k] - gap;
            if short > 0.0 {
                let d = Point::new(self.down.x * short / 2.0, self.down.y * short / 2.0);
                from[u] = Point::new(a.x - d.x, a.y - d.y);
                from[l] = Point::new(b.x + d.x, b.y + d.y);
            }
        }
        let mut to: Vec<Point> = self.photo_lm.0.to_vec();
        let c = self.neutral.centroid(48..68);
        for k in 0..16 {
            let a = k as f32 / 16.0 * std::f32::consts::TAU;
            let p = Point::new(
                c.x + a.cos() * 1.6 * self.eye,
                c.y + a.sin() * 1.6 * self.eye,
            );
            from.push(p);
            to.push(p);
        }
        let Some(tps) = tps::ThinPlate::fit(&from, &to) else {
            return target;
        };
        // Only the region around the mouth and jaw moves.
        let r = 1.6 * self.eye;
        let (x0, x1) = ((c.x - r).max(0.0) as u32, ((c.x + r) as u32).min(w - 1));
        let (y0, y1) = ((c.y - r).max(0.0) as u32, ((c.y + r) as u32).min(h - 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let q = Point::new(x as f32, y as f32);
                if q.distance(c) > r {
                    continue;
                }
                let s = tps.apply(q);
                out.put_pixel(x, y, sample_bilinear(&self.photo, s));
            }
        }
        // The inner mouth of a poor animation: dark and empty.
        let cavity = mask::polygon(w, h, &target.inner_lip());
        for (p, m) in out.pixels_mut().zip(cavity.pixels()) {
            let a = m.0[0] as u32;
            if a > 0 {
                for k in 0..3 {
                    p.0[k] =
                        ((p.0[k] as u32 * (255 - a) + EMPTY_COLOUR.0[k] as u32 * a) / 255) as u8;
                }
            }
        }
        target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn visemes_cover_arpabet_and_interpolate() {
        for p in ["AA1", "iy", "UW0", "P", "sil", "NG", "zh"] {
            assert!(viseme_for(p).is_some(), "{p}");
        }
        assert!(viseme_for("QQ").is_none());
        let spans = [
            PhoneSpan {
                phone: "AA".into(),
                start: 10,
                end: 21,
            },
            PhoneSpan {
                phone: "M".into(),
                start: 21,
                end: 25,
            },
        ];
        let t = viseme_track(&spans, 40);
        assert_eq!(t.len(), 40);
        let aa = viseme_for("AA").unwrap();
        assert_eq!(t[15], aa); // centre of /aa/
        assert!(t[5].open < t[12].open && t[12].open < t[15].open);
        assert!(t[18].open < aa.open && t[18].open > viseme_for("M").unwrap().open);
        assert_eq!(t[39], Viseme::CLOSED);
    }

    #[test]
    fn the_opening_is_the_visemes_and_the_jaw_follows() {
        // A level face, eyes 60 px apart, mouth open 6 px.
        let mut p = [Point::new(100.0, 140.0); crate::face::LANDMARK_COUNT];
        p[36..42].fill(Point::new(70.0, 60.0));
        p[42..48].fill(Point::new(130.0, 60.0));
        for (k, q) in p[48..60].iter_mut().enumerate() {
            let a = std::f32::consts::PI + std::f32::consts::TAU * k as f32 / 12.0;
            *q = Point::new(100.0 + 25.0 * a.cos(), 140.0 + 10.0 * a.sin());
        }
        for (k, q) in p[60..68].iter_mut().enumerate() {
            let a = std::f32::consts::PI + std::f32::consts::TAU * k as f32 / 8.0;
            *q = Point::new(100.0 + 18.0 * a.cos(), 140.0 + 3.0 * a.sin());
        }
        for (k, q) in p[0..17].iter_mut().enumerate() {
            let a = std::f32::consts::PI * k as f32 / 16.0;
            *q = Point::new(100.0 - 60.0 * a.cos(), 120.0 + 60.0 * a.sin());
        }
        let lm = Landmarks(p);
        let anim = Animator::new(RgbImage::new(200, 220), lm);
        let closed = anim.target_landmarks(Viseme::CLOSED);
        assert!((closed.inner_opening() / 60.0 - NEUTRAL_GAP).abs() < 1e-3);
        let v = Viseme::new(0.2, 0.9);
        let open = anim.target_landmarks(v);
        assert!((open.inner_opening() / 60.0 - 0.2).abs() < 1e-3);
        let width = |l: &Landmarks| l.get(48).distance(l.get(54));
        assert!((width(&open) / width(&closed) - 0.9).abs() < 1e-3);
        let drop = |i: usize| open.get(i).y - closed.get(i).y;
        let gap = (0.2 - NEUTRAL_GAP) * 60.0;
        assert!((drop(66) - LOWER_LIP_SHARE * gap).abs() < 1e-3);
        assert!((drop(8) - CHIN_SHARE * gap).abs() < 1e-3);
        assert!(drop(62) < 0.0, "the upper lip goes up");
        assert!(drop(8) > drop(4) && drop(4) > 0.0 && drop(0) == 0.0);
    }
}
