//! A built-in speech-animation generator: the poor input the filter fixes.
//!
//! The paper demonstrates its filter on the output of earlier
//! image-based speech animation (its refs. [11, 12]): a photo whose lips are
//! warped per phoneme, with a dark, empty inner mouth. This module makes such
//! an animation from one frontal photo and a phoneme track, so the whole
//! method can be shown on its own setting without any other software:
//!
//! * each ARPAbet phoneme has a [`Viseme`]: jaw opening, lip rounding and
//!   lip spreading ([`viseme_for`]), interpolated between phoneme centres
//!   ([`viseme_track`]) so the mouth moves continuously;
//! * the photo's mouth is first closed to a neutral pose, then every frame's
//!   landmarks are displaced from it in the face-aligned frame (down the
//!   face for the jaw, along the eye line for rounding/spreading);
//! * the photo is warped to those landmarks with a thin-plate spline
//!   ([`tps`]) and the inner-lip polygon is filled with a dark flat colour.
//!
//! This is deliberately the *poor* animation: teeth are not drawn and the
//! tongue never moves. Making it better is the filter's job, not this one's.

pub mod tps;

use crate::face::mouth::EMPTY_COLOUR;
use crate::face::Landmarks;
use crate::raster::warp::sample_bilinear;
use crate::raster::{mask, Point, RgbImage};

/// Mouth shape parameters of one phoneme, each 0..1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Viseme {
    /// Jaw opening (1 = the widest /aa/).
    pub open: f32,
    /// Lip rounding / protrusion (1 = /uw/, /w/).
    pub round: f32,
    /// Lip spreading (1 = /iy/).
    pub spread: f32,
}

impl Viseme {
    const fn new(open: f32, round: f32, spread: f32) -> Self {
        Viseme {
            open,
            round,
            spread,
        }
    }

    fn lerp(a: Viseme, b: Viseme, t: f32) -> Viseme {
        Viseme {
            open: a.open + (b.open - a.open) * t,
            round: a.round + (b.round - a.round) * t,
            spread: a.spread + (b.spread - a.spread) * t,
        }
    }
}

/// The viseme of an ARPAbet phoneme (stress digits ignored, any case);
/// `None` for a label that is not ARPAbet. Silence (`sil`, `sp`, `spn`, ``)
/// is a closed mouth.
///
/// Values follow the usual viseme groupings: bilabials close the lips,
/// labiodentals nearly close them, open vowels open the jaw most, rounded
/// vowels and /w/ round the lips, front close vowels spread them.
#[must_use]
pub fn viseme_for(phone: &str) -> Option<Viseme> {
    let p: String = phone
        .trim()
        .chars()
        .filter(|c| !c.is_ascii_digit())
        .collect::<String>()
        .to_ascii_uppercase();
    Some(match p.as_str() {
        "" | "SIL" | "SP" | "SPN" | "<SIL>" => Viseme::new(0.0, 0.0, 0.0),
        "AA" => Viseme::new(1.0, 0.0, 0.2),
        "AE" => Viseme::new(0.8, 0.0, 0.5),
        "AH" => Viseme::new(0.6, 0.0, 0.2),
        "AO" => Viseme::new(0.8, 0.5, 0.0),
        "AW" => Viseme::new(0.8, 0.3, 0.1),
        "AY" => Viseme::new(0.8, 0.0, 0.3),
        "EH" => Viseme::new(0.6, 0.0, 0.5),
        "ER" => Viseme::new(0.4, 0.4, 0.0),
        "EY" => Viseme::new(0.5, 0.0, 0.6),
        "IH" => Viseme::new(0.35, 0.0, 0.6),
        "IY" => Viseme::new(0.25, 0.0, 0.8),
        "OW" => Viseme::new(0.55, 0.8, 0.0),
        "OY" => Viseme::new(0.6, 0.6, 0.0),
        "UH" => Viseme::new(0.35, 0.6, 0.0),
        "UW" => Viseme::new(0.25, 1.0, 0.0),
        "P" | "B" | "M" => Viseme::new(0.0, 0.0, 0.0),
        "F" | "V" => Viseme::new(0.12, 0.0, 0.2),
        "TH" | "DH" => Viseme::new(0.25, 0.0, 0.3),
        "T" | "D" | "N" | "L" | "S" | "Z" => Viseme::new(0.2, 0.0, 0.3),
        "SH" | "ZH" | "CH" | "JH" => Viseme::new(0.2, 0.5, 0.0),
        "K" | "G" | "NG" => Viseme::new(0.3, 0.0, 0.2),
        "HH" => Viseme::new(0.4, 0.0, 0.2),
        "R" => Viseme::new(0.25, 0.4, 0.0),
        "Y" => Viseme::new(0.2, 0.0, 0.5),
        "W" => Viseme::new(0.15, 1.0, 0.0),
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

/// Largest inner-lip gap (for `open = 1`) as a fraction of the inter-eye distance.
pub const MAX_GAP: f32 = 0.32;
/// The thin gap left between the lips of the neutral (closed) pose,
/// fraction of the inter-eye distance.
pub const NEUTRAL_GAP: f32 = 0.015;
/// Mouth-corner travel for full rounding, fraction of the inter-eye distance.
pub const ROUND_TRAVEL: f32 = 0.10;
/// Mouth-corner travel for full spreading, fraction of the inter-eye distance.
pub const SPREAD_TRAVEL: f32 = 0.06;

/// How much landmark `i` follows the jaw when it opens (0 = not at all).
fn jaw_weight(i: usize) -> f32 {
    match i {
        65..=67 => 1.0,
        56..=58 => 1.0,
        55 | 59 => 0.8,
        8 => 0.75,
        7 | 9 => 0.7,
        6 | 10 => 0.55,
        5 | 11 => 0.35,
        4 | 12 => 0.15,
        _ => 0.0,
    }
}

/// How far landmark `i` moves along the eye line when the lips round
/// (towards the centre) or spread (away), relative to a corner.
fn lateral_weight(i: usize) -> f32 {
    match i {
        48 | 54 | 60 | 64 => 1.0,
        49 | 53 | 59 | 55 | 61 | 63 | 65 | 67 => 0.6,
        50 | 52 | 58 | 56 => 0.25,
        _ => 0.0,
    }
}

/// Warps one photo into speech frames.
#[derive(Debug, Clone)]
pub struct Animator {
    photo: RgbImage,
    photo_lm: Landmarks,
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
                    let w = jaw_weight(i) * closing;
                    Point::new(-down.x * w, -down.y * w)
                }
            };
            p.x += d.x;
            p.y += d.y;
        }
        // Darken the photo's own inner mouth first, so that whatever the
        // warp stretches out of it stays dark and empty.
        let mut photo = photo;
        let (pw, ph) = photo.dimensions();
        let cavity = mask::morph(&mask::polygon(pw, ph, &lm.inner_lip()), 2);
        for (p, m) in photo.pixels_mut().zip(cavity.pixels()) {
            if m.0[0] >= 128 {
                *p = EMPTY_COLOUR;
            }
        }
        Animator {
            photo,
            photo_lm: lm,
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

    /// The landmarks of the frame showing viseme `v`.
    #[must_use]
    pub fn target_landmarks(&self, v: Viseme) -> Landmarks {
        let gap = v.open.clamp(0.0, 1.0) * MAX_GAP * self.eye;
        let lateral = (v.spread.clamp(0.0, 1.0) * SPREAD_TRAVEL
            - v.round.clamp(0.0, 1.0) * ROUND_TRAVEL)
            * self.eye;
        let centre = self.neutral.get(48).midpoint(self.neutral.get(54));
        let mut out = self.neutral;
        for (i, p) in out.0.iter_mut().enumerate() {
            let jw = jaw_weight(i) * gap;
            let side = ((p.x - centre.x) * self.along.x + (p.y - centre.y) * self.along.y).signum();
            let lw = lateral_weight(i) * lateral * side;
            p.x += self.down.x * jw + self.along.x * lw;
            p.y += self.down.y * jw + self.along.y * lw;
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
        let mut from: Vec<Point> = target.0.to_vec();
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
        assert_eq!(t[15].open, 1.0); // centre of /aa/
        assert!(t[5].open < t[12].open && t[12].open < t[15].open);
        assert!(t[18].open < 1.0 && t[18].open > 0.0);
        assert_eq!(t[39].open, 0.0);
    }
}
