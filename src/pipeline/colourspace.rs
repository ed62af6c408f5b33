//! Re-synthesis in a colour space the footage and the lip database share.
//!
//! The patch search (eq. 3) compares RGB values. A lip database of studio
//! footage has nothing of a frame with a blue cast, a dim room or a
//! generator's pastel skin: the nearest patches are then whatever is
//! closest in colour, not in shape (a highlight for a tooth, skin for a
//! lip), and neighbouring patches come from different people, which reads
//! as speckle and as a rim of another colour along the lips.
//!
//! So the crop is moved into the database's colour statistics before the
//! search and the result moved back: per channel, the mean and standard
//! deviation over the re-synthesised region are mapped onto the database's
//! over the same region of its crops (a Reinhard-style transfer, with the
//! contrast ratio held to [`CONTRAST_RANGE`]), the patches are matched and
//! pasted there, and the inverse map returns them to the frame's colours.
//! Footage whose colours already match the database's is left nearly as it
//! is; footage with a cast is matched by the shapes of its lips and teeth.

use crate::raster::{GrayImage, RgbImage};
use crate::synthesis::LipCrops;

/// Bounds of the ratio of standard deviations in the transfer: a flat,
/// low-contrast frame is not stretched into noise, nor a contrasty one
/// flattened.
pub const CONTRAST_RANGE: (f32, f32) = (0.5, 2.0);

/// Pixels sampled per database crop for its statistics (a regular subset
/// of the region).
const SAMPLES_PER_CROP: usize = 600;

/// Mean and standard deviation per RGB channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelStats {
    /// Means.
    pub mean: [f32; 3],
    /// Standard deviations (at least 1 level).
    pub std: [f32; 3],
}

impl ChannelStats {
    fn from_sums(sum: [f64; 3], sq: [f64; 3], n: f64) -> Option<Self> {
        if n < 1.0 {
            return None;
        }
        let mut mean = [0f32; 3];
        let mut std = [0f32; 3];
        for k in 0..3 {
            let m = sum[k] / n;
            mean[k] = m as f32;
            std[k] = ((sq[k] / n - m * m).max(0.0).sqrt() as f32).max(1.0);
        }
        Some(ChannelStats { mean, std })
    }
}

/// The statistics of `img` where `region` is at least 128.
#[must_use]
pub fn stats_in(img: &RgbImage, region: &GrayImage) -> Option<ChannelStats> {
    let r = region.as_raw();
    stats_where(img, |i| r[i] >= 128)
}

/// The statistics of `img` over the pixels (row-major indices) that
/// `inside` accepts, for a region made of several masks.
#[must_use]
pub fn stats_where(img: &RgbImage, inside: impl Fn(usize) -> bool) -> Option<ChannelStats> {
    let (mut sum, mut sq, mut n) = ([0f64; 3], [0f64; 3], 0f64);
    for (i, p) in img.pixels().enumerate() {
        if !inside(i) {
            continue;
        }
        for k in 0..3 {
            let v = f64::from(p.0[k]);
            sum[k] += v;
            sq[k] += v * v;
        }
        n += 1.0;
    }
    ChannelStats::from_sums(sum, sq, n)
}

/// The statistics of the database's crops over `region` (a mask of the
/// crops' size), from a regular sample of its pixels in every crop.
#[must_use]
pub fn database_stats(lips: &LipCrops, region: &GrayImage) -> Option<ChannelStats> {
    if region.dimensions() != (lips.width() as u32, lips.height() as u32) {
        return None;
    }
    let inside: Vec<usize> = region
        .as_raw()
        .iter()
        .enumerate()
        .filter(|(_, &m)| m >= 128)
        .map(|(i, _)| i)
        .collect();
    if inside.is_empty() {
        return None;
    }
    let step = (inside.len() / SAMPLES_PER_CROP).max(1);
    let (mut sum, mut sq, mut n) = ([0f64; 3], [0f64; 3], 0f64);
    for c in 0..lips.len() {
        let px = lips.crop(c);
        for &i in inside.iter().step_by(step) {
            for k in 0..3 {
                let v = f64::from(px[3 * i + k]);
                sum[k] += v;
                sq[k] += v * v;
            }
            n += 1.0;
        }
    }
    ChannelStats::from_sums(sum, sq, n)
}

/// The per-channel affine map taking `from`'s statistics onto `to`'s:
/// `(gain, offset)` with `v' = gain v + offset`.
#[must_use]
pub fn transfer(from: &ChannelStats, to: &ChannelStats) -> [(f32, f32); 3] {
    std::array::from_fn(|k| {
        let g = (to.std[k] / from.std[k]).clamp(CONTRAST_RANGE.0, CONTRAST_RANGE.1);
        (g, to.mean[k] - g * from.mean[k])
    })
}

/// The inverse of a [`transfer`] map.
#[must_use]
pub fn inverse(map: &[(f32, f32); 3]) -> [(f32, f32); 3] {
    map.map(|(g, o)| (1.0 / g, -o / g))
}

/// Applies `map` to every pixel of `img` (through a table per channel).
pub fn apply_map(img: &mut RgbImage, map: &[(f32, f32); 3]) {
    let lut: [[u8; 256]; 3] = std::array::from_fn(|k| {
        let (g, o) = map[k];
        std::array::from_fn(|v| (v as f32 * g + o).round().clamp(0.0, 255.0) as u8)
    });
    for p in img.pixels_mut() {
        for (v, t) in p.0.iter_mut().zip(&lut) {
            *v = t[usize::from(*v)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Luma, Rgb};

    fn noisy(seed: u32, mean: [f32; 3], amp: f32) -> RgbImage {
        let mut s = seed;
        RgbImage::from_fn(40, 30, |_, _| {
            let mut c = [0u8; 3];
            for k in 0..3 {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let u = (s >> 8) as f32 / (1u32 << 24) as f32 - 0.5;
                c[k] = (mean[k] + amp * u).round().clamp(0.0, 255.0) as u8;
            }
            Rgb(c)
        })
    }

    #[test]
    fn the_map_moves_statistics_onto_the_target_and_back() {
        let all = GrayImage::from_pixel(40, 30, Luma([255]));
        let a = noisy(1, [90.0, 120.0, 200.0], 60.0);
        let b = noisy(2, [170.0, 110.0, 100.0], 100.0);
        let (sa, sb) = (stats_in(&a, &all).unwrap(), stats_in(&b, &all).unwrap());
        let map = transfer(&sa, &sb);
        let mut moved = a.clone();
        apply_map(&mut moved, &map);
        let sm = stats_in(&moved, &all).unwrap();
        for k in 0..3 {
            assert!((sm.mean[k] - sb.mean[k]).abs() < 1.5, "{sm:?} {sb:?}");
            assert!((sm.std[k] - sb.std[k]).abs() < 1.5, "{sm:?} {sb:?}");
        }
        // And back, to within rounding.
        apply_map(&mut moved, &inverse(&map));
        for (p, q) in moved.pixels().zip(a.pixels()) {
            for k in 0..3 {
                assert!(p.0[k].abs_diff(q.0[k]) <= 1);
            }
        }
    }

    #[test]
    fn equal_statistics_give_the_identity_and_contrast_is_bounded() {
        let s = ChannelStats {
            mean: [100.0; 3],
            std: [20.0; 3],
        };
        for (g, o) in transfer(&s, &s) {
            assert!((g - 1.0).abs() < 1e-6 && o.abs() < 1e-4);
        }
        let flat = ChannelStats {
            mean: [100.0; 3],
            std: [1.0; 3],
        };
        assert_eq!(transfer(&flat, &s)[0].0, CONTRAST_RANGE.1);
    }

    #[test]
    fn database_statistics_cover_every_crop() {
        let region = GrayImage::from_pixel(40, 30, Luma([255]));
        let crops = vec![
            RgbImage::from_pixel(40, 30, Rgb([100, 100, 100])),
            RgbImage::from_pixel(40, 30, Rgb([200, 100, 0])),
        ];
        let db = LipCrops::from_images(crops).unwrap();
        let s = database_stats(&db, &region).unwrap();
        assert!((s.mean[0] - 150.0).abs() < 1e-3 && (s.std[0] - 50.0).abs() < 1e-3);
        assert!((s.mean[2] - 50.0).abs() < 1e-3);
        assert!(database_stats(&db, &GrayImage::new(3, 3)).is_none());
    }
}
