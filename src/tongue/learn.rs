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
//!   the same photo, per sRGB channel (in the flash-lit photos; inside a
//!   talking mouth on video a tongue is darker against its lips, and the
//!   renderer relights the tongue to that,
//!   [`crate::pipeline::render::TONGUE_OF_LIPS`]);
//! * [`TongueLook::layout`]: the tongue's local mean colour over its
//!   overall mean on a grid in the tongue's own coordinates (across: the
//!   distance from the midline over the half-width; along: the distance
//!   from the tip over the tongue's width), so the tip and margins come
//!   out redder and the middle paler where real tongues are;
//! * [`TongueLook::outline`]: the tongue's half-width, over its widest,
//!   at each distance from the tip, so the built-in's tip has a real
//!   tongue's long, rounded taper rather than a thumb's flat cap;
//! * [`TongueLook::texture`]: the surface's detail in three bands of size
//!   (box means of radius 0/1, 1/4 and 4/13 px, measured with the photo
//!   resampled so the tongue is [`TEXTURE_WIDTH`] wide, the built-in's
//!   width): per band the detail's contrast, and how much of it each sRGB
//!   channel carries ([`Band`]). The built-in synthesises its surface from
//!   these figures with the same box means ([`super::procedural`]), so it
//!   measures as the photos do.
//!
//! Measured: the tongue is bluer than its lips (over the lips' colour, R
//! 1.09, G 1.13, B 1.34: more magenta, as the segmentation's hue prior also
//! finds), its tip and margins redder than the middle (R/G 1.10 at the tip,
//! 1.15 at the margins, 0.92 in the coated middle), and its detail is
//! faint, 2-3 % of the luma per band, and pale: a brighter speck is less
//! red than the surface around it and a darker one redder (red carries
//! 0.56-0.76 of a band's luma detail, green 1.17-1.30), the whitish
//! filiform papillae on a red ground. The tip tapers over about half the
//! tongue's width: a fortieth of a width from the tip it is a quarter as
//! wide as at its widest, at a quarter of a width three quarters, where the
//! old procedural cap reached full width within a quarter.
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

/// Bins of the outline, from the tip back.
pub const OUTLINE_BINS: usize = 12;
/// How far back the outline reaches, in tongue widths from the tip.
pub const OUTLINE_REACH: f32 = 0.6;

/// The tongue width (px) the texture is measured at: the built-in /e/
/// tongue's in the 241x201 crop.
pub const TEXTURE_WIDTH: f32 = 124.0;
/// The texture's bands: box-mean radii (inner, outer) in px at
/// [`TEXTURE_WIDTH`]; a band's detail is the inner mean over the outer
/// mean, less one.
pub const TEXTURE_BANDS: [(usize, usize); 3] = [(0, 1), (1, 4), (4, 13)];

/// One band of a tongue's surface detail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Standard deviation of the luma's detail in this band.
    pub contrast: f32,
    /// Per sRGB channel, the least-squares slope of the channel's detail on
    /// the luma's: how much of a brighter speck each channel carries.
    pub colour: [f32; 3],
}

/// A tongue's look, as measured on real photos.
#[derive(Debug, Clone, PartialEq)]
pub struct TongueLook {
    /// Mean tongue colour over mean lip colour, per sRGB channel.
    pub of_lips: [f32; 3],
    /// Local mean colour over the tongue's mean, `[along][across]`.
    pub layout: [[[f32; 3]; LAYOUT_ACROSS]; LAYOUT_ALONG],
    /// The half-width over the widest row's, per distance from the tip
    /// (bin `i` holds the rows from `i` to `i + 1` twelfths of
    /// [`OUTLINE_REACH`] widths).
    pub outline: [f32; OUTLINE_BINS],
    /// The surface detail per band of [`TEXTURE_BANDS`].
    pub texture: [Band; 3],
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
    outline: [
        0.258, 0.475, 0.583, 0.661, 0.733, 0.784, 0.834, 0.889, 0.924, 0.943, 0.961, 0.966,
    ],
    texture: [
        Band {
            contrast: 0.0265,
            colour: [0.757, 1.167, 1.118],
        },
        Band {
            contrast: 0.0218,
            colour: [0.564, 1.299, 1.164],
        },
        Band {
            contrast: 0.0287,
            colour: [0.660, 1.226, 1.165],
        },
    ],
    photos: 4,
};

impl TongueLook {
    /// The outline's half-width ratio `along` tongue widths from the tip:
    /// 0 at the tip, linear between bin centres, the last bin's beyond.
    #[must_use]
    pub fn outline_at(&self, along: f32) -> f32 {
        let step = OUTLINE_REACH / OUTLINE_BINS as f32;
        let f = along.max(0.0) / step - 0.5;
        if f < 0.0 {
            // a rounded tip: the half-width of a circle-like end
            return self.outline[0] * (along.max(0.0) / (0.5 * step)).sqrt();
        }
        let i = f.floor() as usize;
        if i + 1 >= OUTLINE_BINS {
            return self.outline[OUTLINE_BINS - 1];
        }
        let t = f - i as f32;
        self.outline[i] + (self.outline[i + 1] - self.outline[i]) * t
    }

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
/// outline and texture, and the lips' mean colour (None when the photo
/// shows too few lip pixels around the tongue).
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoLook {
    /// Mean sRGB colour of the tongue.
    pub tongue: [f32; 3],
    /// Mean sRGB colour of the lips, if the photo shows them.
    pub lips: Option<[f32; 3]>,
    /// As [`TongueLook::layout`].
    pub layout: [[[f32; 3]; LAYOUT_ACROSS]; LAYOUT_ALONG],
    /// As [`TongueLook::outline`].
    pub outline: [f32; OUTLINE_BINS],
    /// As [`TongueLook::texture`] (None: too little tongue away from its
    /// edge to measure it).
    pub texture: Option<[Band; 3]>,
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
    let mut sum = [0f64; 3];
    let mut cells = [[([0f64; 3], 0u32); LAYOUT_ACROSS]; LAYOUT_ALONG];
    let mut outline = [(0f64, 0u32); OUTLINE_BINS];
    for y in 0..h {
        let Some((x0, x1)) = rows[y as usize] else {
            continue;
        };
        let centre = 0.5 * (x0 + x1) as f32;
        let half = (0.5 * (x1 - x0 + 1) as f32).max(1.0);
        let row_along = (y as f32 - tip).abs() / width;
        if row_along < OUTLINE_REACH {
            let i =
                ((row_along / OUTLINE_REACH * OUTLINE_BINS as f32) as usize).min(OUTLINE_BINS - 1);
            outline[i].0 += f64::from(2.0 * half / width);
            outline[i].1 += 1;
        }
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
    // A bin without rows (a tongue shorter than the reach) takes the one
    // before it.
    let mut last = 0.0f32;
    let outline = outline.map(|(s, n)| {
        if n > 0 {
            last = (s / f64::from(n)) as f32;
        }
        last
    });
    let texture = measure_texture(img, mask, width);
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
        outline,
        texture,
    })
}

/// The texture of the tongue `mask` in `img`, whose widest row is `width`
/// px: the photo resampled to [`TEXTURE_WIDTH`], then per band of
/// [`TEXTURE_BANDS`] the detail over the pixels whose outer box lies wholly
/// in the tongue. None when fewer than 200 do.
pub fn measure_texture(img: &RgbImage, mask: &GrayImage, width: f32) -> Option<[Band; 3]> {
    use crate::raster::filter::box_mean;
    use image::imageops::{resize, FilterType};
    let k = TEXTURE_WIDTH / width.max(1.0);
    let (w, h) = img.dimensions();
    let (nw, nh) = (
        ((w as f32 * k).round() as u32).max(1),
        ((h as f32 * k).round() as u32).max(1),
    );
    let small = resize(img, nw, nh, FilterType::Triangle);
    let binary = GrayImage::from_fn(w, h, |x, y| {
        image::Luma([if mask.get_pixel(x, y).0[0] > 0 {
            255
        } else {
            0
        }])
    });
    let small_mask = resize(&binary, nw, nh, FilterType::Triangle);
    let (nw, nh) = (nw as usize, nh as usize);
    let inside: Vec<f32> = small_mask
        .pixels()
        .map(|p| f32::from(u8::from(p.0[0] > 127)))
        .collect();
    let outer = TEXTURE_BANDS.iter().map(|b| b.1).max().unwrap_or(0);
    let whole = box_mean(&inside, nw, nh, outer);
    let keep: Vec<usize> = (0..whole.len()).filter(|&i| whole[i] > 0.999).collect();
    if keep.len() < 200 {
        return None;
    }
    let plane =
        |f: &dyn Fn([u8; 3]) -> f32| -> Vec<f32> { small.pixels().map(|p| f(p.0)).collect() };
    let luma =
        plane(&|p| 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]));
    let channels: [Vec<f32>; 3] = std::array::from_fn(|c| plane(&|p| f32::from(p[c])));
    let detail = |v: &[f32], (inner, outer): (usize, usize)| -> Vec<f32> {
        let a = box_mean(v, nw, nh, inner);
        let b = box_mean(v, nw, nh, outer);
        keep.iter().map(|&i| a[i] / b[i].max(1.0) - 1.0).collect()
    };
    Some(TEXTURE_BANDS.map(|band| {
        let d = detail(&luma, band);
        let n = d.len() as f64;
        let mean = d.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = d
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        let colour = std::array::from_fn(|c| {
            let dc = detail(&channels[c], band);
            let (mut xy, mut xx) = (0f64, 0f64);
            for (&l, &v) in d.iter().zip(&dc) {
                xy += f64::from(l - mean as f32) * f64::from(v);
                xx += f64::from(l - mean as f32).powi(2);
            }
            if xx > 0.0 {
                (xy / xx) as f32
            } else {
                1.0
            }
        });
        Band {
            contrast: var.sqrt() as f32,
            colour,
        }
    }))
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
    let outline = std::array::from_fn(|i| median(photos.iter().map(|p| p.outline[i]).collect()));
    let textures: Vec<&[Band; 3]> = photos.iter().filter_map(|p| p.texture.as_ref()).collect();
    let texture = std::array::from_fn(|b| Band {
        contrast: if textures.is_empty() {
            0.0
        } else {
            median(textures.iter().map(|t| t[b].contrast).collect())
        },
        colour: std::array::from_fn(|c| median(textures.iter().map(|t| t[b].colour[c]).collect())),
    });
    TongueLook {
        of_lips,
        layout,
        outline,
        texture,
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
        // A rectangle is as wide at its tip as anywhere (the first row,
        // one widened by 10 px, is the widest).
        assert!(
            look.outline.iter().all(|&w| (w - 0.8).abs() < 0.01),
            "{:?}",
            look.outline
        );
        assert!(look.lips.is_none(), "grey border is not lips");
        let learned = learn(&[look.clone(), look]);
        assert_eq!(learned.of_lips, [1.0; 3]);
        assert_eq!(learned.photos, 2);
    }

    #[test]
    fn a_flat_tongue_has_no_texture_and_a_speckled_one_pale_specks() {
        let mask = GrayImage::from_fn(160, 160, |x, y| {
            Luma([if (20..140).contains(&x) && (20..140).contains(&y) {
                255
            } else {
                0
            }])
        });
        let flat = RgbImage::from_pixel(160, 160, Rgb([170, 100, 110]));
        let t = measure_photo(&flat, &mask).unwrap().texture.unwrap();
        assert!(t.iter().all(|b| b.contrast < 1e-3), "{t:?}");
        // Every fourth pixel a pale speck: whiter, so less red than the
        // ground in proportion.
        let speckled = RgbImage::from_fn(160, 160, |x, y| {
            if (x * 7 + y * 13) % 4 == 0 {
                Rgb([190, 140, 150])
            } else {
                Rgb([170, 100, 110])
            }
        });
        let t = measure_photo(&speckled, &mask).unwrap().texture.unwrap();
        assert!(t[0].contrast > 0.02, "{t:?}");
        assert!(t[0].colour[0] < 1.0 && t[0].colour[1] > 1.0, "{t:?}");
    }

    #[test]
    fn the_outline_is_zero_at_the_tip_and_interpolated() {
        let mut look = LEARNED.clone();
        look.outline = std::array::from_fn(|i| (i + 1) as f32 / OUTLINE_BINS as f32);
        assert_eq!(look.outline_at(0.0), 0.0);
        let step = OUTLINE_REACH / OUTLINE_BINS as f32;
        assert!((look.outline_at(0.5 * step) - look.outline[0]).abs() < 1e-6);
        let between = look.outline_at(2.0 * step);
        assert!(between > look.outline[1] && between < look.outline[2]);
        assert_eq!(look.outline_at(10.0), look.outline[OUTLINE_BINS - 1]);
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
