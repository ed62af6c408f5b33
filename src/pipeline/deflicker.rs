//! Temporal smoothing of the re-generated mouth ("deflicker"): each frame's
//! re-synthesised crop is pulled toward the previous frame's output where
//! the two differ little, and left alone where they differ much.
//!
//! ## Why
//! Patch re-synthesis flickers (the paper's admitted weakness): from one
//! frame to the next, a patch may take its source from another crop whose
//! texture differs by a few levels, though the mouth has not moved. The
//! search's temporal term keeps a patch's source when it costs little more,
//! but a small change of the query still flips sources, and the teeth and
//! cavity layers move with the landmarks' jitter. A real mouth that holds
//! still changes by a few levels per frame; the re-generated one changed by
//! more: on vr_face1_man_suit (40 frames, a mouth that hardly moves) 11.7
//! levels of mean frame-to-frame change in the inner mouth, against the real
//! frames' 8.2.
//!
//! ## How
//! The work is done in crop coordinates, which follow the face (the crop is
//! aligned by the landmarks), so a pixel of the previous crop shows the same
//! part of the mouth up to the landmarks' jitter: no motion search is
//! needed. Per pixel, `m` is the mean absolute difference of the current
//! and previous crops over its 3x3 neighbourhood (levels, averaged over
//! the channels; the neighbourhood keeps single noisy pixels from deciding),
//! and the output is `current + w box(previous - current)` with
//! `w = strength x exp(-(m / scale)^2)` and `box` the 3x3 mean of the
//! signed difference (per channel, over the same neighbourhood): only the
//! difference's low band is pulled toward the previous frame, and the
//! current frame's finest detail passes. Pulling the whole difference
//! averaged the frames' detail away: on the 8-clip evaluation it took the
//! default's sharpness ratio from 0.29 (no smoothing) to 0.17; the low band
//! alone keeps 0.29 and 60 % of the smoothing's gain in temporal error
//! (28.67 against 28.31 with the whole difference and 29.28 without any,
//! inner PSNR 16.07 against 16.13 and 15.97). A difference of a few levels
//! (flicker) is smoothed, one of `2 x scale` or more (the mouth opening,
//! teeth appearing, a head turn the crop did not follow) passes through at
//! once, so nothing ghosts. The previous crop is the previous *output*, so
//! the smoothing is recursive (an exponential moving average with a
//! per-pixel, change-dependent rate). It works on the re-synthesised
//! ellipse only: outside it the crop is the frame's own.
//!
//! ## Measured
//! On the 8-clip evaluation the default (strength 0.7, scale 25) lowers the
//! temporal error on every clip; stronger settings score better still but
//! blur the mouth, so the default stops where a moving mouth looks as crisp
//! as without it and shows no trail. The figures are in
//! `docs/measurements.md` ("Deflicker").

use crate::error::{Error, Result};
use crate::raster::{GrayImage, RgbImage};

/// Default [`Deflicker::strength`].
pub const DEFLICKER_STRENGTH: f32 = 0.7;

/// Default [`Deflicker::scale`], 8-bit levels.
pub const DEFLICKER_SCALE: f32 = 25.0;

/// Settings of the temporal smoothing (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deflicker {
    /// Weight of the previous output where nothing changed, in [0, 1).
    pub strength: f32,
    /// Mean difference (levels) at which the weight has fallen to 1/e of
    /// `strength`; > 0.
    pub scale: f32,
}

impl Default for Deflicker {
    fn default() -> Self {
        Deflicker {
            strength: DEFLICKER_STRENGTH,
            scale: DEFLICKER_SCALE,
        }
    }
}

impl Deflicker {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..1.0).contains(&self.strength) {
            return Err(Error::Invalid {
                what: "deflicker strength",
                value: self.strength.to_string(),
                expected: "a value in [0, 1)".into(),
            });
        }
        if !(self.scale > 0.0 && self.scale.is_finite()) {
            return Err(Error::Invalid {
                what: "deflicker scale",
                value: self.scale.to_string(),
                expected: "a finite number of levels > 0".into(),
            });
        }
        Ok(())
    }

    /// The previous output's weight for a mean difference of `m` levels.
    #[must_use]
    pub fn weight(&self, m: f32) -> f32 {
        let u = m / self.scale;
        self.strength * (-u * u).exp()
    }

    /// Pulls `current` toward `previous` (same size; otherwise nothing is
    /// done) at the pixels of `region` (value >= 128; same size).
    pub fn apply(&self, current: &mut RgbImage, previous: &RgbImage, region: &GrayImage) {
        let (w, h) = current.dimensions();
        if previous.dimensions() != (w, h) || region.dimensions() != (w, h) || w == 0 || h == 0 {
            return;
        }
        let (w, h) = (w as usize, h as usize);
        let (c, p) = (current.as_raw(), previous.as_raw());
        // Per pixel the sum of the three channels' absolute differences,
        // then each channel's signed difference `previous - current`.
        let d: Vec<i32> = c
            .chunks_exact(3)
            .zip(p.chunks_exact(3))
            .flat_map(|(a, b)| {
                let diff = |k: usize| i32::from(b[k]) - i32::from(a[k]);
                [
                    diff(0).abs() + diff(1).abs() + diff(2).abs(),
                    diff(0),
                    diff(1),
                    diff(2),
                ]
            })
            .collect();
        // 3x3 sums (clamped to the image) by rows, then by columns, with the
        // neighbourhood's pixel count alongside.
        let mut rows = vec![0i32; 4 * w * h];
        for y in 0..h {
            for x in 0..w {
                for k in 0..4 {
                    rows[4 * (y * w + x) + k] = (x.saturating_sub(1)..=(x + 1).min(w - 1))
                        .map(|xx| d[4 * (y * w + xx) + k])
                        .sum();
                }
            }
        }
        let region = region.as_raw();
        let out = current.as_mut();
        for y in 0..h {
            let (y0, y1) = (y.saturating_sub(1), (y + 1).min(h - 1));
            for x in 0..w {
                let i = y * w + x;
                if region[i] < 128 {
                    continue;
                }
                let sum =
                    |k: usize| -> i32 { (y0..=y1).map(|yy| rows[4 * (yy * w + x) + k]).sum() };
                let n = (y1 - y0 + 1) * ((x + 1).min(w - 1) - x.saturating_sub(1) + 1);
                let m = sum(0) as f32 / (3 * n) as f32;
                let wt = self.weight(m);
                for k in 0..3 {
                    let a = f32::from(out[3 * i + k]);
                    let low = sum(k + 1) as f32 / n as f32;
                    out[3 * i + k] = (a + wt * low).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The obvious per-pixel form: the 3x3 neighbourhood walked directly.
    fn reference(f: &Deflicker, cur: &RgbImage, prev: &RgbImage, region: &GrayImage) -> RgbImage {
        let (w, h) = (cur.width() as i64, cur.height() as i64);
        let mut out = cur.clone();
        for y in 0..h {
            for x in 0..w {
                if region.get_pixel(x as u32, y as u32).0[0] < 128 {
                    continue;
                }
                let (mut s, mut n) = (0.0f64, 0usize);
                for yy in (y - 1)..=(y + 1) {
                    for xx in (x - 1)..=(x + 1) {
                        if xx < 0 || yy < 0 || xx >= w || yy >= h {
                            continue;
                        }
                        let (a, b) = (
                            cur.get_pixel(xx as u32, yy as u32),
                            prev.get_pixel(xx as u32, yy as u32),
                        );
                        for k in 0..3 {
                            s += (f64::from(a.0[k]) - f64::from(b.0[k])).abs();
                        }
                        n += 3;
                    }
                }
                let wt = f.weight((s / n as f64) as f32);
                let a = cur.get_pixel(x as u32, y as u32);
                for k in 0..3 {
                    // The signed difference's 3x3 mean.
                    let mut low = 0.0f64;
                    for yy in (y - 1)..=(y + 1) {
                        for xx in (x - 1)..=(x + 1) {
                            if xx < 0 || yy < 0 || xx >= w || yy >= h {
                                continue;
                            }
                            low += f64::from(prev.get_pixel(xx as u32, yy as u32).0[k])
                                - f64::from(cur.get_pixel(xx as u32, yy as u32).0[k]);
                        }
                    }
                    let v = f32::from(a.0[k]) + wt * (low / (n / 3) as f64) as f32;
                    out.get_pixel_mut(x as u32, y as u32).0[k] = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
        out
    }

    fn image(w: u32, h: u32, bytes: &[u8]) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            let i = ((y * w + x) * 3) as usize % bytes.len();
            image::Rgb([
                bytes[i],
                bytes[(i + 1) % bytes.len()],
                bytes[(i + 2) % bytes.len()],
            ])
        })
    }

    proptest! {
        #[test]
        fn matches_the_per_pixel_reference(
            w in 1u32..12, h in 1u32..12,
            a in proptest::collection::vec(any::<u8>(), 3..200),
            b in proptest::collection::vec(any::<u8>(), 3..200),
            mask in proptest::collection::vec(any::<bool>(), 1..50),
            strength in 0.0f32..0.99, scale in 0.5f32..80.0,
        ) {
            let f = Deflicker { strength, scale };
            let cur = image(w, h, &a);
            // The previous frame: near the current one in places, far in others.
            let prev = RgbImage::from_fn(w, h, |x, y| {
                let c = cur.get_pixel(x, y).0;
                let i = (y * w + x) as usize;
                image::Rgb([0, 1, 2].map(|k| c[k].wrapping_add(b[(i * 3 + k) % b.len()] % 24)))
            });
            let region = GrayImage::from_fn(w, h, |x, y| {
                image::Luma([if mask[((y * w + x) as usize) % mask.len()] { 255 } else { 0 }])
            });
            let mut got = cur.clone();
            f.apply(&mut got, &prev, &region);
            prop_assert_eq!(got, reference(&f, &cur, &prev, &region));
        }
    }

    #[test]
    fn the_current_frames_fine_detail_passes() {
        let f = Deflicker::default();
        let region = GrayImage::from_pixel(20, 20, image::Luma([255]));
        // The previous frame flat, the current one the same grey with a
        // fine checker of +-6 levels (well under the scale: the whole
        // difference would be pulled toward the flat frame).
        let prev = RgbImage::from_pixel(20, 20, image::Rgb([120, 120, 120]));
        let cur = RgbImage::from_fn(20, 20, |x, y| {
            let v = if (x + y) % 2 == 0 { 126 } else { 114 };
            image::Rgb([v, v, v])
        });
        let mut out = cur.clone();
        f.apply(&mut out, &prev, &region);
        // Inside (away from the clamped border) the checker keeps at least
        // 90 % of its contrast; pulled whole it would keep 1 - 0.7 x 0.94.
        for y in 1..19 {
            for x in 1..19 {
                let v = i32::from(out.get_pixel(x, y).0[0]) - 120;
                assert!(v.abs() >= 5, "({x}, {y}): {v}");
            }
        }
    }

    #[test]
    fn flicker_is_smoothed_and_a_real_change_passes_through() {
        let f = Deflicker::default();
        let region = GrayImage::from_pixel(20, 20, image::Luma([255]));
        // A still texture flickering by +-4 levels.
        let base = image(20, 20, &[90, 140, 60, 200, 30, 120, 170]);
        let shift = |img: &RgbImage, d: i16| {
            let mut o = img.clone();
            for v in o.iter_mut() {
                *v = (i16::from(*v) + d).clamp(0, 255) as u8;
            }
            o
        };
        let (mut prev, mut raw_change, mut out_change) = (shift(&base, 4), 0.0, 0.0);
        for t in 1..10 {
            let raw = shift(&base, if t % 2 == 0 { 4 } else { -4 });
            let mut out = raw.clone();
            f.apply(&mut out, &prev, &region);
            let diff = |a: &RgbImage, b: &RgbImage| {
                a.iter()
                    .zip(b.iter())
                    .map(|(x, y)| f64::from(x.abs_diff(*y)))
                    .sum::<f64>()
                    / a.len() as f64
            };
            raw_change += 8.0;
            out_change += diff(&out, &prev);
            prev = out;
        }
        assert!(
            out_change < 0.5 * raw_change,
            "flicker of {out_change} left of {raw_change}"
        );
        // The mouth opens: a change of 80 levels is followed at once.
        let opened = shift(&base, -80);
        let mut out = opened.clone();
        f.apply(&mut out, &base, &region);
        let worst = out
            .iter()
            .zip(opened.iter())
            .map(|(a, b)| a.abs_diff(*b))
            .max();
        assert!(
            worst <= Some(1),
            "a real change was held back by {worst:?} levels"
        );
        // Outside the region nothing changes.
        let mut out = shift(&base, 3);
        f.apply(&mut out, &base, &GrayImage::new(20, 20));
        assert_eq!(out, shift(&base, 3));
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(Deflicker::default().validate().is_ok());
        for (strength, scale) in [(1.0, 25.0), (-0.1, 25.0), (0.5, 0.0), (0.5, f32::NAN)] {
            assert!(Deflicker { strength, scale }.validate().is_err());
        }
    }
}
