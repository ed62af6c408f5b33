//! Segmentation of a mouth image into tongue, teeth, lips, cavity and other
//! (skin, retractor), for building a tongue database from a capture
//! (METHOD 3.1: "teeth are removed from these images").
//!
//! ## Method
//!
//! Colour alone separates the parts of an open mouth well once it is in
//! CIE L\*a\*b\* (after a small box blur that removes sensor noise and the
//! papillae's grain):
//!
//! * **teeth**: light and nearly grey (L\* > [`SegmentParams::teeth_min_lightness`],
//!   chroma < [`SegmentParams::teeth_max_chroma`]);
//! * **cavity**: dark (L\* < [`SegmentParams::cavity_max_lightness`]);
//! * **tongue vs lips vs skin**: all reddish, but the tongue's hue angle
//!   h = atan2(b\*, a\*) is the most magenta (measured on the four labelled
//!   photos in `shared/data/tongue`: tongue 5th-95th percentile 3°-30°,
//!   surrounding skin and lips 25°-50°). The threshold is chosen per image
//!   by Otsu's method on the hue histogram of the reddish pixels, clamped to
//!   [`SegmentParams::min_tongue_hue`]..=[`SegmentParams::max_tongue_hue`]
//!   so that an image without a clear second mode does not swallow the lips.
//!
//! The tongue candidates are cleaned with a morphological opening (removes
//! specks), the largest connected region is kept, closed, and its holes are
//! filled (the whitish coating and specular highlights on the dorsum fall
//! outside the hue range but are enclosed by tongue). Lips are the remaining
//! reddish pixels of hue up to [`SegmentParams::lip_hue_margin`] above the
//! tongue threshold.
//!
//! Why not mean shift or a learned model: this needs no model file, runs in
//! a few ms per 241x201 crop, and is explainable; the trade-off is that it
//! assumes neutral, even studio lighting (as the paper does, section 7).
//!
//! **Known limit.** The hue prior is absolute, so coloured light breaks it:
//! in `shared/data/tongue/lp_d9_scream.jpg` (golden light off a yellow wall)
//! the tongue's hue is about 51° against 62° for the skin, above the
//! clamp, and the tongue comes out as "other". A border-relative threshold
//! was tried and scored worse on the four labelled photos. Captures must be
//! filmed under neutral light or white-balanced first.

use std::collections::VecDeque;

use image::Luma;

use crate::raster::{GrayImage, RgbImage, Rgba, RgbaImage};

/// What a pixel of a mouth image shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MouthClass {
    /// The dark inside of the mouth.
    Cavity,
    /// The tongue.
    Tongue,
    /// Teeth.
    Teeth,
    /// Lips (and other reddish mucosa that is not tongue).
    Lips,
    /// Anything else: skin, retractor, background.
    Other,
}

/// Thresholds of [`segment`]. All lightness and chroma values are CIE
/// L\*a\*b\* units, hues in degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentParams {
    /// Box blur radius before classification, px. Default: 2.
    pub blur_radius: u32,
    /// Teeth are lighter than this. Default: 65.
    pub teeth_min_lightness: f32,
    /// Teeth are greyer than this. Default: 15.
    pub teeth_max_chroma: f32,
    /// The cavity is darker than this. Default: 20.
    pub cavity_max_lightness: f32,
    /// Pixels with less chroma than this are not tongue. Default: 6.
    pub min_chroma: f32,
    /// Lowest tongue/lip hue threshold Otsu may choose. Default: 12.
    pub min_tongue_hue: f32,
    /// Highest tongue/lip hue threshold Otsu may choose. Default: 26.
    pub max_tongue_hue: f32,
    /// Lips extend this many degrees above the tongue threshold. Default: 14.
    pub lip_hue_margin: f32,
    /// Opening radius that removes specks, px. Default: 2.
    pub open_radius: u32,
    /// Closing radius that joins the tongue region, px. Default: 3.
    pub close_radius: u32,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            blur_radius: 2,
            teeth_min_lightness: 65.0,
            teeth_max_chroma: 15.0,
            cavity_max_lightness: 20.0,
            min_chroma: 6.0,
            min_tongue_hue: 12.0,
            max_tongue_hue: 26.0,
            lip_hue_margin: 14.0,
            open_radius: 2,
            close_radius: 3,
        }
    }
}

/// A per-pixel classification of a mouth image.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    width: u32,
    height: u32,
    classes: Vec<MouthClass>,
    /// The tongue/lip hue threshold that was used, degrees.
    pub tongue_hue_threshold: f32,
}

impl Segmentation {
    /// Width in px.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in px.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The class of pixel (x, y).
    ///
    /// # Panics
    /// If (x, y) is outside the image.
    #[must_use]
    pub fn class(&self, x: u32, y: u32) -> MouthClass {
        assert!(x < self.width && y < self.height, "pixel outside the image");
        self.classes[(y * self.width + x) as usize]
    }

    /// A 0/255 mask of one class.
    #[must_use]
    pub fn mask(&self, class: MouthClass) -> GrayImage {
        GrayImage::from_fn(self.width, self.height, |x, y| {
            Luma([if self.class(x, y) == class { 255 } else { 0 }])
        })
    }

    /// Fraction of pixels of `class`.
    #[must_use]
    pub fn fraction(&self, class: MouthClass) -> f32 {
        let n = self.classes.iter().filter(|&&c| c == class).count();
        n as f32 / self.classes.len().max(1) as f32
    }
}

/// Converts 8-bit sRGB to CIE L\*a\*b\* (D65).
#[must_use]
pub fn srgb_to_lab(rgb: [u8; 3]) -> [f32; 3] {
    let lin = rgb.map(|c| {
        let c = f32::from(c) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    });
    let x = (0.4124 * lin[0] + 0.3576 * lin[1] + 0.1805 * lin[2]) / 0.9505;
    let y = 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2];
    let z = (0.0193 * lin[0] + 0.1192 * lin[1] + 0.9505 * lin[2]) / 1.089;
    let f = |t: f32| {
        if t > 0.008_856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// Segments a mouth image.
#[must_use]
pub fn segment(img: &RgbImage, params: &SegmentParams) -> Segmentation {
    let (w, h) = img.dimensions();
    let n = (w * h) as usize;
    let mut lab = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
    for (i, p) in img.pixels().enumerate() {
        let l = srgb_to_lab(p.0);
        for c in 0..3 {
            lab[c][i] = l[c];
        }
    }
    for ch in &mut lab {
        *ch = crate::raster::filter::box_mean(
            ch,
            w as usize,
            h as usize,
            params.blur_radius as usize,
        );
    }
    let hue: Vec<f32> = (0..n)
        .map(|i| lab[2][i].atan2(lab[1][i]).to_degrees())
        .collect();
    let chroma: Vec<f32> = (0..n).map(|i| lab[1][i].hypot(lab[2][i])).collect();
    let teeth: Vec<bool> = (0..n)
        .map(|i| lab[0][i] > params.teeth_min_lightness && chroma[i] < params.teeth_max_chroma)
        .collect();
    let cavity: Vec<bool> = (0..n)
        .map(|i| lab[0][i] < params.cavity_max_lightness)
        .collect();
    let reddish: Vec<bool> = (0..n)
        .map(|i| {
            chroma[i] > params.min_chroma
                && (-30.0..70.0).contains(&hue[i])
                && !teeth[i]
                && !cavity[i]
        })
        .collect();
    let hues: Vec<f32> = (0..n).filter(|&i| reddish[i]).map(|i| hue[i]).collect();
    let threshold = otsu(&hues, -10.0, 60.0, 64)
        .unwrap_or(params.max_tongue_hue)
        .clamp(params.min_tongue_hue, params.max_tongue_hue);
    let (wu, hu) = (w as usize, h as usize);
    let mut tongue: Vec<bool> = (0..n).map(|i| reddish[i] && hue[i] < threshold).collect();
    let r = params.open_radius as usize;
    tongue = dilate(&erode(&tongue, wu, hu, r), wu, hu, r);
    tongue = largest_component(&tongue, wu, hu);
    let r = params.close_radius as usize;
    tongue = erode(&dilate(&tongue, wu, hu, r), wu, hu, r);
    tongue = fill_holes(&tongue, wu, hu);
    let classes = (0..n)
        .map(|i| {
            if tongue[i] {
                MouthClass::Tongue
            } else if teeth[i] {
                MouthClass::Teeth
            } else if cavity[i] {
                MouthClass::Cavity
            } else if reddish[i] && hue[i] < threshold + params.lip_hue_margin {
                MouthClass::Lips
            } else {
                MouthClass::Other
            }
        })
        .collect();
    Segmentation {
        width: w,
        height: h,
        classes,
        tongue_hue_threshold: threshold,
    }
}

/// The tongue of `img` as an RGBA layer: tongue pixels opaque, everything
/// else (teeth included) transparent.
///
/// # Panics
/// If `seg` was made from an image of another size.
#[must_use]
pub fn tongue_layer(img: &RgbImage, seg: &Segmentation) -> RgbaImage {
    assert_eq!(
        img.dimensions(),
        (seg.width, seg.height),
        "segmentation size"
    );
    RgbaImage::from_fn(img.width(), img.height(), |x, y| {
        let p = img.get_pixel(x, y).0;
        let a = if seg.class(x, y) == MouthClass::Tongue {
            255
        } else {
            0
        };
        Rgba([p[0], p[1], p[2], a])
    })
}

/// Intersection over union of two equally sized 0/non-0 masks (1 when both
/// are empty).
///
/// # Panics
/// If the masks differ in size.
#[must_use]
pub fn iou(a: &GrayImage, b: &GrayImage) -> f32 {
    assert_eq!(a.dimensions(), b.dimensions(), "mask sizes differ");
    let (mut inter, mut union) = (0u64, 0u64);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let (x, y) = (p[0] > 0, q[0] > 0);
        inter += u64::from(x && y);
        union += u64::from(x || y);
    }
    if union == 0 {
        1.0
    } else {
        inter as f32 / union as f32
    }
}

/// Otsu's threshold of `values` over a `bins`-bin histogram on lo..hi;
/// `None` when fewer than two bins are occupied.
fn otsu(values: &[f32], lo: f32, hi: f32, bins: usize) -> Option<f32> {
    let mut hist = vec![0f64; bins];
    let step = (hi - lo) / bins as f32;
    for &v in values {
        if (lo..hi).contains(&v) {
            let b = (((v - lo) / step) as usize).min(bins - 1);
            hist[b] += 1.0;
        }
    }
    let centre = |k: usize| f64::from(lo + (k as f32 + 0.5) * step);
    let total: f64 = hist.iter().sum();
    let sum: f64 = hist.iter().enumerate().map(|(k, h)| h * centre(k)).sum();
    let (mut w0, mut s0) = (0.0, 0.0);
    let mut best: Option<(f64, usize)> = None;
    for k in 1..bins {
        w0 += hist[k - 1];
        s0 += hist[k - 1] * centre(k - 1);
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (s0 / w0, (sum - s0) / w1);
        let between = w0 * w1 * (m0 - m1).powi(2);
        if best.map_or(true, |(b, _)| between > b) {
            best = Some((between, k));
        }
    }
    best.map(|(_, k)| lo + k as f32 * step)
}

/// Binary erosion with a (2r+1)^2 square; outside the image counts as set
/// (so regions touching the border are not eaten from it).
fn erode(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let inv: Vec<bool> = m.iter().map(|&b| !b).collect();
    dilate(&inv, w, h, r).into_iter().map(|b| !b).collect()
}

/// Binary dilation with a (2r+1)^2 square; separable, O(n) per pass using
/// the distance to the last set pixel.
fn dilate(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return m.to_vec();
    }
    let pass = |src: &[bool], len: usize, count: usize, stride: usize, step: usize| {
        let mut out = vec![false; src.len()];
        for line in 0..count {
            let idx = |k: usize| line * stride + k * step;
            // forward: within r after a set pixel; backward: within r before
            let mut last: Option<usize> = None;
            for k in 0..len {
                if src[idx(k)] {
                    last = Some(k);
                }
                out[idx(k)] = last.is_some_and(|l| k - l <= r);
            }
            let mut next: Option<usize> = None;
            for k in (0..len).rev() {
                if src[idx(k)] {
                    next = Some(k);
                }
                if next.is_some_and(|n| n - k <= r) {
                    out[idx(k)] = true;
                }
            }
        }
        out
    };
    let horizontal = pass(m, w, h, w, 1);
    pass(&horizontal, h, w, 1, w)
}

fn neighbours(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (i % w, i / w);
    [
        (x > 0).then(|| i - 1),
        (x + 1 < w).then(|| i + 1),
        (y > 0).then(|| i - w),
        (y + 1 < h).then(|| i + w),
    ]
    .into_iter()
    .flatten()
}

/// Keeps the largest 4-connected region of `m`.
fn largest_component(m: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut label = vec![0u32; m.len()];
    let (mut best, mut best_size, mut next) = (0u32, 0usize, 0u32);
    let mut queue = VecDeque::new();
    for start in 0..m.len() {
        if !m[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        queue.push_back(start);
        let mut size = 0;
        while let Some(i) = queue.pop_front() {
            size += 1;
            for j in neighbours(i, w, h) {
                if m[j] && label[j] == 0 {
                    label[j] = next;
                    queue.push_back(j);
                }
            }
        }
        if size > best_size {
            (best, best_size) = (next, size);
        }
    }
    label.iter().map(|&l| l != 0 && l == best).collect()
}

/// Sets every unset pixel not 4-connected to the image border.
fn fill_holes(m: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut outside = vec![false; m.len()];
    let mut queue = VecDeque::new();
    for i in 0..m.len() {
        let (x, y) = (i % w, i / w);
        if (x == 0 || y == 0 || x + 1 == w || y + 1 == h) && !m[i] {
            outside[i] = true;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        for j in neighbours(i, w, h) {
            if !m[j] && !outside[j] {
                outside[j] = true;
                queue.push_back(j);
            }
        }
    }
    outside.iter().map(|&o| !o).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn dilate_slow(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
        let r = r as isize;
        (0..m.len())
            .map(|i| {
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                (-r..=r).any(|dy| {
                    (-r..=r).any(|dx| {
                        let (nx, ny) = (x + dx, y + dy);
                        nx >= 0
                            && ny >= 0
                            && nx < w as isize
                            && ny < h as isize
                            && m[(ny as usize) * w + nx as usize]
                    })
                })
            })
            .collect()
    }

    proptest! {
        #[test]
        fn dilation_matches_brute_force(
            w in 1usize..12, h in 1usize..12, r in 0usize..4, bits in prop::collection::vec(any::<bool>(), 144)
        ) {
            let m: Vec<bool> = bits[..w * h].to_vec();
            prop_assert_eq!(dilate(&m, w, h, r), dilate_slow(&m, w, h, r));
        }
    }

    #[test]
    fn holes_are_filled_and_only_the_largest_region_is_kept() {
        let (w, h) = (9, 7);
        let mut m = vec![false; w * h];
        for y in 1..6 {
            for x in 1..6 {
                m[y * w + x] = !(x == 3 && y == 3); // ring with a hole
            }
        }
        m[3 * w + 8] = true; // a speck
        let big = largest_component(&m, w, h);
        assert!(!big[3 * w + 8]);
        let filled = fill_holes(&big, w, h);
        assert!(filled[3 * w + 3]);
        assert_eq!(filled.iter().filter(|&&b| b).count(), 25);
    }

    #[test]
    fn lab_of_known_colours() {
        let white = srgb_to_lab([255, 255, 255]);
        assert!((white[0] - 100.0).abs() < 0.5 && white[1].abs() < 0.5 && white[2].abs() < 0.5);
        let red = srgb_to_lab([255, 0, 0]);
        assert!((red[0] - 53.2).abs() < 0.5 && (red[1] - 80.1).abs() < 1.0);
    }

    #[test]
    fn synthetic_mouth_is_segmented() {
        // skin (hue ~45 deg) around a pink tongue (hue ~10), white teeth on
        // top, a dark cavity strip
        let img = RgbImage::from_fn(80, 60, |x, y| {
            let inside = (x as i32 - 40).pow(2) * 4 + (y as i32 - 38).pow(2) * 9 < 900 * 4;
            if y < 12 && (20..60).contains(&x) {
                image::Rgb([235, 232, 225])
            } else if (12..18).contains(&y) && (20..60).contains(&x) {
                image::Rgb([30, 10, 12])
            } else if inside {
                image::Rgb([190, 105, 125])
            } else {
                image::Rgb([215, 160, 125])
            }
        });
        let seg = segment(&img, &SegmentParams::default());
        assert_eq!(seg.class(40, 40), MouthClass::Tongue);
        assert_eq!(seg.class(40, 5), MouthClass::Teeth);
        assert_eq!(seg.class(40, 15), MouthClass::Cavity);
        assert_eq!(seg.class(2, 2), MouthClass::Other);
        let layer = tongue_layer(&img, &seg);
        assert_eq!(layer.get_pixel(40, 5)[3], 0, "teeth removed");
        assert_eq!(layer.get_pixel(40, 40)[3], 255);
    }
}
