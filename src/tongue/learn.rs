//! What a real tongue looks like, learned from photos of real tongues with
//! their masks, for the built-in tongue ([`super::procedural`]).
//!
//! The built-in tongue's shape is a parametric surface (it has to move
//! through every pose of Table 3), but what makes a tongue read as a
//! tongue is its surface: a colour between the lips' red and the skin's
//! pink, redder at the tip and margins, paler and coated in the middle,
//! and a fine, low-contrast grain of papillae. A procedural surface with
//! hand-set colours looked like a glossy thumb. So the surface is measured
//! on real tongues instead and the built-in draws what was measured:
//!
//! * [`TongueLook::of_lips`]: the tongue's mean colour over the lips' in
//!   the same photo, per sRGB channel. The renderer relights the tongue
//!   from the footage's lips with it, so the tongue takes the frame's light
//!   and colour cast as the lips around it do;
//! * [`TongueLook::layout`]: the tongue's local mean colour over its
//!   overall mean on a grid in the tongue's own coordinates (across: the
//!   distance from the midline over the half-width; along: the distance
//!   from the tip over the tongue's width), so the tip and margins come
//!   out redder and the middle paler where real tongues are;
//! * [`TongueLook::grain`]: the standard deviation of the luma's fine
//!   detail (the luma over its 5x5 box mean) inside the tongue, the
//!   papillae's contrast.
//!
//! Measured: the tongue is bluer than its lips (over the lips' colour, R
//! 1.09, G 1.13, B 1.34: more magenta, as the segmentation's hue prior also
//! finds), its tip and margins redder than the middle (R/G 1.10 at the tip,
//! 1.15 at the margins, 0.92 in the coated middle), and its grain is fine
//! and faint, 4-6 % of the luma on every photo, where the old procedural
//! papillae had about three times that and a specular gloss no photo shows.
//!
//! The figures the built-in uses are [`LEARNED`], measured by [`learn`] on
//! the four labelled TongueSeg photos of `shared/data/tongue` (a test
//! re-measures them there and checks the constants). The photos are not
//! part of the crate; only these numbers are.

use crate::raster::{GrayImage, RgbImage};
use crate::tongue::segment::{segment, MouthClass, SegmentParams};

/// Grid bins across the tongue (|u| from the midline to the margin).
pub const LAYOUT_ACROSS: usize = 4;
/// Grid bins along the tongue (from the tip back, in tongue widths).
pub const LAYOUT_ALONG: usize = 4;
/// How far back the layout reaches, in tongue widths from the tip.
pub const LAYOUT_REACH: f32 = 0.8;

/// A tongue's look, as measured on real photos.
#[derive(Debug, Clone, PartialEq)]
pub struct TongueLook {
    /// Mean tongue colour over mean lip colour, per sRGB channel.
    pub of_lips: [f32; 3],
    /// Local mean colour over the tongue's mean, `[along][across]`.
    pub layout: [[[f32; 3]; LAYOUT_ACROSS]; LAYOUT_ALONG],
    /// Standard deviation of the luma over its 5x5 box mean.
    pub grain: f32,
    /// Photos the figures are the median over.
    pub photos: usize,
}

/// The built-in tongue's look: [`learn`] on the four TongueSeg photos.
/// `cargo run --release --example tongue_look` prints these figures.
pub const LEARNED: TongueLook = TongueLook {
    of_lips: [1.088, 1.125, 1.339],
    layout: [
        [
            [1.063, 0.968, 0.989],
            [1.070, 0.970, 1.003],
            [1.068, 0.961, 0.979],
            [1.028, 0.892, 0.896],
        ],
        [
            [1.059, 1.072, 1.106],
            [1.067, 1.123, 1.141],
            [1.063, 1.066, 1.086],
            [1.032, 0.915, 0.940],
        ],
        [
            [1.038, 1.130, 1.123],
            [1.041, 1.129, 1.126],
            [1.039, 1.073, 1.078],
            [1.014, 0.936, 0.925],
        ],
        [
            [0.985, 1.060, 1.023],
            [0.966, 1.031, 0.997],
            [0.970, 0.990, 0.981],
            [0.929, 0.845, 0.844],
        ],
    ],
    grain: 0.0493,
    photos: 4,
};

impl TongueLook {
    /// The layout's colour ratio at `across` (|u|, 0..1) and `along`
    /// (tongue widths from the tip), bilinear between bin centres.
    #[must_use]
    pub fn layout_at(&self, across: f32, along: f32) -> [f32; 3] {
        let fu = (across.abs().min(1.0) * LAYOUT_ACROSS as f32 - 0.5)
            .clamp(0.0, (LAYOUT_ACROSS - 1) as f32);
        let fv = (along.max(0.0) / LAYOUT_REACH * LAYOUT_ALONG as f32 - 0.5)
            .clamp(0.0, (LAYOUT_ALONG - 1) as f32);
        let (u0, v0) = (fu.floor() as usize, fv.floor() as usize);
        let (u1, v1) = (
            (u0 + 1).min(LAYOUT_ACROSS - 1),
            (v0 + 1).min(LAYOUT_ALONG - 1),
        );
        let (tu, tv) = (fu - u0 as f32, fv - v0 as f32);
        std::array::from_fn(|k| {
            let a = self.layout[v0][u0][k] + (self.layout[v0][u1][k] - self.layout[v0][u0][k]) * tu;
            let b = self.layout[v1][u0][k] + (self.layout[v1][u1][k] - self.layout[v1][u0][k]) * tu;
            a + (b - a) * tv
        })
    }
}

/// One photo's measurement: the tongue's mean colour, its layout, its
/// grain, and the lips' mean colour (None when the photo shows too few lip
/// pixels around the tongue).
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoLook {
    /// Mean sRGB colour of the tongue.
    pub tongue: [f32; 3],
    /// Mean sRGB colour of the lips, if the photo shows them.
    pub lips: Option<[f32; 3]>,
    /// As [`TongueLook::layout`].
    pub layout: [[[f32; 3]; LAYOUT_ACROSS]; LAYOUT_ALONG],
    /// As [`TongueLook::grain`].
    pub grain: f32,
}

/// Measures one photo of a tongue whose mask is `mask` (non-zero: tongue).
/// The tongue may point down (stuck out, tip at the bottom) or up (seen in
/// an open mouth, tip at the top): the tip is the mask's end farther from
/// the mask's widest row. None when the mask holds under 200 pixels.
#[must_use]
pub fn measure_photo(img: &RgbImage, mask: &GrayImage) -> Option<PhotoLook> {
    let (w, h) = img.dimensions();
    let inside = |x: u32, y: u32| mask.get_pixel(x, y).0[0] > 0;
    // Per row: the tongue's extent.
    let rows: Vec<Option<(u32, u32)>> = (0..h)
        .map(|y| {
            let xs: Vec<u32> = (0..w).filter(|&x| inside(x, y)).collect();
            Some((*xs.first()?, *xs.last()?))
        })
        .collect();
    let count: usize = (0..h)
        .map(|y| (0..w).filter(|&x| inside(x, y)).count())
        .sum();
    if count < 200 {
        return None;
    }
    let top = rows.iter().position(Option::is_some)? as f32;
    let bottom = rows.iter().rposition(Option::is_some)? as f32;
    let (widest_y, width) = rows
        .iter()
        .enumerate()
        .filter_map(|(y, r)| r.map(|(a, b)| (y as f32, (b - a + 1) as f32)))
        .fold((0.0, 0.0), |acc, r| if r.1 > acc.1 { r } else { acc });
    // The tip is the end farther from the widest row.
    let tip_at_bottom = bottom - widest_y > widest_y - top;
    let tip = if tip_at_bottom { bottom } else { top };
    let luma =
        |p: [u8; 3]| 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]);
    let mut sum = [0f64; 3];
    let mut cells = [[([0f64; 3], 0u32); LAYOUT_ACROSS]; LAYOUT_ALONG];
    let mut grain = Vec::new();
    for y in 0..h {
        let Some((x0, x1)) = rows[y as usize] else {
            continue;
        };
        let centre = 0.5 * (x0 + x1) as f32;
        let half = (0.5 * (x1 - x0 + 1) as f32).max(1.0);
        for x in x0..=x1 {
            if !inside(x, y) {
                continue;
            }
            let p = img.get_pixel(x, y).0;
            for (s, &v) in sum.iter_mut().zip(&p) {
                *s += f64::from(v);
            }
            let u = ((x as f32 - centre) / half).abs();
            let along = (y as f32 - tip).abs() / width;
            if along < LAYOUT_REACH {
                let iu = ((u * LAYOUT_ACROSS as f32) as usize).min(LAYOUT_ACROSS - 1);
                let iv =
                    ((along / LAYOUT_REACH * LAYOUT_ALONG as f32) as usize).min(LAYOUT_ALONG - 1);
                let c = &mut cells[iv][iu];
                for (s, &v) in c.0.iter_mut().zip(&p) {
                    *s += f64::from(v);
                }
                c.1 += 1;
            }
            // The grain: the luma over its 5x5 mean, where the box lies in
            // the tongue.
            if x >= 2 && y >= 2 && x + 2 < w && y + 2 < h {
                let mut m = 0.0;
                let mut all = true;
                for dy in 0..5 {
                    for dx in 0..5 {
                        let (qx, qy) = (x + dx - 2, y + dy - 2);
                        all &= inside(qx, qy);
                        m += luma(img.get_pixel(qx, qy).0);
                    }
                }
                if all && m > 0.0 {
                    grain.push(luma(p) / (m / 25.0) - 1.0);
                }
            }
        }
    }
    let tongue = sum.map(|s| (s / count as f64) as f32);
    let layout = cells.map(|row| {
        row.map(|(s, n)| {
            if n < 20 {
                [1.0; 3]
            } else {
                std::array::from_fn(|k| (s[k] / f64::from(n)) as f32 / tongue[k].max(1.0))
            }
        })
    });
    let grain = if grain.is_empty() {
        0.0
    } else {
        let n = grain.len() as f32;
        let mean = grain.iter().sum::<f32>() / n;
        (grain.iter().map(|g| (g - mean).powi(2)).sum::<f32>() / n).sqrt()
    };
    // The lips: what the segmentation calls lips, outside the tongue.
    let seg = segment(img, &SegmentParams::default());
    let mut lip_sum = [0f64; 3];
    let mut lips_n = 0usize;
    for y in 0..h {
        for x in 0..w {
            if !inside(x, y) && seg.class(x, y) == MouthClass::Lips {
                for (s, &v) in lip_sum.iter_mut().zip(&img.get_pixel(x, y).0) {
                    *s += f64::from(v);
                }
                lips_n += 1;
            }
        }
    }
    let lips = (lips_n >= 200).then(|| lip_sum.map(|s| (s / lips_n as f64) as f32));
    Some(PhotoLook {
        tongue,
        lips,
        layout,
        grain,
    })
}

/// The look over several photos: the median of each figure (the tongue
/// over lips ratio over the photos that show lips; 1 when none does).
#[must_use]
pub fn learn(photos: &[PhotoLook]) -> TongueLook {
    let median = |mut v: Vec<f32>| -> f32 {
        if v.is_empty() {
            return 1.0;
        }
        v.sort_by(f32::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let of_lips = std::array::from_fn(|k| {
        median(
            photos
                .iter()
                .filter_map(|p| Some(p.tongue[k] / p.lips?[k].max(1.0)))
                .collect(),
        )
    });
    let layout = std::array::from_fn(|v| {
        std::array::from_fn(|u| {
            std::array::from_fn(|k| median(photos.iter().map(|p| p.layout[v][u][k]).collect()))
        })
    });
    TongueLook {
        of_lips,
        layout,
        grain: median(photos.iter().map(|p| p.grain).collect()),
        photos: photos.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Luma, Rgb};

    #[test]
    fn a_tongue_redder_at_its_tip_is_measured_so() {
        // A tongue pointing down: rows 20..80, 40 px wide, redder in its
        // bottom (tip) quarter; lips-coloured border rows above it.
        let (w, h) = (80, 100);
        let mask = GrayImage::from_fn(w, h, |x, y| {
            Luma([if (20..60).contains(&x) && (20..80).contains(&y) {
                255
            } else {
                0
            }])
        });
        let img = RgbImage::from_fn(w, h, |x, y| {
            if mask.get_pixel(x, y).0[0] > 0 {
                if y >= 70 {
                    Rgb([200, 90, 100])
                } else {
                    Rgb([180, 110, 120])
                }
            } else {
                Rgb([150, 150, 150])
            }
        });
        // The widest row is the first, so the tip is at the bottom; the
        // layout's first along-bin (at the tip) is redder than the mean.
        let mut mask = mask;
        for x in 15..65 {
            mask.put_pixel(x, 20, Luma([255]));
        }
        let look = measure_photo(&img, &mask).unwrap();
        let tip = look.layout[0][0];
        let back = look.layout[LAYOUT_ALONG - 1][0];
        assert!(tip[0] > back[0] && tip[1] < back[1], "{tip:?} vs {back:?}");
        assert!(
            look.grain < 0.05,
            "flat colours have little grain: {}",
            look.grain
        );
        assert!(look.lips.is_none(), "grey border is not lips");
        let learned = learn(&[look.clone(), look]);
        assert_eq!(learned.of_lips, [1.0; 3]);
        assert_eq!(learned.photos, 2);
    }

    #[test]
    fn layout_is_interpolated_between_bins() {
        let mut look = LEARNED.clone();
        look.layout[0][0] = [2.0; 3];
        assert_eq!(look.layout_at(0.0, 0.0), [2.0; 3]);
        let far = look.layout_at(1.0, LAYOUT_REACH);
        assert_eq!(far, look.layout[LAYOUT_ALONG - 1][LAYOUT_ACROSS - 1]);
        let mid = look.layout_at(0.25, 0.0)[0];
        assert!(mid < 2.0 && mid > 1.0, "{mid}");
    }
}
