//! The two classical fills the evaluation compares the filter with: a
//! harmonic fill and Telea's fast-marching inpainting.
//!
//! * [`harmonic_fill`]: Poisson image editing with a flat source, i.e. zero
//!   guidance gradient: the hole becomes the smoothest surface that meets
//!   its boundary (Laplace's equation), solved with [`PoissonBlender`] so it
//!   is the same solver the filter blends with.
//! * [`telea`]: A. Telea, *An image inpainting technique based on the fast
//!   marching method*, J. Graphics Tools 9(1), 2004 (the method behind
//!   OpenCV's `INPAINT_TELEA`). The hole is filled from its boundary inwards
//!   in order of the distance `T` to the boundary (fast marching on the
//!   eikonal equation `|grad T| = 1`); each new pixel `p` is a weighted
//!   mean over the already known pixels `q` within `radius`, with the
//!   paper's weights: direction `|(p - q) . grad T(p)| / |p - q|`, distance
//!   `d0^2 / |p - q|^2` and level-set distance `T0 / (1 + |T(p) - T(q)|)`
//!   (`d0 = T0 = 1`). The paper averages first-order estimates
//!   `I(q) + grad I(q) . (p - q)`; at the strong edges of a mouth (lip
//!   against teeth) those overshoot by a hundred levels over a 5 px
//!   radius and clip into coloured streaks (seen on real mouths), so only a
//!   unit step of the first-order term is kept (one level in the direction
//!   of the weighted first-order correction), which is also how OpenCV's
//!   `INPAINT_TELEA` reduces it; the protocol's reference numbers were
//!   measured with OpenCV's.
//!   Implemented here rather than taken from OpenCV to keep the crate free
//!   of a C++ dependency.
//!
//! Both treat mask values >= 128 as the hole and leave other pixels alone.

// Parallel per-pixel arrays are indexed together on purpose.
#![allow(clippy::needless_range_loop)]

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::error::{Error, Result};
use crate::poisson::{PoissonBlender, PoissonOptions};
use crate::raster::{GrayImage, RgbImage};

/// Radius of Telea's neighbourhood, px (OpenCV's documentation examples use
/// 3; 5 reaches across the 3 px dilation of the emptied polygon into the
/// mouth's own pixels).
pub const TELEA_RADIUS: f32 = 5.0;

fn check_sizes(img: &RgbImage, mask: &GrayImage) -> Result<()> {
    if img.dimensions() != mask.dimensions() {
        return Err(Error::Invalid {
            what: "inpainting mask size",
            value: format!("{}x{}", mask.width(), mask.height()),
            expected: format!("{}x{} like the image", img.width(), img.height()),
        });
    }
    Ok(())
}

/// Fills the hole (`mask` >= 128) of `img` with the harmonic interpolation
/// of its boundary. A hole covering the whole image is an error (no
/// boundary); an empty hole leaves the image unchanged.
pub fn harmonic_fill(img: &mut RgbImage, mask: &GrayImage) -> Result<()> {
    check_sizes(img, mask)?;
    if !mask.pixels().any(|p| p.0[0] >= 128) {
        return Ok(());
    }
    let source = RgbImage::from_pixel(img.width(), img.height(), image::Rgb([128, 128, 128]));
    PoissonBlender::new(PoissonOptions::default(), None)?.blend_into(img, &source, (0, 0), mask)?;
    Ok(())
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    Known,
    Band,
    Inside,
}

#[derive(PartialEq)]
struct Queued {
    t: f32,
    i: usize,
}

impl Eq for Queued {}

impl Ord for Queued {
    fn cmp(&self, other: &Self) -> Ordering {
        // Smallest T first; ties by index so the order is deterministic.
        other
            .t
            .total_cmp(&self.t)
            .then_with(|| other.i.cmp(&self.i))
    }
}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

const FAR: f32 = 1.0e6;

/// Fills the hole (`mask` >= 128) of `img` by Telea's fast-marching
/// inpainting with neighbourhood `radius` px (see the module docs). Hole
/// pixels that no known pixel can reach (a hole covering the image) are an
/// error.
pub fn telea(img: &mut RgbImage, mask: &GrayImage, radius: f32) -> Result<()> {
    check_sizes(img, mask)?;
    if !(radius.is_finite() && radius >= 1.0) {
        return Err(Error::Invalid {
            what: "inpainting radius",
            value: radius.to_string(),
            expected: "at least 1 px".into(),
        });
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let n = w * h;
    let hole: Vec<bool> = mask.as_raw().iter().map(|&v| v >= 128).collect();
    if !hole.iter().any(|&b| b) {
        return Ok(());
    }
    if hole.iter().all(|&b| b) {
        return Err(Error::Invalid {
            what: "inpainting mask",
            value: "the whole image".into(),
            expected: "a hole with known pixels around it".into(),
        });
    }
    let mut val: Vec<[f32; 3]> = img
        .pixels()
        .map(|p| [p.0[0] as f32, p.0[1] as f32, p.0[2] as f32])
        .collect();
    let mut state = vec![State::Known; n];
    let mut t = vec![0f32; n];
    let mut heap = BinaryHeap::new();
    let neighbours = |i: usize| {
        let (x, y) = (i % w, i / w);
        let mut v = [usize::MAX; 4];
        if x > 0 {
            v[0] = i - 1;
        }
        if x + 1 < w {
            v[1] = i + 1;
        }
        if y > 0 {
            v[2] = i - w;
        }
        if y + 1 < h {
            v[3] = i + w;
        }
        v
    };
    for i in 0..n {
        if hole[i] {
            state[i] = State::Inside;
            t[i] = FAR;
        }
    }
    // The initial band: known pixels next to the hole.
    for i in 0..n {
        if !hole[i] && neighbours(i).iter().any(|&j| j != usize::MAX && hole[j]) {
            state[i] = State::Band;
            heap.push(Queued { t: 0.0, i });
        }
    }
    let r = radius.ceil() as i64;
    let r2 = radius * radius;
    while let Some(Queued { i, .. }) = heap.pop() {
        if state[i] == State::Known {
            continue;
        }
        state[i] = State::Known;
        for j in neighbours(i) {
            if j == usize::MAX || state[j] != State::Inside {
                continue;
            }
            t[j] = arrival(j, w, h, &t, &state);
            // Estimated while still inside, so its own unknown value never
            // enters its neighbours' gradients.
            val[j] = estimate(j, w, h, r, r2, &val, &t, &state);
            state[j] = State::Band;
            heap.push(Queued { t: t[j], i: j });
        }
    }
    if state.contains(&State::Inside) {
        return Err(Error::Invalid {
            what: "inpainting mask",
            value: "a hole no known pixel reaches".into(),
            expected: "a hole with known pixels around it".into(),
        });
    }
    for (i, p) in img.pixels_mut().enumerate() {
        if hole[i] {
            for k in 0..3 {
                p.0[k] = val[i][k].round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Ok(())
}

/// The first-order upwind solution of `|grad T| = 1` at pixel `i` from its
/// non-inside neighbours (Sethian's update, as in Telea's paper).
fn arrival(i: usize, w: usize, h: usize, t: &[f32], state: &[State]) -> f32 {
    let (x, y) = (i % w, i / w);
    let get = |ok: bool, j: usize| -> f32 {
        if ok && state[j] != State::Inside {
            t[j]
        } else {
            FAR
        }
    };
    let left = get(x > 0, i.wrapping_sub(1));
    let right = get(x + 1 < w, i + 1);
    let up = get(y > 0, i.wrapping_sub(w));
    let down = get(y + 1 < h, i + w);
    let solve = |a: f32, b: f32| -> f32 {
        let (a, b) = (a.min(FAR), b.min(FAR));
        if a < FAR && b < FAR {
            let d = a - b;
            if d.abs() < 1.0 {
                let s = 0.5 * (a + b + (2.0 - d * d).sqrt());
                return s;
            }
            return a.min(b) + 1.0;
        }
        a.min(b) + 1.0
    };
    [
        solve(left, up),
        solve(left, down),
        solve(right, up),
        solve(right, down),
    ]
    .into_iter()
    .fold(FAR, f32::min)
}

/// Central (or one-sided) difference of `f` at `i` along x (dx = 1) or y,
/// using only pixels where `f` gives a value.
fn gradient<F: Fn(usize) -> Option<f32>>(i: usize, w: usize, h: usize, f: F) -> (f32, f32) {
    let (x, y) = (i % w, i / w);
    let d = |prev: Option<usize>, next: Option<usize>| -> f32 {
        let c = f(i);
        let p = prev.and_then(&f);
        let q = next.and_then(&f);
        match (p, c, q) {
            (Some(p), _, Some(q)) => 0.5 * (q - p),
            (None, Some(c), Some(q)) => q - c,
            (Some(p), Some(c), None) => c - p,
            _ => 0.0,
        }
    };
    let gx = d((x > 0).then(|| i - 1), (x + 1 < w).then_some(i + 1));
    let gy = d((y > 0).then(|| i - w), (y + 1 < h).then_some(i + w));
    (gx, gy)
}

#[allow(clippy::too_many_arguments)]
fn estimate(
    p: usize,
    w: usize,
    h: usize,
    r: i64,
    r2: f32,
    val: &[[f32; 3]],
    t: &[f32],
    state: &[State],
) -> [f32; 3] {
    let (px, py) = ((p % w) as i64, (p / w) as i64);
    let known = |j: usize| state[j] != State::Inside;
    let (tx, ty) = gradient(p, w, h, |j| known(j).then(|| t[j]));
    let mut sum = [0f32; 3];
    let mut first_order = [0f32; 3];
    let mut wsum = 0f32;
    for qy in (py - r).max(0)..=(py + r).min(h as i64 - 1) {
        for qx in (px - r).max(0)..=(px + r).min(w as i64 - 1) {
            let q = qy as usize * w + qx as usize;
            if q == p || !known(q) {
                continue;
            }
            let (rx, ry) = ((px - qx) as f32, (py - qy) as f32);
            let d2 = rx * rx + ry * ry;
            if d2 > r2 {
                continue;
            }
            let len = d2.sqrt();
            let dir = ((rx * tx + ry * ty) / len).abs().max(1e-6);
            let dst = 1.0 / d2;
            let lev = 1.0 / (1.0 + (t[p] - t[q]).abs());
            let wq = dir * dst * lev;
            for k in 0..3 {
                let (gx, gy) = gradient(q, w, h, |j| known(j).then(|| val[j][k]));
                sum[k] += wq * val[q][k];
                first_order[k] += wq * (gx * rx + gy * ry);
            }
            wsum += wq;
        }
    }
    if wsum > 0.0 {
        let mut out = [0f32; 3];
        for k in 0..3 {
            out[k] = sum[k] / wsum + first_order[k].signum() * (first_order[k] != 0.0) as u8 as f32;
        }
        out
    } else {
        // Cannot happen for a pixel next to a known one; keep it defined.
        val[p]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::metrics::psnr;
    use crate::raster::{mask, Point};

    fn ramp(w: u32, h: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([(x * 4) as u8, (y * 4) as u8, (100 + (x + y)) as u8])
        })
    }

    fn hole(w: u32, h: u32) -> GrayImage {
        mask::ellipse(w, h, Point::new(24.0, 20.0), 9.0, 6.0)
    }

    #[test]
    fn both_fills_restore_a_linear_ramp_and_leave_the_rest_alone() {
        let truth = ramp(50, 40);
        let m = hole(50, 40);
        let mut emptied = truth.clone();
        for (p, v) in emptied.pixels_mut().zip(m.pixels()) {
            if v.0[0] >= 128 {
                *p = image::Rgb([0, 0, 0]);
            }
        }
        let full = GrayImage::from_pixel(50, 40, image::Luma([255]));
        let before = psnr(&emptied, &truth, &m);
        for which in ["telea", "harmonic"] {
            let mut img = emptied.clone();
            if which == "telea" {
                telea(&mut img, &m, TELEA_RADIUS).unwrap();
            } else {
                harmonic_fill(&mut img, &m).unwrap();
            }
            let after = psnr(&img, &truth, &m);
            // A linear ramp is harmonic: both fills restore it closely
            // (Telea's weighted mean leans towards the nearer side).
            assert!(
                after > 33.0 && after > before + 20.0,
                "{which}: {after:.1} dB (emptied {before:.1} dB)"
            );
            for ((a, b), v) in img.pixels().zip(emptied.pixels()).zip(m.pixels()) {
                if v.0[0] < 128 {
                    assert_eq!(a, b, "{which} changed a known pixel");
                }
            }
            assert!(psnr(&img, &truth, &full) > 40.0);
            assert!(after > before + 15.0);
        }
    }

    #[test]
    fn telea_continues_an_edge_across_the_hole() {
        // A vertical black/white edge through the hole: fast marching along
        // the edge's direction keeps the two sides apart.
        let truth = RgbImage::from_fn(40, 40, |x, _| {
            if x < 20 {
                image::Rgb([20, 20, 20])
            } else {
                image::Rgb([230, 230, 230])
            }
        });
        let m = mask::ellipse(40, 40, Point::new(20.0, 20.0), 5.0, 12.0);
        let mut img = truth.clone();
        for (p, v) in img.pixels_mut().zip(m.pixels()) {
            if v.0[0] >= 128 {
                *p = image::Rgb([128, 0, 128]);
            }
        }
        telea(&mut img, &m, TELEA_RADIUS).unwrap();
        // Away from the edge itself both sides are back to their colours.
        assert!(
            img.get_pixel(16, 20).0[0] < 60,
            "{:?}",
            img.get_pixel(16, 20)
        );
        assert!(
            img.get_pixel(24, 20).0[0] > 190,
            "{:?}",
            img.get_pixel(24, 20)
        );
    }

    #[test]
    fn bad_masks_are_errors_and_an_empty_hole_is_a_no_op() {
        let mut img = ramp(10, 10);
        let before = img.clone();
        assert!(telea(&mut img, &GrayImage::new(9, 10), 5.0).is_err());
        let all = GrayImage::from_pixel(10, 10, image::Luma([255]));
        assert!(telea(&mut img, &all, 5.0).is_err());
        assert!(harmonic_fill(&mut img, &all).is_err());
        telea(&mut img, &GrayImage::new(10, 10), 5.0).unwrap();
        harmonic_fill(&mut img, &GrayImage::new(10, 10)).unwrap();
        assert_eq!(img, before);
        assert!(telea(&mut img, &GrayImage::new(10, 10), 0.5).is_err());
    }
}
