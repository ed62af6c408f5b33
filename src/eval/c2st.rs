//! A classifier two-sample test (C2ST) of realism on inner-mouth crops.
//!
//! PSNR and SSIM reward a mouth that is close to the real one pixel by
//! pixel, so a blur that hedges between teeth and cavity scores well while
//! no viewer would take it for a mouth. A two-sample test asks the other
//! question: can the real inner mouths and a method's be told apart at all?
//! Following Lopez-Paz and Oquab (*Revisiting classifier two-sample
//! tests*, ICLR 2017), a classifier is trained to tell them apart and its
//! held-out accuracy is the measure: 0.5 means indistinguishable, 1.0
//! always told apart.
//!
//! # Samples
//!
//! For every measured frame, two samples at the same place: the real
//! frame's inner mouth and the method's output. The place is a
//! [`MouthPatch`]: in the real frame's face-aligned mouth crop at the
//! working scale ([`MouthCrop`], roll removed, inter-eye distance
//! normalised), the bounding box of the inner-lip polygon (landmarks
//! 60-67) grown by [`PATCH_MARGIN`] of its size on each side (at least
//! [`PATCH_MIN_MARGIN`] px, and at least [`PATCH_MIN_HEIGHT`] px tall, so
//! a closed mouth is not stretched into stripes), resampled to
//! [`PATCH_WIDTH`] x [`PATCH_HEIGHT`] px by averaging
//! [`SUPERSAMPLE`]`^2` bilinear samples per pixel. The features are its RGB
//! values and seven statistics of the compared hole: per-channel mean and
//! standard deviation and the mean luma gradient magnitude (central
//! differences), which carry flatness and blur whatever the layout.
//!
//! # Classifier
//!
//! L2-regularised logistic regression on features standardised on the
//! training fold (zero mean, unit variance, then scaled by `1/sqrt(p)`
//! so a sample's squared norm is about 1 whatever the feature count `p`),
//! with a constant feature for the bias (penalised like the rest: the
//! classes are balanced). The loss is the mean log-loss plus
//! `L2_PENALTY / 2 * |w|^2`, [`L2_PENALTY`] fixed rather than tuned (tuning
//! it per clip would need a nested cross-validation on a few dozen
//! frames). There are far more features (1543) than samples, so the
//! weights are solved for in the span of the training samples (`w =
//! X^T a`, the representer theorem): Newton's method with a backtracking
//! line search on `a`, whose system is `n x n` (`n` training samples)
//! instead of `p x p`. It is exact and deterministic.
//!
//! # Cross-validation
//!
//! `k = min(`[`MAX_FOLDS`]`, frames)`-fold, the folds contiguous runs of
//! frames (neighbouring frames are near duplicates: interleaved folds
//! would test on the training set's twins), and a frame's two samples
//! always in the same fold ([`sample_folds`]), so the classifier never
//! sees the real half of the pair it is tested on. The accuracy is over
//! all held-out predictions; `NaN` with fewer than two frames.
//!
//! # Its scale
//!
//! Both samples of a frame are cut at the same place, so the test is
//! above all a test of what a method does differently at one place in
//! every frame. [`Reference`] scores the real frames against themselves
//! a little changed, and `eval` reports it beside the methods: on the 8
//! HDTF and video-retalking clips (40 frames) the real inner mouth moved
//! down by [`REFERENCE_NUDGE`] px (about 0.5 mm) is told apart with a
//! mean accuracy of 0.70 (0.62 to 0.79 per clip), moved by
//! [`REFERENCE_SHIFT`] px (about 1 mm) with 0.83 (0.72 to 0.88), and the
//! real one at [`REFERENCE_LIGHT`] of its light with 0.76 (0.57 to 0.86).

use crate::face::mouth::WORKING_INTER_EYE;
use crate::face::{Landmarks, MouthCrop, MouthGeometry};
use crate::raster::warp::sample_bilinear;
use crate::raster::{GrayImage, Point, RgbImage};

/// Patch width, px.
pub const PATCH_WIDTH: u32 = 32;
/// Patch height, px.
pub const PATCH_HEIGHT: u32 = 16;
/// Margin around the inner-lip polygon's bounding box, as a fraction of
/// its width (resp. height) on each side.
pub const PATCH_MARGIN: f32 = 0.15;
/// Least margin around the inner-lip polygon, px at the working scale.
pub const PATCH_MIN_MARGIN: f32 = 3.0;
/// Least patch height before resampling, px at the working scale.
pub const PATCH_MIN_HEIGHT: f32 = 16.0;
/// Bilinear samples per patch pixel and axis.
pub const SUPERSAMPLE: u32 = 3;
/// Most cross-validation folds.
pub const MAX_FOLDS: usize = 5;
/// The L2 penalty `lambda` of the logistic regression (see the module docs).
pub const L2_PENALTY: f64 = 0.01;
/// Features per sample: the patch's RGB values and seven statistics.
pub const FEATURES: usize = (PATCH_WIDTH * PATCH_HEIGHT * 3) as usize + 7;

/// Where the samples of one frame are cut: see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MouthPatch {
    crop: MouthCrop,
    /// `(x0, y0, x1, y1)` in crop coordinates.
    region: (f32, f32, f32, f32),
}

impl MouthPatch {
    /// The patch of the face `lm` (in the coordinates of the images it
    /// will sample).
    #[must_use]
    pub fn new(lm: &Landmarks) -> Self {
        let geometry = MouthGeometry {
            inter_eye: WORKING_INTER_EYE,
            ..MouthGeometry::default()
        };
        let crop = MouthCrop::new(lm, geometry);
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for p in crop.landmarks_in_crop(lm).inner_lip() {
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        let mx = (PATCH_MARGIN * (x1 - x0)).max(PATCH_MIN_MARGIN);
        let my = (PATCH_MARGIN * (y1 - y0)).max(PATCH_MIN_MARGIN);
        let (mut y0, mut y1) = (y0 - my, y1 + my);
        if y1 - y0 < PATCH_MIN_HEIGHT {
            let c = 0.5 * (y0 + y1);
            y0 = c - PATCH_MIN_HEIGHT / 2.0;
            y1 = c + PATCH_MIN_HEIGHT / 2.0;
        }
        MouthPatch {
            crop,
            region: (x0 - mx, y0, x1 + mx, y1),
        }
    }

    /// The patch's region in the image's coordinates: its four corners
    /// (top left, top right, bottom right, bottom left).
    #[must_use]
    pub fn corners(&self) -> [Point; 4] {
        let (x0, y0, x1, y1) = self.region;
        let f = self.crop.to_frame();
        [(x0, y0), (x1, y0), (x1, y1), (x0, y1)].map(|(x, y)| f.apply(Point::new(x, y)))
    }

    /// The patch of `img`, resampled, as `PATCH_WIDTH x PATCH_HEIGHT`.
    #[must_use]
    pub fn resample(&self, img: &RgbImage) -> RgbImage {
        let (x0, y0, x1, y1) = self.region;
        let (sx, sy) = (
            (x1 - x0) / PATCH_WIDTH as f32,
            (y1 - y0) / PATCH_HEIGHT as f32,
        );
        let f = self.crop.to_frame();
        let n = (SUPERSAMPLE * SUPERSAMPLE) as f32;
        RgbImage::from_fn(PATCH_WIDTH, PATCH_HEIGHT, |i, j| {
            let mut sum = [0f32; 3];
            for a in 0..SUPERSAMPLE {
                for b in 0..SUPERSAMPLE {
                    let u = x0 + sx * (i as f32 + (a as f32 + 0.5) / SUPERSAMPLE as f32);
                    let v = y0 + sy * (j as f32 + (b as f32 + 0.5) / SUPERSAMPLE as f32);
                    let p = sample_bilinear(img, f.apply(Point::new(u, v)));
                    for (s, v) in sum.iter_mut().zip(p.0) {
                        *s += f32::from(v);
                    }
                }
            }
            image::Rgb(sum.map(|s| (s / n).round().clamp(0.0, 255.0) as u8))
        })
    }

    /// The [`FEATURES`] features of `img` (levels / 255): the resampled
    /// patch's RGB values, then the per-channel mean and standard
    /// deviation and the mean luma gradient magnitude over the `hole`
    /// (pixels >= 128; zeros for an empty hole).
    ///
    /// # Panics
    /// If `img` and `hole` differ in size.
    #[must_use]
    pub fn features(&self, img: &RgbImage, hole: &GrayImage) -> Vec<f32> {
        assert_eq!(img.dimensions(), hole.dimensions());
        let mut out: Vec<f32> = self
            .resample(img)
            .as_raw()
            .iter()
            .map(|&v| f32::from(v) / 255.0)
            .collect();
        let (w, h) = img.dimensions();
        let luma = |x: u32, y: u32| {
            let p = img.get_pixel(x.min(w - 1), y.min(h - 1)).0;
            (0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2])) / 255.0
        };
        let (mut s, mut ss, mut grad, mut n) = ([0f64; 3], [0f64; 3], 0f64, 0usize);
        for (x, y, m) in hole.enumerate_pixels() {
            if m.0[0] < 128 {
                continue;
            }
            let p = img.get_pixel(x, y).0;
            for k in 0..3 {
                let v = f64::from(p[k]) / 255.0;
                s[k] += v;
                ss[k] += v * v;
            }
            let gx = 0.5 * (luma(x + 1, y) - luma(x.saturating_sub(1), y));
            let gy = 0.5 * (luma(x, y + 1) - luma(x, y.saturating_sub(1)));
            grad += gx.hypot(gy);
            n += 1;
        }
        let n = n.max(1) as f64;
        out.extend(s.iter().map(|v| (v / n) as f32));
        for (v, vv) in s.iter().zip(&ss) {
            let m = v / n;
            out.push((vv / n - m * m).max(0.0).sqrt() as f32);
        }
        out.push((grad / n) as f32);
        out
    }
}

/// How far [`Reference::Moved`] moves the real inner mouth, px at the
/// working scale (about 1 mm).
pub const REFERENCE_SHIFT: f32 = 2.0;
/// How far [`Reference::Nudged`] moves it (about 0.5 mm).
pub const REFERENCE_NUDGE: f32 = 1.0;
/// The light [`Reference::Darker`] leaves on the real inner mouth.
pub const REFERENCE_LIGHT: f32 = 0.9;

/// A known small change of the real frames, scored by the same test as
/// the methods so that its accuracies read against a scale: how far from
/// 0.5 the test puts a copy of the real mouth that is only a little off.
///
/// The two samples of a frame are cut at the same place, so the test sees
/// whatever a method does differently at a given place in every frame: a
/// mouth drawn [`REFERENCE_SHIFT`] px low, or [`REFERENCE_LIGHT`] as
/// bright, is told from the real one far more easily than noise or blur.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reference {
    /// The compared hole's pixels taken from [`REFERENCE_NUDGE`] px higher
    /// in the real frame.
    Nudged,
    /// The compared hole's pixels taken from [`REFERENCE_SHIFT`] px higher
    /// in the real frame: its content moved down.
    Moved,
    /// The compared hole's pixels at [`REFERENCE_LIGHT`] of their light.
    Darker,
}

impl Reference {
    /// Every reference, in report order.
    pub const ALL: [Reference; 3] = [Reference::Nudged, Reference::Moved, Reference::Darker];

    /// Its name in the reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Reference::Nudged => "real moved 1 px down",
            Reference::Moved => "real moved 2 px down",
            Reference::Darker => "real 10 % darker",
        }
    }

    /// The real mouth box `real` changed inside `hole` (pixels >= 128);
    /// `frame_per_working` frame px make one px at the working scale.
    ///
    /// # Panics
    /// If `real` and `hole` differ in size.
    #[must_use]
    pub fn apply(self, real: &RgbImage, hole: &GrayImage, frame_per_working: f32) -> RgbImage {
        assert_eq!(real.dimensions(), hole.dimensions());
        let mut out = real.clone();
        let by = if self == Reference::Nudged {
            REFERENCE_NUDGE
        } else {
            REFERENCE_SHIFT
        };
        let shift = (by * frame_per_working).round().max(1.0) as u32;
        for (x, y, m) in hole.enumerate_pixels() {
            if m.0[0] < 128 {
                continue;
            }
            let p = match self {
                Reference::Nudged | Reference::Moved => *real.get_pixel(x, y.saturating_sub(shift)),
                Reference::Darker => image::Rgb(
                    real.get_pixel(x, y)
                        .0
                        .map(|v| (f32::from(v) * REFERENCE_LIGHT).round() as u8),
                ),
            };
            out.put_pixel(x, y, p);
        }
        out
    }
}

/// The fold count for `pairs` frames: `min(MAX_FOLDS, pairs)`.
#[must_use]
pub fn fold_count(pairs: usize) -> usize {
    pairs.min(MAX_FOLDS)
}

/// The fold of every sample of `pairs` frames laid out as the C2ST lays
/// them out: the first samples of frames `0..pairs`, then their second
/// samples. Frame `i` is in fold `i * k / pairs` (contiguous runs), both
/// its samples alike.
#[must_use]
pub fn sample_folds(pairs: usize) -> Vec<usize> {
    let k = fold_count(pairs);
    let frame = |i: usize| i * k / pairs.max(1);
    (0..pairs).chain(0..pairs).map(frame).collect()
}

/// The C2ST accuracy of two samples of feature vectors, `a[i]` and `b[i]`
/// from the same frame (see the module docs): the fraction of held-out
/// samples the classifier puts in the right sample. `NaN` with fewer than
/// two frames.
///
/// # Panics
/// If `a` and `b` differ in length or the vectors in size.
#[must_use]
pub fn c2st_accuracy(a: &[Vec<f32>], b: &[Vec<f32>]) -> f64 {
    assert_eq!(a.len(), b.len(), "one sample of each kind per frame");
    let pairs = a.len();
    if pairs < 2 {
        return f64::NAN;
    }
    let x: Vec<&[f32]> = a.iter().chain(b).map(Vec::as_slice).collect();
    let p = x[0].len();
    assert!(
        x.iter().all(|v| v.len() == p),
        "feature vectors differ in size"
    );
    let y: Vec<f64> = (0..2 * pairs)
        .map(|i| f64::from(u8::from(i >= pairs)))
        .collect();
    let folds = sample_folds(pairs);
    let mut right = 0usize;
    for f in 0..fold_count(pairs) {
        let train: Vec<usize> = (0..x.len()).filter(|&i| folds[i] != f).collect();
        let test: Vec<usize> = (0..x.len()).filter(|&i| folds[i] == f).collect();
        let scores = fit_predict(&x, &y, &train, &test);
        right += test
            .iter()
            .zip(&scores)
            .filter(|(&i, &s)| (s > 0.0) == (y[i] > 0.5))
            .count();
    }
    right as f64 / x.len() as f64
}

/// Standardises `x[i]` for `i` in `train` and `test` with the training
/// samples' statistics (see the module docs); rows of `p` values.
fn standardise(x: &[&[f32]], train: &[usize], test: &[usize]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let p = x[0].len();
    let n = train.len() as f64;
    let (mut mean, mut var) = (vec![0f64; p], vec![0f64; p]);
    for &i in train {
        for (m, &v) in mean.iter_mut().zip(x[i]) {
            *m += f64::from(v) / n;
        }
    }
    for &i in train {
        for ((s, &m), &v) in var.iter_mut().zip(&mean).zip(x[i]) {
            *s += (f64::from(v) - m).powi(2) / n;
        }
    }
    let root_p = (p as f64).sqrt();
    // A constant feature carries nothing: it is zeroed.
    let scale: Vec<f64> = var
        .iter()
        .map(|&v| {
            if v > 1e-12 {
                1.0 / (v.sqrt() * root_p)
            } else {
                0.0
            }
        })
        .collect();
    let rows = |idx: &[usize]| -> Vec<Vec<f64>> {
        idx.iter()
            .map(|&i| {
                x[i].iter()
                    .zip(&mean)
                    .zip(&scale)
                    .map(|((&v, &m), &s)| (f64::from(v) - m) * s)
                    .collect()
            })
            .collect()
    };
    (rows(train), rows(test))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `ln(1 + e^m)` without overflow.
fn softplus(m: f64) -> f64 {
    m.max(0.0) + (-m.abs()).exp().ln_1p()
}

fn sigmoid(m: f64) -> f64 {
    if m >= 0.0 {
        1.0 / (1.0 + (-m).exp())
    } else {
        let e = m.exp();
        e / (1.0 + e)
    }
}

/// The dual coefficients `a` (`w = Z^T a`, `Z` the training rows with the
/// constant feature) of the regularised logistic regression on the Gram
/// matrix `k` (`Z Z^T`, row-major `n x n`) and labels `y` in {0, 1}.
fn fit_dual(k: &[f64], y: &[f64], lambda: f64) -> Vec<f64> {
    let n = y.len();
    let nf = n as f64;
    let kmul = |v: &[f64]| -> Vec<f64> { (0..n).map(|i| dot(&k[i * n..(i + 1) * n], v)).collect() };
    let objective = |a: &[f64], m: &[f64]| {
        let loss: f64 = m.iter().zip(y).map(|(&m, &y)| softplus(m) - y * m).sum();
        loss / nf + 0.5 * lambda * dot(a, m)
    };
    let mut a = vec![0f64; n];
    let mut m = vec![0f64; n];
    let mut j = objective(&a, &m);
    for _ in 0..100 {
        let p: Vec<f64> = m.iter().map(|&v| sigmoid(v)).collect();
        // The primal gradient is Z^T u.
        let u: Vec<f64> = (0..n).map(|i| (p[i] - y[i]) / nf + lambda * a[i]).collect();
        let s: Vec<f64> = p.iter().map(|&p| (p * (1.0 - p) / nf).sqrt()).collect();
        // Newton step in the primal, (lambda I + Z^T S^2 Z)^-1 Z^T u, by the
        // Woodbury identity: Z^T da with
        // da = (u - S (lambda I + S K S)^-1 S K u) / lambda.
        let ku = kmul(&u);
        let mut mat = vec![0f64; n * n];
        for r in 0..n {
            for c in 0..n {
                mat[r * n + c] = s[r] * k[r * n + c] * s[c];
            }
            mat[r * n + r] += lambda;
        }
        let rhs: Vec<f64> = (0..n).map(|i| s[i] * ku[i]).collect();
        let sol = cholesky_solve(&mut mat, n, rhs);
        let da: Vec<f64> = (0..n).map(|i| (u[i] - s[i] * sol[i]) / lambda).collect();
        // Newton decrement: g^T H^-1 g = u^T K da.
        let decrement = dot(&ku, &da);
        if decrement < 1e-12 {
            break;
        }
        let kda = kmul(&da);
        let mut t = 1.0;
        loop {
            let a2: Vec<f64> = a.iter().zip(&da).map(|(a, d)| a - t * d).collect();
            let m2: Vec<f64> = m.iter().zip(&kda).map(|(m, d)| m - t * d).collect();
            let j2 = objective(&a2, &m2);
            if j2 <= j - 0.25 * t * decrement || t < 1e-10 {
                a = a2;
                m = m2;
                j = j2;
                break;
            }
            t *= 0.5;
        }
    }
    a
}

/// Solves `mat x = rhs` for a symmetric positive definite `n x n` `mat`
/// (overwritten by its Cholesky factor).
fn cholesky_solve(mat: &mut [f64], n: usize, mut rhs: Vec<f64>) -> Vec<f64> {
    for c in 0..n {
        let mut d = mat[c * n + c];
        for k in 0..c {
            d -= mat[c * n + k] * mat[c * n + k];
        }
        let d = d.max(1e-300).sqrt();
        mat[c * n + c] = d;
        for r in c + 1..n {
            let mut v = mat[r * n + c];
            for k in 0..c {
                v -= mat[r * n + k] * mat[c * n + k];
            }
            mat[r * n + c] = v / d;
        }
    }
    for r in 0..n {
        let mut v = rhs[r];
        for k in 0..r {
            v -= mat[r * n + k] * rhs[k];
        }
        rhs[r] = v / mat[r * n + r];
    }
    for r in (0..n).rev() {
        let mut v = rhs[r];
        for k in r + 1..n {
            v -= mat[k * n + r] * rhs[k];
        }
        rhs[r] = v / mat[r * n + r];
    }
    rhs
}

/// Trains on the samples `train` of `x` (labels `y`) and returns the
/// decision values (> 0: the second sample) of the samples `test`.
fn fit_predict(x: &[&[f32]], y: &[f64], train: &[usize], test: &[usize]) -> Vec<f64> {
    let (ztr, zte) = standardise(x, train, test);
    let n = ztr.len();
    // The constant feature adds 1 to every inner product.
    let mut k = vec![0f64; n * n];
    for r in 0..n {
        for c in r..n {
            let v = dot(&ztr[r], &ztr[c]) + 1.0;
            k[r * n + c] = v;
            k[c * n + r] = v;
        }
    }
    let ytr: Vec<f64> = train.iter().map(|&i| y[i]).collect();
    let a = fit_dual(&k, &ytr, L2_PENALTY);
    zte.iter()
        .map(|t| ztr.iter().zip(&a).map(|(z, a)| a * (dot(z, t) + 1.0)).sum())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Reproducible uniform noise in [0, 1) (xorshift).
    fn noise(n: usize, p: usize, seed: u32, offset: f32) -> Vec<Vec<f32>> {
        let mut s = seed.wrapping_mul(2_654_435_761).max(1);
        (0..n)
            .map(|_| {
                (0..p)
                    .map(|_| {
                        s ^= s << 13;
                        s ^= s >> 17;
                        s ^= s << 5;
                        (s % 10_000) as f32 / 10_000.0 + offset
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn the_references_change_only_the_hole() {
        let real = RgbImage::from_fn(8, 12, |x, y| image::Rgb([(10 * y) as u8, x as u8, 200]));
        let hole = GrayImage::from_fn(8, 12, |x, y| {
            image::Luma([if (2..6).contains(&x) && (5..9).contains(&y) {
                255
            } else {
                0
            }])
        });
        // 1.6 frame px per working px: 2 working px are 3 frame px.
        let moved = Reference::Moved.apply(&real, &hole, 1.6);
        let darker = Reference::Darker.apply(&real, &hole, 1.6);
        let nudged = Reference::Nudged.apply(&real, &hole, 1.6);
        for (x, y, m) in hole.enumerate_pixels() {
            let (r, mv, dk) = (
                real.get_pixel(x, y),
                moved.get_pixel(x, y),
                darker.get_pixel(x, y),
            );
            if m.0[0] < 128 {
                assert_eq!((mv, dk), (r, r), "({x}, {y}) outside the hole");
            } else {
                assert_eq!(mv, real.get_pixel(x, y - 3), "({x}, {y})");
                assert_eq!(
                    nudged.get_pixel(x, y),
                    real.get_pixel(x, y - 2),
                    "({x}, {y})"
                );
                assert_eq!(dk.0, r.0.map(|v| (f32::from(v) * 0.9).round() as u8));
            }
        }
    }

    #[test]
    fn one_distribution_is_a_coin_toss() {
        for seed in 1..4 {
            let acc = c2st_accuracy(
                &noise(150, 200, seed, 0.0),
                &noise(150, 200, seed + 10, 0.0),
            );
            assert!((0.35..0.65).contains(&acc), "seed {seed}: accuracy {acc}");
        }
    }

    #[test]
    fn a_brightness_offset_is_told_apart() {
        let acc = c2st_accuracy(&noise(150, 200, 1, 0.0), &noise(150, 200, 2, 0.1));
        assert!(acc > 0.9, "accuracy {acc}");
        // Also with few frames and far more features than samples.
        let acc = c2st_accuracy(&noise(12, FEATURES, 3, 0.0), &noise(12, FEATURES, 4, 0.1));
        assert!(acc > 0.9, "accuracy {acc}");
        assert!(c2st_accuracy(&noise(1, 5, 1, 0.0), &noise(1, 5, 2, 0.5)).is_nan());
    }

    #[test]
    fn the_dual_newton_solution_is_the_primal_optimum() {
        // At the optimum the primal gradient Z^T (p - y) / n + lambda w
        // vanishes, with w = Z^T a.
        let x = noise(30, 8, 5, 0.0);
        let z: Vec<Vec<f64>> = x
            .iter()
            .map(|r| {
                let mut v: Vec<f64> = r.iter().map(|&v| f64::from(v) - 0.5).collect();
                v.push(1.0);
                v
            })
            .collect();
        let y: Vec<f64> = (0..30)
            .map(|i| f64::from(u8::from(x[i][0] + x[i][1] > 1.0)))
            .collect();
        let n = z.len();
        let k: Vec<f64> = (0..n * n).map(|i| dot(&z[i / n], &z[i % n])).collect();
        let lambda = 0.05;
        let a = fit_dual(&k, &y, lambda);
        let w: Vec<f64> = (0..9)
            .map(|j| (0..n).map(|i| a[i] * z[i][j]).sum())
            .collect();
        for j in 0..9 {
            let g: f64 = (0..n)
                .map(|i| (sigmoid(dot(&w, &z[i])) - y[i]) * z[i][j] / n as f64)
                .sum::<f64>()
                + lambda * w[j];
            assert!(g.abs() < 1e-8, "gradient {j}: {g}");
        }
    }

    #[test]
    fn a_patch_covers_the_inner_lip_polygon() {
        let mut pts = [Point::new(200.0, 200.0); crate::face::LANDMARK_COUNT];
        pts[36..42].fill(Point::new(150.0, 150.0));
        pts[42..48].fill(Point::new(260.0, 160.0));
        for k in 0..12 {
            let a = std::f32::consts::PI + std::f32::consts::TAU * k as f32 / 12.0;
            pts[48 + k] = Point::new(205.0 + 45.0 * a.cos(), 260.0 + 20.0 * a.sin());
        }
        for k in 0..8 {
            let a = std::f32::consts::PI + std::f32::consts::TAU * k as f32 / 8.0;
            pts[60 + k] = Point::new(205.0 + 35.0 * a.cos(), 262.0 + 12.0 * a.sin());
        }
        let lm = Landmarks(pts);
        let patch = MouthPatch::new(&lm);
        let c = patch.corners();
        let poly = crate::raster::mask::polygon(400, 400, &c);
        let inner = crate::raster::mask::polygon(400, 400, &lm.inner_lip());
        let grown = crate::raster::mask::morph(&inner, 2);
        for (p, q) in grown.pixels().zip(poly.pixels()) {
            assert!(p.0[0] < 128 || q.0[0] >= 128, "inner lip outside the patch");
        }
        let img = RgbImage::from_pixel(400, 400, image::Rgb([10, 200, 30]));
        let hole = GrayImage::from_pixel(400, 400, image::Luma([255]));
        let f = patch.features(&img, &hole);
        assert_eq!(f.len(), FEATURES);
        assert!((f[1] - 200.0 / 255.0).abs() < 1e-6);
        assert_eq!(f[FEATURES - 1], 0.0);
    }

    proptest! {
        #[test]
        fn a_frames_two_samples_share_their_fold(pairs in 1usize..400) {
            let folds = sample_folds(pairs);
            let k = fold_count(pairs);
            prop_assert_eq!(folds.len(), 2 * pairs);
            prop_assert!(k <= MAX_FOLDS);
            for i in 0..pairs {
                prop_assert_eq!(folds[i], folds[pairs + i]);
            }
            // Every fold is used, in contiguous runs of frames.
            for f in 0..k {
                prop_assert!(folds[..pairs].contains(&f));
            }
            prop_assert!(folds[..pairs].windows(2).all(|w| w[0] <= w[1]));
        }
    }
}
