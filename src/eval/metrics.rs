//! Image-quality measures restricted to a region: PSNR, SSIM, sharpness
//! (variance of the Laplacian) and temporal error.
//!
//! All measures take a mask (pixels >= 128 count) because what matters is
//! the mouth, not the frame: a whole-frame PSNR would be dominated by the
//! untouched background. SSIM follows Wang et al. 2004 on luma (BT.601) with
//! an 11x11 Gaussian window of sigma 1.5 and the usual constants
//! (K1 = 0.01, K2 = 0.03, L = 255), averaged over the masked pixels.

use crate::raster::{GrayImage, RgbImage};

fn luma(img: &RgbImage) -> Vec<f32> {
    img.pixels()
        .map(|p| 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
        .collect()
}

fn masked(mask: &GrayImage) -> impl Iterator<Item = usize> + '_ {
    mask.as_raw()
        .iter()
        .enumerate()
        .filter(|(_, v)| **v >= 128)
        .map(|(i, _)| i)
}

/// PSNR in dB over the RGB values of the masked pixels (`f64::INFINITY`
/// when identical, `NaN` for an empty mask).
///
/// # Panics
/// If the images and mask differ in size.
#[must_use]
pub fn psnr(a: &RgbImage, b: &RgbImage, mask: &GrayImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    assert_eq!(a.dimensions(), mask.dimensions());
    let (ra, rb) = (a.as_raw(), b.as_raw());
    let (mut se, mut n) = (0.0f64, 0usize);
    for i in masked(mask) {
        for k in 0..3 {
            let d = ra[3 * i + k] as f64 - rb[3 * i + k] as f64;
            se += d * d;
        }
        n += 3;
    }
    if n == 0 {
        return f64::NAN;
    }
    let mse = se / n as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

fn gaussian_blur(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    const R: i64 = 5;
    let sigma = 1.5f32;
    let k: Vec<f32> = (-R..=R)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let ks: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|v| v / ks).collect();
    let clamp = |v: i64, n: usize| v.clamp(0, n as i64 - 1) as usize;
    let mut tmp = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, kv) in k.iter().enumerate() {
                s += kv * src[y * w + clamp(x as i64 + j as i64 - R, w)];
            }
            tmp[y * w + x] = s;
        }
    }
    let mut out = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, kv) in k.iter().enumerate() {
                s += kv * tmp[clamp(y as i64 + j as i64 - R, h) * w + x];
            }
            out[y * w + x] = s;
        }
    }
    out
}

/// Mean SSIM of the luma of `a` and `b` over the masked pixels.
///
/// # Panics
/// If the images and mask differ in size.
#[must_use]
pub fn ssim(a: &RgbImage, b: &RgbImage, mask: &GrayImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    assert_eq!(a.dimensions(), mask.dimensions());
    let (w, h) = (a.width() as usize, a.height() as usize);
    let (x, y) = (luma(a), luma(b));
    let xx: Vec<f32> = x.iter().map(|v| v * v).collect();
    let yy: Vec<f32> = y.iter().map(|v| v * v).collect();
    let xy: Vec<f32> = x.iter().zip(&y).map(|(a, b)| a * b).collect();
    let (mx, my) = (gaussian_blur(&x, w, h), gaussian_blur(&y, w, h));
    let (sxx, syy, sxy) = (
        gaussian_blur(&xx, w, h),
        gaussian_blur(&yy, w, h),
        gaussian_blur(&xy, w, h),
    );
    let c1 = (0.01f64 * 255.0).powi(2);
    let c2 = (0.03f64 * 255.0).powi(2);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for i in masked(mask) {
        let (ux, uy) = (mx[i] as f64, my[i] as f64);
        let vx = (sxx[i] as f64 - ux * ux).max(0.0);
        let vy = (syy[i] as f64 - uy * uy).max(0.0);
        let cxy = sxy[i] as f64 - ux * uy;
        sum +=
            ((2.0 * ux * uy + c1) * (2.0 * cxy + c2)) / ((ux * ux + uy * uy + c1) * (vx + vy + c2));
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// Variance of the 3x3 Laplacian of luma over the masked pixels (a
/// sharpness measure: a blur drives it towards 0).
#[must_use]
pub fn laplacian_variance(img: &RgbImage, mask: &GrayImage) -> f64 {
    assert_eq!(img.dimensions(), mask.dimensions());
    let (w, h) = (img.width() as usize, img.height() as usize);
    let y = luma(img);
    let (mut s, mut ss, mut n) = (0.0f64, 0.0f64, 0usize);
    for i in masked(mask) {
        let (px, py) = (i % w, i / w);
        if px == 0 || py == 0 || px + 1 >= w || py + 1 >= h {
            continue;
        }
        let l = (y[i - 1] + y[i + 1] + y[i - w] + y[i + w] - 4.0 * y[i]) as f64;
        s += l;
        ss += l * l;
        n += 1;
    }
    if n == 0 {
        return f64::NAN;
    }
    let m = s / n as f64;
    ss / n as f64 - m * m
}

/// Accumulates the temporal error of an output sequence against the real
/// one: the mean over consecutive frames of `|(O_t - O_t-1) - (G_t - G_t-1)|`
/// inside a mask (0 = the output moves exactly like the real mouth), with the
/// raw mean `|O_t - O_t-1|` and `|G_t - G_t-1|` beside it.
#[derive(Debug, Clone, Default)]
pub struct TemporalError {
    prev: Option<(RgbImage, RgbImage)>,
    err: f64,
    out_motion: f64,
    real_motion: f64,
    n: u64,
}

impl TemporalError {
    /// A new accumulator.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds frame `t` (output `o`, real `g`) with this frame's mask.
    pub fn push(&mut self, o: &RgbImage, g: &RgbImage, mask: &GrayImage) {
        if let Some((po, pg)) = &self.prev {
            if po.dimensions() == o.dimensions() {
                let (ro, rg, rpo, rpg) = (o.as_raw(), g.as_raw(), po.as_raw(), pg.as_raw());
                let (mut e, mut mo, mut mg, mut n) = (0.0, 0.0, 0.0, 0usize);
                for i in masked(mask) {
                    for k in 0..3 {
                        let j = 3 * i + k;
                        let dout = ro[j] as f64 - rpo[j] as f64;
                        let dreal = rg[j] as f64 - rpg[j] as f64;
                        e += (dout - dreal).abs();
                        mo += dout.abs();
                        mg += dreal.abs();
                    }
                    n += 3;
                }
                if n > 0 {
                    self.err += e / n as f64;
                    self.out_motion += mo / n as f64;
                    self.real_motion += mg / n as f64;
                    self.n += 1;
                }
            }
        }
        self.prev = Some((o.clone(), g.clone()));
    }

    /// Ends the current sequence: the next frame is not compared with the
    /// last one (after a skipped frame or a cut).
    pub fn break_sequence(&mut self) {
        self.prev = None;
    }

    /// (temporal error, mean |O_t - O_t-1|, mean |G_t - G_t-1|), `NaN`s
    /// before two frames.
    #[must_use]
    pub fn result(&self) -> (f64, f64, f64) {
        if self.n == 0 {
            return (f64::NAN, f64::NAN, f64::NAN);
        }
        let n = self.n as f64;
        (self.err / n, self.out_motion / n, self.real_motion / n)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A reproducible noise image (xorshift) for the tests.
    pub(crate) fn noise(w: u32, h: u32, seed: u32) -> RgbImage {
        let mut s = seed.wrapping_mul(2654435761).max(1);
        RgbImage::from_fn(w, h, |_, _| {
            let mut c = [0u8; 3];
            for v in &mut c {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                *v = (s % 256) as u8;
            }
            image::Rgb(c)
        })
    }

    #[test]
    fn identical_images_are_perfect_and_noise_is_not() {
        let a = noise(40, 30, 1);
        let m = GrayImage::from_pixel(40, 30, image::Luma([255]));
        assert_eq!(psnr(&a, &a, &m), f64::INFINITY);
        assert!((ssim(&a, &a, &m) - 1.0).abs() < 1e-6);
        let b = noise(40, 30, 2);
        assert!(psnr(&a, &b, &m) < 10.0);
        assert!(ssim(&a, &b, &m) < 0.1);
    }

    #[test]
    fn psnr_of_a_known_error() {
        let a = RgbImage::from_pixel(10, 10, image::Rgb([100, 100, 100]));
        let b = RgbImage::from_pixel(10, 10, image::Rgb([110, 100, 90]));
        let m = GrayImage::from_pixel(10, 10, image::Luma([255]));
        // MSE = (100 + 0 + 100) / 3
        let expected = 10.0 * (255.0f64 * 255.0 / (200.0 / 3.0)).log10();
        assert!((psnr(&a, &b, &m) - expected).abs() < 1e-9);
    }

    #[test]
    fn blur_lowers_laplacian_variance() {
        let a = noise(64, 64, 3);
        let m = GrayImage::from_pixel(64, 64, image::Luma([255]));
        let blurred = image::imageops::blur(&a, 2.0);
        assert!(laplacian_variance(&blurred, &m) < 0.1 * laplacian_variance(&a, &m));
    }

    #[test]
    fn temporal_error_is_zero_for_the_real_motion_and_high_for_a_frozen_mouth() {
        let m = GrayImage::from_pixel(16, 16, image::Luma([255]));
        let frames: Vec<RgbImage> = (0..5).map(|i| noise(16, 16, i)).collect();
        let mut same = TemporalError::new();
        let mut frozen = TemporalError::new();
        for f in &frames {
            same.push(f, f, &m);
            frozen.push(&frames[0], f, &m);
        }
        assert_eq!(same.result().0, 0.0);
        let (e, out_motion, real_motion) = frozen.result();
        assert_eq!(out_motion, 0.0);
        assert!(e > 50.0 && (e - real_motion).abs() < 1e-9);
    }
}
