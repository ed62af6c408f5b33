//! Compositing the winning patches into the output crop.
//!
//! * [`Seam::Average`]: the paper's way; every pixel is the rounded mean of
//!   the patches covering it (up to four with 50 % overlap). Smooth, but the
//!   mean of four slightly misaligned sources softens fine detail.
//! * [`Seam::MinErrorCut`]: image quilting's minimum-error boundary cut
//!   (Efros and Freeman 2001). Patches are laid in raster order; where a new
//!   patch overlaps pixels already laid, a dynamic-programming path of least
//!   squared difference through the left overlap (top to bottom) and through
//!   the top overlap (left to right) decides which pixels keep the old patch
//!   and which take the new one. Every pixel comes from exactly one source,
//!   so detail stays sharp, and the cut runs where the two agree most.
//!
//! Either way pixels of the keep mask then take the input back (a soft mask
//! blends linearly).

#![allow(clippy::needless_range_loop)] // per-channel loops over 3 values

use super::crops::CropSet;
use super::patch::{PatchGrid, PatchMatch, PATCH_SIZE};

/// How overlapping patches are joined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Seam {
    /// Mean of all covering patches (the paper, METHOD.md 4.4).
    Average,
    /// Minimum-error boundary cut (image quilting).
    #[default]
    MinErrorCut,
}

/// Reusable buffers for compositing.
#[derive(Debug, Default, Clone)]
pub(crate) struct ComposeScratch {
    sum: Vec<u32>,
    count: Vec<u16>,
    filled: Vec<bool>,
}

/// The source pixel of patch `m` at in-patch (u, v), if the patch has a match.
#[inline]
fn src_px<'a>(db: &'a CropSet, m: &PatchMatch, x: usize, y: usize) -> &'a [u8] {
    let w = db.width();
    let sx = (x as isize + m.dx as isize) as usize;
    let sy = (y as isize + m.dy as isize) as usize;
    let i = (sy * w + sx) * 3;
    &db.crop(m.image as usize)[i..i + 3]
}

/// Composes `matches` into `out` (interleaved RGB, crop size). Patches with
/// no match (kept) contribute the input's own pixels.
pub(crate) fn compose(
    db: &CropSet,
    input: &[u8],
    grid: &PatchGrid,
    matches: &[PatchMatch],
    seam: Seam,
    scratch: &mut ComposeScratch,
    out: &mut [u8],
) {
    match seam {
        Seam::Average => average(db, input, grid, matches, scratch, out),
        Seam::MinErrorCut => min_error_cut(db, input, grid, matches, scratch, out),
    }
}

fn average(
    db: &CropSet,
    input: &[u8],
    grid: &PatchGrid,
    matches: &[PatchMatch],
    scratch: &mut ComposeScratch,
    out: &mut [u8],
) {
    let (w, h) = (db.width(), db.height());
    scratch.sum.clear();
    scratch.sum.resize(w * h * 3, 0);
    scratch.count.clear();
    scratch.count.resize(w * h, 0);
    for (p, m) in matches.iter().enumerate() {
        let (x0, y0) = grid.corner(p);
        for y in y0..y0 + PATCH_SIZE {
            for x in x0..x0 + PATCH_SIZE {
                let o = y * w + x;
                let s = if m.is_none() {
                    &input[o * 3..o * 3 + 3]
                } else {
                    src_px(db, m, x, y)
                };
                for c in 0..3 {
                    scratch.sum[o * 3 + c] += u32::from(s[c]);
                }
                scratch.count[o] += 1;
            }
        }
    }
    for o in 0..w * h {
        let n = u32::from(scratch.count[o]);
        for c in 0..3 {
            out[o * 3 + c] = ((scratch.sum[o * 3 + c] + n / 2) / n) as u8;
        }
    }
}

fn sq_diff(a: &[u8], b: &[u8]) -> u32 {
    a.iter()
        .zip(b)
        .map(|(&p, &q)| {
            let d = i32::from(p) - i32::from(q);
            (d * d) as u32
        })
        .sum()
}

/// Least-cost 8-connected path through a `rows x cols` error grid, one cell
/// per row (`along_rows = true`, a vertical cut) or one per column; returns
/// the path's position for each step.
fn dp_cut(err: &[u32], rows: usize, cols: usize, path: &mut [usize]) {
    // err is rows x cols; a vertical path picks one column per row.
    let mut cost = err.to_vec();
    for r in 1..rows {
        for c in 0..cols {
            let mut m = cost[(r - 1) * cols + c];
            if c > 0 {
                m = m.min(cost[(r - 1) * cols + c - 1]);
            }
            if c + 1 < cols {
                m = m.min(cost[(r - 1) * cols + c + 1]);
            }
            cost[r * cols + c] += m;
        }
    }
    let last = &cost[(rows - 1) * cols..rows * cols];
    let mut c = (0..cols).min_by_key(|&c| (last[c], c)).expect("cols > 0");
    path[rows - 1] = c;
    for r in (0..rows - 1).rev() {
        let lo = c.saturating_sub(1);
        let hi = (c + 1).min(cols - 1);
        c = (lo..=hi)
            .min_by_key(|&cc| (cost[r * cols + cc], cc))
            .expect("non-empty");
        path[r] = c;
    }
}

fn min_error_cut(
    db: &CropSet,
    input: &[u8],
    grid: &PatchGrid,
    matches: &[PatchMatch],
    scratch: &mut ComposeScratch,
    out: &mut [u8],
) {
    let (w, h) = (db.width(), db.height());
    scratch.filled.clear();
    scratch.filled.resize(w * h, false);
    let nx = grid.xs.len();
    let mut patch = [[0u8; 3]; PATCH_SIZE * PATCH_SIZE];
    let mut err = [0u32; PATCH_SIZE * PATCH_SIZE];
    let mut vcut = [0usize; PATCH_SIZE];
    let mut hcut = [0usize; PATCH_SIZE];
    for (p, m) in matches.iter().enumerate() {
        let (x0, y0) = grid.corner(p);
        for v in 0..PATCH_SIZE {
            for u in 0..PATCH_SIZE {
                let s = if m.is_none() {
                    let o = ((y0 + v) * w + x0 + u) * 3;
                    &input[o..o + 3]
                } else {
                    src_px(db, m, x0 + u, y0 + v)
                };
                patch[v * PATCH_SIZE + u].copy_from_slice(s);
            }
        }
        // Overlap widths with the left neighbour and the row above.
        let k = p % nx;
        let mrow = p / nx;
        let ow = if k > 0 {
            grid.xs[k - 1] + PATCH_SIZE - x0
        } else {
            0
        };
        let oh = if mrow > 0 {
            grid.ys[mrow - 1] + PATCH_SIZE - y0
        } else {
            0
        };
        for v in 0..PATCH_SIZE {
            for u in 0..PATCH_SIZE {
                let o = (y0 + v) * w + x0 + u;
                err[v * PATCH_SIZE + u] = if scratch.filled[o] {
                    sq_diff(&out[o * 3..o * 3 + 3], &patch[v * PATCH_SIZE + u])
                } else {
                    0
                };
            }
        }
        if ow > 0 {
            let mut e = [0u32; PATCH_SIZE * PATCH_SIZE];
            for v in 0..PATCH_SIZE {
                for u in 0..ow {
                    e[v * ow + u] = err[v * PATCH_SIZE + u];
                }
            }
            dp_cut(&e[..PATCH_SIZE * ow], PATCH_SIZE, ow, &mut vcut);
        }
        if oh > 0 {
            // Transpose: one row per patch column.
            let mut e = [0u32; PATCH_SIZE * PATCH_SIZE];
            for u in 0..PATCH_SIZE {
                for v in 0..oh {
                    e[u * oh + v] = err[v * PATCH_SIZE + u];
                }
            }
            dp_cut(&e[..PATCH_SIZE * oh], PATCH_SIZE, oh, &mut hcut);
        }
        for v in 0..PATCH_SIZE {
            for u in 0..PATCH_SIZE {
                let o = (y0 + v) * w + x0 + u;
                let keep_old =
                    scratch.filled[o] && ((ow > 0 && u < vcut[v]) || (oh > 0 && v < hcut[u]));
                if !keep_old {
                    out[o * 3..o * 3 + 3].copy_from_slice(&patch[v * PATCH_SIZE + u]);
                    scratch.filled[o] = true;
                }
            }
        }
    }
    debug_assert!(scratch.filled.iter().all(|&f| f), "grid covers the crop");
    let _ = h;
}

/// Puts the input back where `keep` says so (255 = input, 0 = synthesis,
/// between = linear blend).
pub(crate) fn apply_keep_mask(input: &[u8], keep: &[u8], out: &mut [u8]) {
    for ((o, i), &k) in out.chunks_exact_mut(3).zip(input.chunks_exact(3)).zip(keep) {
        match k {
            0 => {}
            255 => o.copy_from_slice(i),
            k => {
                let k = u32::from(k);
                for c in 0..3 {
                    o[c] = ((u32::from(i[c]) * k + u32::from(o[c]) * (255 - k) + 127) / 255) as u8;
                }
            }
        }
    }
}
