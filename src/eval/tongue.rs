//! Where a tongue shows, in real frames and in a method's output, and how
//! alike the two tongues look.
//!
//! The filter exists to add a moving tongue, so the evaluation asks of
//! every frame what a viewer would: is a tongue visible in the opening, and
//! where both the real frame and the output show one, is it the same
//! colour? Both frames are read alike ([`find_tongue`]): the mouth is cut
//! out at the working scale ([`MouthGeometry::default`], the paper's
//! 241x201 crop at a fixed inter-eye distance, so the thresholds hold for
//! any clip), everything outside [`mouth_search_polygon`] (the inner lip
//! grown part way to the outer lip) is blanked, and the crate's tongue
//! segmentation ([`crate::tongue::segment`]) runs on what is left. The lip
//! band kept around the opening gives the segmentation's hue threshold its
//! lip mode, so that a mouth without a tongue does not get its lips or gums
//! called tongue; tongue pixels are counted inside the inner-lip polygon
//! only, eroded by [`OPENING_EROSION`] so that the lips' own inner edge
//! does not count.
//!
//! A frame shows a tongue when those pixels cover at least
//! [`TONGUE_VISIBLE_FRACTION`] of the opening and [`TONGUE_MIN_PIXELS`]
//! px: below that, what is found is a sliver at the teeth or the lip edge,
//! not a tongue a viewer would see (checked by eye on the eval's
//! `tongue_sheet.png`, which tints what was found).
//!
//! Per method ([`TongueAgreement`]): with "the real frame shows a tongue"
//! as the truth and "the output shows one" as the prediction, accuracy,
//! precision and recall; and where both show one, the CIE76 colour
//! difference ΔE\*ab of the mean tongue colours in L\*a\*b\* (about 2 is
//! just noticeable side by side, above 10 clearly another colour).

use image::Rgb;
use serde::Serialize;

use super::hole::mouth_search_polygon;
use crate::face::{Landmarks, MouthCrop, MouthGeometry};
use crate::raster::{mask, GrayImage, RgbImage};
use crate::tongue::segment::{segment, srgb_to_lab, MouthClass, SegmentParams};

/// The inner-lip polygon is eroded by this many px of the working-scale
/// crop before tongue pixels are counted in it: the segmentation's blur
/// (2 px) makes a reddish rim of the lips' inner edge, which is not tongue.
pub const OPENING_EROSION: i32 = 2;

/// Tongue pixels in strips narrower than `2 * SLIVER_RADIUS + 1` px (of
/// the working-scale crop) are dropped (a morphological opening): the
/// reddish rim between the lips and the teeth, not a tongue.
pub const SLIVER_RADIUS: i32 = 1;

/// A frame shows a tongue when tongue pixels cover at least this fraction
/// of its inner-lip opening.
pub const TONGUE_VISIBLE_FRACTION: f32 = 0.06;

/// ... and at least this many pixels of the working-scale crop (about a
/// 6x6 px patch at an inter-eye distance of 110 px).
pub const TONGUE_MIN_PIXELS: usize = 40;

/// The tongue found in one frame's mouth.
#[derive(Debug, Clone, PartialEq)]
pub struct TongueFinding {
    /// The working-scale mouth crop that was segmented.
    pub crop: RgbImage,
    /// Tongue pixels inside the inner-lip polygon (255), crop size.
    pub mask: GrayImage,
    /// Pixels of the (eroded) inner-lip polygon.
    pub opening_pixels: usize,
    /// Tongue pixels inside it.
    pub tongue_pixels: usize,
    /// Mean L\*a\*b\* colour of those pixels (None: none).
    pub mean_lab: Option<[f32; 3]>,
}

impl TongueFinding {
    /// The tongue's share of the opening (0 for a closed mouth).
    #[must_use]
    pub fn fraction(&self) -> f32 {
        if self.opening_pixels == 0 {
            0.0
        } else {
            self.tongue_pixels as f32 / self.opening_pixels as f32
        }
    }

    /// Whether a viewer would see a tongue: [`TONGUE_VISIBLE_FRACTION`] of
    /// the opening and [`TONGUE_MIN_PIXELS`] px.
    #[must_use]
    pub fn visible(&self) -> bool {
        self.tongue_pixels >= TONGUE_MIN_PIXELS && self.fraction() >= TONGUE_VISIBLE_FRACTION
    }

    /// The crop with the tongue tinted green and the inner lip outlined,
    /// `lm` the face the finding was made with (for checking by eye).
    #[must_use]
    pub fn overlay(&self, lm: &Landmarks) -> RgbImage {
        let mut out = self.crop.clone();
        let visible = self.visible();
        for (p, m) in out.pixels_mut().zip(self.mask.pixels()) {
            if m.0[0] >= 128 {
                let tint: [u8; 3] = if visible {
                    [40, 230, 60]
                } else {
                    [230, 230, 40]
                };
                for (c, t) in p.0.iter_mut().zip(tint) {
                    *c = ((u16::from(*c) + u16::from(t)) / 2) as u8;
                }
            }
        }
        let crop = MouthCrop::new(lm, MouthGeometry::default());
        let l = crop.landmarks_in_crop(lm);
        crate::raster::draw::polyline(&mut out, &l.inner_lip(), true, Rgb([60, 120, 255]));
        out
    }
}

/// The tongue in the mouth of `frame`, whose face is `lm` (module docs).
#[must_use]
pub fn find_tongue(frame: &RgbImage, lm: &Landmarks) -> TongueFinding {
    let crop = MouthCrop::new(lm, MouthGeometry::default());
    let mut img = crop.extract(frame);
    let l = crop.landmarks_in_crop(lm);
    let (w, h) = img.dimensions();
    let search = mask::polygon(w, h, &mouth_search_polygon(&l));
    let opening = mask::morph(&mask::polygon(w, h, &l.inner_lip()), -OPENING_EROSION);
    let full = img.clone();
    for (p, m) in img.pixels_mut().zip(search.pixels()) {
        if m.0[0] < 128 {
            *p = Rgb([0, 0, 0]);
        }
    }
    let seg = segment(&img, &SegmentParams::default());
    let mut found = GrayImage::new(w, h);
    for (x, y, p) in found.enumerate_pixels_mut() {
        if opening.get_pixel(x, y).0[0] >= 128 && seg.class(x, y) == MouthClass::Tongue {
            p.0[0] = 255;
        }
    }
    // Thin strips along the lips or the teeth are not a tongue one sees.
    let tongue = mask::morph(&mask::morph(&found, -SLIVER_RADIUS), SLIVER_RADIUS);
    let (mut n_open, mut n_tongue) = (0usize, 0usize);
    let mut sum = [0f64; 3];
    for (x, y, p) in tongue.enumerate_pixels() {
        n_open += usize::from(opening.get_pixel(x, y).0[0] >= 128);
        if p.0[0] >= 128 {
            n_tongue += 1;
            let lab = srgb_to_lab(full.get_pixel(x, y).0);
            for k in 0..3 {
                sum[k] += f64::from(lab[k]);
            }
        }
    }
    TongueFinding {
        crop: full,
        mask: tongue,
        opening_pixels: n_open,
        tongue_pixels: n_tongue,
        mean_lab: (n_tongue > 0).then(|| sum.map(|s| (s / n_tongue as f64) as f32)),
    }
}

/// CIE76 colour difference of two L\*a\*b\* colours.
#[must_use]
pub fn delta_e(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// How one method's tongue agrees with the real one over a clip (`NaN`,
/// JSON `null`: not measurable).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TongueAgreement {
    /// Frames compared.
    pub frames: u64,
    /// Frames where the output shows a tongue.
    pub visible_frames: u64,
    /// Frames where both show one.
    pub both_frames: u64,
    /// Share of frames where output and real frame agree on "a tongue is
    /// visible".
    pub accuracy: f64,
    /// Of the frames where the output shows a tongue, the share where the
    /// real frame does (`NaN`: the output never shows one).
    pub precision: f64,
    /// Of the frames where the real frame shows a tongue, the share where
    /// the output does (`NaN`: the real frames never show one).
    pub recall: f64,
    /// Mean over the frames where both show one of ΔE\*ab between the
    /// mean tongue colours (`NaN`: no such frame).
    pub delta_e: f64,
}

/// Accumulates [`TongueAgreement`] frame by frame.
#[derive(Debug, Clone, Default)]
pub struct TongueTally {
    frames: u64,
    real: u64,
    out: u64,
    both: u64,
    neither: u64,
    delta_e_sum: f64,
}

impl TongueTally {
    /// Adds one frame: the real frame's finding and the output's.
    pub fn push(&mut self, real: &TongueFinding, out: &TongueFinding) {
        let (r, o) = (real.visible(), out.visible());
        self.frames += 1;
        self.real += u64::from(r);
        self.out += u64::from(o);
        self.neither += u64::from(!r && !o);
        if r && o {
            self.both += 1;
            if let (Some(a), Some(b)) = (real.mean_lab, out.mean_lab) {
                self.delta_e_sum += f64::from(delta_e(a, b));
            }
        }
    }

    /// Frames where the real frame showed a tongue.
    #[must_use]
    pub fn real_frames(&self) -> u64 {
        self.real
    }

    /// The agreement so far.
    #[must_use]
    pub fn result(&self) -> TongueAgreement {
        let ratio = |a: u64, b: u64| {
            if b == 0 {
                f64::NAN
            } else {
                a as f64 / b as f64
            }
        };
        TongueAgreement {
            frames: self.frames,
            visible_frames: self.out,
            both_frames: self.both,
            accuracy: ratio(self.both + self.neither, self.frames),
            precision: ratio(self.both, self.out),
            recall: ratio(self.both, self.real),
            delta_e: if self.both == 0 {
                f64::NAN
            } else {
                self.delta_e_sum / self.both as f64
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level face (eyes 110 px apart) with the mouth centred at (200,
    /// 260): outer lip 50 x 26 px, inner lip 36 x `open` px.
    fn face(open: f32) -> Landmarks {
        crate::face::synthetic::face(
            200.0,
            260.0,
            open,
            crate::face::synthetic::Lips {
                outer: (50.0, 13.0),
                inner_half_width: 36.0,
                eyes: (55.0, 110.0),
            },
        )
    }

    /// Skin, red lips, a dark opening; with `tongue`, a pink tongue in its
    /// lower half.
    fn frame(open: f32, tongue: Option<[u8; 3]>) -> RgbImage {
        RgbImage::from_fn(400, 400, |x, y| {
            let (dx, dy) = (x as f32 - 200.0, y as f32 - 260.0);
            let inner = (dx / 36.0).powi(2) + (dy / (open / 2.0)).powi(2) <= 1.0;
            let outer = (dx / 50.0).powi(2) + (dy / (13.0 + open / 2.0)).powi(2) <= 1.0;
            if inner {
                match tongue {
                    Some(c) if dy > 0.0 && dx.abs() < 28.0 => Rgb(c),
                    _ => Rgb([25, 10, 12]),
                }
            } else if outer {
                Rgb([170, 80, 70])
            } else {
                Rgb([215, 165, 135])
            }
        })
    }

    #[test]
    fn a_pink_tongue_is_found_and_an_empty_mouth_has_none() {
        let lm = face(30.0);
        let with = find_tongue(&frame(30.0, Some([190, 100, 125])), &lm);
        assert!(with.visible(), "fraction {:.3}", with.fraction());
        assert!(
            with.fraction() > 0.2 && with.fraction() < 0.6,
            "{}",
            with.fraction()
        );
        let lab = with.mean_lab.unwrap();
        let want = srgb_to_lab([190, 100, 125]);
        // The segmentation's blur and closing take in a rim of the dark
        // cavity around the tongue: a little darker than the paint.
        assert!(delta_e(lab, want) < 6.0, "{lab:?} vs {want:?}");
        let empty = find_tongue(&frame(30.0, None), &lm);
        assert!(!empty.visible(), "fraction {:.3}", empty.fraction());
        assert_eq!(empty.mean_lab.is_some(), empty.tongue_pixels > 0);
        let closed = find_tongue(&frame(2.0, Some([190, 100, 125])), &face(2.0));
        assert!(!closed.visible(), "a slit shows no tongue");
        let o = with.overlay(&lm);
        assert_eq!(o.dimensions(), with.crop.dimensions());
    }

    #[test]
    fn agreement_counts_hits_misses_and_colour() {
        let lm = face(30.0);
        let pink = find_tongue(&frame(30.0, Some([190, 100, 125])), &lm);
        let paler = find_tongue(&frame(30.0, Some([205, 125, 145])), &lm);
        let none = find_tongue(&frame(30.0, None), &lm);
        let mut t = TongueTally::default();
        t.push(&pink, &paler); // both: hit
        t.push(&pink, &none); // miss
        t.push(&none, &pink); // false alarm
        t.push(&none, &none); // agreed absence
        let r = t.result();
        assert_eq!((r.frames, r.visible_frames, r.both_frames), (4, 2, 1));
        assert!((r.accuracy - 0.5).abs() < 1e-9);
        assert!((r.precision - 0.5).abs() < 1e-9);
        assert!((r.recall - 0.5).abs() < 1e-9);
        let want = delta_e(pink.mean_lab.unwrap(), paler.mean_lab.unwrap());
        assert!((r.delta_e - f64::from(want)).abs() < 1e-4 && r.delta_e > 3.0);
        assert_eq!(t.real_frames(), 2);
        let mut empty = TongueTally::default();
        empty.push(&none, &none);
        let r = empty.result();
        assert_eq!(r.accuracy, 1.0);
        assert!(r.precision.is_nan() && r.recall.is_nan() && r.delta_e.is_nan());
    }
}
