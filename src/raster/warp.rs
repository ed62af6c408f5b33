//! Similarity transforms (rotation, uniform scale, translation) and
//! resampling through them, bilinear or cubic.
//!
//! Every database crop and every placement in the method is "remove the
//! head's roll, scale to the working inter-eye distance, cut a window around
//! the mouth"; that is a similarity, so this is the only warp the crate
//! needs. Sampling outside the source clamps to its border, so crops near
//! the frame edge repeat the edge instead of inventing black.
//!
//! # Why a cubic kernel as well
//!
//! The filter's image goes through several resamplings at arbitrary
//! sub-pixel phases: the frame into the working-scale crop, the teeth
//! layers moved to their predicted edges, the crop back into the frame.
//! Bilinear interpolation at phase 1/2 averages two pixels, a low-pass
//! filter; measured on the evaluation's mouths, the inserted inner mouth
//! kept 0.29 of the real one's Laplacian variance with bilinear sampling
//! on those three paths, 0.57 with the cubic convolution kernel of Keys
//! (*Cubic convolution interpolation for digital image processing*, IEEE
//! Trans. ASSP 1981, `a = -1/2`, the Catmull-Rom spline), which passes
//! through the samples and has a flatter pass band. [`warp_cubic_into`]
//! reads 16 source pixels per output pixel where [`warp_into`] reads 4;
//! with it the `apply` bench took about 5 % longer as a whole
//! (`docs/measurements.md`, "Resampling"). The bilinear warp stays for
//! whatever must not overshoot: the cubic kernel's negative lobes
//! overshoot at a step (clamped to `0..=255`).

use image::{ImageBuffer, Pixel};

use super::Point;

/// `p' = [a -b; b a] p + t`: rotation by `atan2(b, a)`, scale `hypot(a, b)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// `scale * cos(angle)`.
    pub a: f32,
    /// `scale * sin(angle)`.
    pub b: f32,
    /// Translation x.
    pub tx: f32,
    /// Translation y.
    pub ty: f32,
}

impl Similarity {
    /// The identity.
    pub const IDENTITY: Similarity = Similarity {
        a: 1.0,
        b: 0.0,
        tx: 0.0,
        ty: 0.0,
    };

    /// Rotation by `angle` radians and scaling by `scale` about `centre`,
    /// then moving `centre` to `to`.
    #[must_use]
    pub fn about(centre: Point, angle: f32, scale: f32, to: Point) -> Self {
        let (a, b) = (scale * angle.cos(), scale * angle.sin());
        Similarity {
            a,
            b,
            tx: to.x - (a * centre.x - b * centre.y),
            ty: to.y - (b * centre.x + a * centre.y),
        }
    }

    /// Applies the transform to `p`.
    #[must_use]
    pub fn apply(&self, p: Point) -> Point {
        Point::new(
            self.a * p.x - self.b * p.y + self.tx,
            self.b * p.x + self.a * p.y + self.ty,
        )
    }

    /// The uniform scale factor.
    #[must_use]
    pub fn scale(&self) -> f32 {
        self.a.hypot(self.b)
    }

    /// The rotation angle in radians.
    #[must_use]
    pub fn angle(&self) -> f32 {
        self.b.atan2(self.a)
    }

    /// The inverse transform.
    #[must_use]
    pub fn inverse(&self) -> Self {
        let d = self.a * self.a + self.b * self.b;
        let (a, b) = (self.a / d, -self.b / d);
        Similarity {
            a,
            b,
            tx: -(a * self.tx - b * self.ty),
            ty: -(b * self.tx + a * self.ty),
        }
    }

    /// `self` after `first` (`self.apply(first.apply(p))`).
    #[must_use]
    pub fn compose(&self, first: &Similarity) -> Self {
        Similarity {
            a: self.a * first.a - self.b * first.b,
            b: self.b * first.a + self.a * first.b,
            tx: self.a * first.tx - self.b * first.ty + self.tx,
            ty: self.b * first.tx + self.a * first.ty + self.ty,
        }
    }
}

/// Fills `dst` by sampling `src` bilinearly at `dst_to_src(x, y)` for every
/// destination pixel (8-bit images with any channel count).
pub fn warp_into<P>(
    src: &ImageBuffer<P, Vec<u8>>,
    dst: &mut ImageBuffer<P, Vec<u8>>,
    dst_to_src: &Similarity,
) where
    P: Pixel<Subpixel = u8>,
{
    let (w, h) = dst.dimensions();
    warp_rect_into(src, dst, dst_to_src, (0, 0, w, h));
}

/// [`warp_into`] over the destination rectangle `(x0, y0, x1, y1)` (right
/// and bottom exclusive, clipped to `dst`) only; other pixels are untouched.
///
/// Rows are walked left to right with the same per-pixel arithmetic as a
/// direct evaluation, so the result does not depend on the rectangle; the
/// border clamps are skipped where a whole run of samples lies inside.
pub fn warp_rect_into<P>(
    src: &ImageBuffer<P, Vec<u8>>,
    dst: &mut ImageBuffer<P, Vec<u8>>,
    dst_to_src: &Similarity,
    rect: (u32, u32, u32, u32),
) where
    P: Pixel<Subpixel = u8>,
{
    let (c, w) = (P::CHANNEL_COUNT as usize, src.width() as usize);
    let (sw, sh) = (src.width() as i64, src.height() as i64);
    let s = src.as_raw();
    walk(dst, dst_to_src, rect, sw, sh, |px, sx, sy| {
        let (fx0, fy0) = (sx.floor(), sy.floor());
        let (fx, fy) = (sx - fx0, sy - fy0);
        let (xi, yi) = (fx0 as i64, fy0 as i64);
        let (xa, xb, ya, yb) = if xi >= 0 && yi >= 0 && xi + 1 < sw && yi + 1 < sh {
            (xi as usize, xi as usize + 1, yi as usize, yi as usize + 1)
        } else {
            let cx = |v: i64| v.clamp(0, sw - 1) as usize;
            let cy = |v: i64| v.clamp(0, sh - 1) as usize;
            (cx(xi), cx(xi + 1), cy(yi), cy(yi + 1))
        };
        let (r0, r1) = (ya * w, yb * w);
        let (i00, i10, i01, i11) = ((r0 + xa) * c, (r0 + xb) * c, (r1 + xa) * c, (r1 + xb) * c);
        for (k, out) in px.iter_mut().enumerate() {
            let p00 = s[i00 + k] as f32;
            let p10 = s[i10 + k] as f32;
            let p01 = s[i01 + k] as f32;
            let p11 = s[i11 + k] as f32;
            let top = p00 + (p10 - p00) * fx;
            let bot = p01 + (p11 - p01) * fx;
            *out = (top + (bot - top) * fy).round().clamp(0.0, 255.0) as u8;
        }
    });
}

/// Calls `sample(pixel, sx, sy)` for every pixel of `dst` within `rect`
/// (clipped to `dst`), with `(sx, sy)` its position in a source of
/// `sw x sh` pixels under `dst_to_src`; nothing for an empty source.
fn walk<P, F>(
    dst: &mut ImageBuffer<P, Vec<u8>>,
    dst_to_src: &Similarity,
    rect: (u32, u32, u32, u32),
    sw: i64,
    sh: i64,
    mut sample: F,
) where
    P: Pixel<Subpixel = u8>,
    F: FnMut(&mut [u8], f32, f32),
{
    if sw == 0 || sh == 0 {
        return;
    }
    let c = P::CHANNEL_COUNT as usize;
    let (dw, dh) = dst.dimensions();
    let (x0r, y0r) = (rect.0.min(dw), rect.1.min(dh));
    let (x1r, y1r) = (rect.2.min(dw), rect.3.min(dh));
    let t = *dst_to_src;
    let d = dst.as_mut();
    for y in y0r..y1r {
        let yf = y as f32;
        let row = &mut d[(y as usize * dw as usize + x0r as usize) * c
            ..(y as usize * dw as usize + x1r as usize) * c];
        for (px, x) in row.chunks_exact_mut(c).zip(x0r..x1r) {
            let xf = x as f32;
            sample(px, t.a * xf - t.b * yf + t.tx, t.b * xf + t.a * yf + t.ty);
        }
    }
}

/// Keys' cubic convolution weights (`a = -1/2`) of the four samples at
/// offsets -1, 0, 1, 2 from a position `f` in `[0, 1)` past the second.
/// They sum to one, and at `f = 0` they are `[0, 1, 0, 0]`.
#[inline]
#[must_use]
pub fn cubic_weights(f: f32) -> [f32; 4] {
    let (f2, f3) = (f * f, f * f * f);
    [
        -0.5 * f3 + f2 - 0.5 * f,
        1.5 * f3 - 2.5 * f2 + 1.0,
        -1.5 * f3 + 2.0 * f2 + 0.5 * f,
        0.5 * f3 - 0.5 * f2,
    ]
}

/// [`warp_into`] with the cubic convolution kernel ([`cubic_weights`])
/// instead of bilinear interpolation: 4 x 4 source samples per pixel,
/// border clamped, rounded and clamped to `0..=255` (the kernel's negative
/// lobes can overshoot at a step).
pub fn warp_cubic_into<P>(
    src: &ImageBuffer<P, Vec<u8>>,
    dst: &mut ImageBuffer<P, Vec<u8>>,
    dst_to_src: &Similarity,
) where
    P: Pixel<Subpixel = u8>,
{
    let (w, h) = dst.dimensions();
    warp_cubic_rect_into(src, dst, dst_to_src, (0, 0, w, h));
}

/// [`warp_cubic_into`] over the destination rectangle `(x0, y0, x1, y1)`
/// (right and bottom exclusive, clipped to `dst`) only; other pixels are
/// untouched.
pub fn warp_cubic_rect_into<P>(
    src: &ImageBuffer<P, Vec<u8>>,
    dst: &mut ImageBuffer<P, Vec<u8>>,
    dst_to_src: &Similarity,
    rect: (u32, u32, u32, u32),
) where
    P: Pixel<Subpixel = u8>,
{
    let c = P::CHANNEL_COUNT as usize;
    assert!(c <= 4, "at most four channels");
    let (sw, sh) = (src.width() as i64, src.height() as i64);
    let s = src.as_raw();
    let stride = sw as usize * c;
    let mut acc = [0f32; 4];
    walk(dst, dst_to_src, rect, sw, sh, |px, sx, sy| {
        let (fx0, fy0) = (sx.floor(), sy.floor());
        let (wx, wy) = (cubic_weights(sx - fx0), cubic_weights(sy - fy0));
        let (xi, yi) = (fx0 as i64 - 1, fy0 as i64 - 1);
        let col = |i: i64| (xi + i).clamp(0, sw - 1) as usize * c;
        let line = |j: i64| (yi + j).clamp(0, sh - 1) as usize * stride;
        let cols = [col(0), col(1), col(2), col(3)];
        acc[..c].fill(0.0);
        for (j, &wj) in wy.iter().enumerate() {
            let r = line(j as i64);
            for (&ci, &wi) in cols.iter().zip(&wx) {
                let o = r + ci;
                let wji = wj * wi;
                for (a, &v) in acc[..c].iter_mut().zip(&s[o..o + c]) {
                    *a += wji * f32::from(v);
                }
            }
        }
        for (out, &a) in px.iter_mut().zip(&acc[..c]) {
            *out = a.round().clamp(0.0, 255.0) as u8;
        }
    });
}

/// The RGB value of `img` at the real position `p` (bilinear, border
/// clamped), for warps that are not similarities.
#[must_use]
pub fn sample_bilinear(img: &super::RgbImage, p: Point) -> image::Rgb<u8> {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (x0, y0) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - x0, p.y - y0);
    let g = |x: i64, y: i64| img.get_pixel(x.clamp(0, w - 1) as u32, y.clamp(0, h - 1) as u32);
    let (xi, yi) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (g(xi, yi), g(xi + 1, yi), g(xi, yi + 1), g(xi + 1, yi + 1));
    let mut out = [0u8; 3];
    for k in 0..3 {
        let top = a[k] as f32 + (b[k] as f32 - a[k] as f32) * fx;
        let bot = c[k] as f32 + (d[k] as f32 - c[k] as f32) * fx;
        out[k] = (top + (bot - top) * fy).round().clamp(0.0, 255.0) as u8;
    }
    image::Rgb(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::RgbImage;

    #[test]
    fn inverse_and_compose() {
        let t = Similarity::about(Point::new(10.0, 20.0), 0.3, 1.7, Point::new(-4.0, 2.0));
        let p = Point::new(3.0, -8.0);
        let q = t.inverse().apply(t.apply(p));
        assert!(p.distance(q) < 1e-4);
        let u = t.compose(&t.inverse());
        assert!((u.a - 1.0).abs() < 1e-5 && u.b.abs() < 1e-5 && u.tx.abs() < 1e-3);
        assert!(
            t.apply(Point::new(10.0, 20.0))
                .distance(Point::new(-4.0, 2.0))
                < 1e-4
        );
        assert!((t.scale() - 1.7).abs() < 1e-5 && (t.angle() - 0.3).abs() < 1e-5);
    }

    #[test]
    fn identity_warp_is_exact_and_shift_moves_pixels() {
        let mut src = RgbImage::new(16, 12);
        for (x, y, p) in src.enumerate_pixels_mut() {
            *p = image::Rgb([(x * 13) as u8, (y * 17) as u8, ((x + y) * 5) as u8]);
        }
        let mut dst = RgbImage::new(16, 12);
        warp_into(&src, &mut dst, &Similarity::IDENTITY);
        assert_eq!(dst, src);
        let shift = Similarity {
            tx: 2.0,
            ..Similarity::IDENTITY
        };
        warp_into(&src, &mut dst, &shift);
        assert_eq!(dst.get_pixel(3, 4), src.get_pixel(5, 4));
    }

    /// Keys' kernel from its definition (`a = -1/2`), the slow reference.
    fn keys(x: f64) -> f64 {
        let x = x.abs();
        if x < 1.0 {
            1.5 * x * x * x - 2.5 * x * x + 1.0
        } else if x < 2.0 {
            -0.5 * x * x * x + 2.5 * x * x - 4.0 * x + 2.0
        } else {
            0.0
        }
    }

    /// A pixel of the cubic warp summed over the whole source with the
    /// kernel's definition, border clamped.
    fn cubic_reference(src: &RgbImage, t: &Similarity, x: u32, y: u32) -> [f64; 3] {
        let (sx, sy) = (
            f64::from(t.a) * f64::from(x) - f64::from(t.b) * f64::from(y) + f64::from(t.tx),
            f64::from(t.b) * f64::from(x) + f64::from(t.a) * f64::from(y) + f64::from(t.ty),
        );
        let (w, h) = (src.width() as i64, src.height() as i64);
        let mut out = [0f64; 3];
        for j in (sy.floor() as i64 - 3)..=(sy.floor() as i64 + 3) {
            for i in (sx.floor() as i64 - 3)..=(sx.floor() as i64 + 3) {
                let k = keys(sx - i as f64) * keys(sy - j as f64);
                let p = src.get_pixel(i.clamp(0, w - 1) as u32, j.clamp(0, h - 1) as u32);
                for (o, &v) in out.iter_mut().zip(&p.0) {
                    *o += k * f64::from(v);
                }
            }
        }
        out.map(|v| v.round().clamp(0.0, 255.0))
    }

    fn textured(w: u32, h: u32, seed: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            let v = |k: u32| {
                ((x.wrapping_mul(2654435761) ^ y.wrapping_mul(40503) ^ (seed + k))
                    .wrapping_mul(2246822519)
                    >> 24) as u8
            };
            image::Rgb([v(1), v(2), v(3)])
        })
    }

    proptest::proptest! {
        #[test]
        fn the_cubic_warp_matches_the_kernels_definition(
            angle in -0.5f32..0.5, scale in 0.6f32..1.6,
            tx in -6.0f32..6.0, ty in -6.0f32..6.0, seed in 0u32..1000,
        ) {
            let src = textured(20, 16, seed);
            let t = Similarity {
                a: scale * angle.cos(),
                b: scale * angle.sin(),
                tx,
                ty,
            };
            let mut dst = RgbImage::new(18, 14);
            warp_cubic_into(&src, &mut dst, &t);
            for (x, y, p) in dst.enumerate_pixels() {
                let r = cubic_reference(&src, &t, x, y);
                for (k, (&v, &rv)) in p.0.iter().zip(&r).enumerate() {
                    proptest::prop_assert!(
                        (f64::from(v) - rv).abs() <= 1.0,
                        "({x}, {y}) channel {k}: {v} against {rv}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_cubic_warp_is_exact_at_whole_pixels_and_keeps_a_flat_image() {
        let src = textured(16, 12, 7);
        let mut dst = RgbImage::new(16, 12);
        warp_cubic_into(&src, &mut dst, &Similarity::IDENTITY);
        assert_eq!(dst, src);
        let shift = Similarity {
            tx: -3.0,
            ty: 2.0,
            ..Similarity::IDENTITY
        };
        warp_cubic_into(&src, &mut dst, &shift);
        assert_eq!(dst.get_pixel(5, 4), src.get_pixel(2, 6));
        let flat = RgbImage::from_pixel(10, 10, image::Rgb([40, 128, 250]));
        let mut out = RgbImage::new(10, 10);
        let t = Similarity::about(Point::new(5.0, 5.0), 0.4, 1.3, Point::new(4.6, 5.2));
        warp_cubic_into(&flat, &mut out, &t);
        assert!(out.pixels().all(|p| p.0 == [40, 128, 250]));
    }

    #[test]
    fn a_half_pixel_shift_keeps_more_detail_cubic_than_bilinear() {
        // Fine detail: a pattern of period 3 px. At a half-pixel shift
        // bilinear averages neighbours; the cubic kernel keeps more of the
        // swing.
        let src = RgbImage::from_fn(30, 8, |x, _| {
            let v = [40u8, 200, 120][(x % 3) as usize];
            image::Rgb([v, v, v])
        });
        let shift = Similarity {
            tx: 0.5,
            ..Similarity::IDENTITY
        };
        let spread = |img: &RgbImage| {
            let row: Vec<f64> = (4..24)
                .map(|x| f64::from(img.get_pixel(x, 4).0[0]))
                .collect();
            let m = row.iter().sum::<f64>() / row.len() as f64;
            row.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / row.len() as f64
        };
        let (mut lin, mut cub) = (RgbImage::new(30, 8), RgbImage::new(30, 8));
        warp_into(&src, &mut lin, &shift);
        warp_cubic_into(&src, &mut cub, &shift);
        assert!(
            spread(&cub) > 1.4 * spread(&lin),
            "variance {} against bilinear {}",
            spread(&cub),
            spread(&lin)
        );
    }
}
