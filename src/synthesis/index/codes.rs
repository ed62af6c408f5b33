//! The patch codes and their bound: a patch's 27 halved 2x2-block sums
//! rotated onto the first [`CODE_DIMS`] principal axes of that block space
//! (PCA on a sample of the database, a Jacobi eigen-decomposition) and
//! quantised at [`CODE_SCALE`] units per coefficient. The basis is
//! orthonormal, so the squared distance between two codes, less one unit of
//! rounding per dimension, is a lower bound of the patches' SSD.

#![allow(clippy::needless_range_loop)] // per-dimension loops over codes and matrices

use rayon::prelude::*;

use crate::synthesis::crops::CropSet;
use crate::synthesis::patch::PATCH_SIZE;

/// Dimensions of a patch code (principal axes of the 2x2-block space kept).
pub const CODE_DIMS: usize = 8;

/// Code units per unit of a block-space coefficient.
pub const CODE_SCALE: f32 = 2.0;

/// Block-space dimensions: 3x3 blocks of 2x2 px, RGB.
pub(super) const BLOCK_DIMS: usize = 27;

/// Patches sampled per crop for the PCA.
const PCA_SAMPLES_PER_CROP: usize = 64;

/// A patch code.
pub(super) type Code = [i16; CODE_DIMS];

/// The code's principal axes, transposed: per block-space dimension, its
/// coefficient on each axis.
pub(super) type Axes = [[f32; CODE_DIMS]; BLOCK_DIMS];

/// The 27 halved 2x2-block sums of the patch at byte offset `start` of an
/// image with `stride`-byte rows.
#[inline(always)]
pub(super) fn block_features(img: &[u8], start: usize, stride: usize) -> [f32; BLOCK_DIMS] {
    let mut f = [0f32; BLOCK_DIMS];
    for by in 0..3 {
        let r0 = start + 2 * by * stride;
        let r1 = r0 + stride;
        for bx in 0..3 {
            for c in 0..3 {
                let o = 6 * bx + c;
                let s = u32::from(img[r0 + o])
                    + u32::from(img[r0 + o + 3])
                    + u32::from(img[r1 + o])
                    + u32::from(img[r1 + o + 3]);
                f[(by * 3 + bx) * 3 + c] = s as f32 * 0.5;
            }
        }
    }
    f
}

/// The code of block features `f`: their coordinates on the principal
/// axes, quantised.
#[inline(always)]
pub(super) fn project(axes: &Axes, f: &[f32; BLOCK_DIMS]) -> Code {
    // Accumulated across the code's dimensions (one vector of 8 lanes), so
    // that the compiler vectorises it without reassociating a sum.
    let mut acc = [0f32; CODE_DIMS];
    for (fj, a) in f.iter().zip(axes) {
        for k in 0..CODE_DIMS {
            acc[k] += a[k] * fj;
        }
    }
    acc.map(quantise)
}

/// A block-space coefficient in code units, rounded to even on ties.
#[inline(always)]
pub(super) fn quantise(v: f32) -> i16 {
    (v * CODE_SCALE)
        .round_ties_even()
        .clamp(f32::from(i16::MIN), f32::from(i16::MAX)) as i16
}

/// Squared code distance with one unit of rounding slack per dimension
/// (code units squared): a lower bound of `CODE_SCALE^2 x` the SSD.
#[inline(always)]
pub(super) fn code_bound(a: &Code, b: &Code) -> u32 {
    let mut s = 0u32;
    for j in 0..CODE_DIMS {
        let d = (i32::from(a[j]) - i32::from(b[j]))
            .unsigned_abs()
            .saturating_sub(1);
        s += d * d;
    }
    s
}

/// The largest code bound that can still hide a patch of SSD `ssd` (bounds
/// above it are pruned): `CODE_SCALE^2 x ssd` with a relative margin of
/// 1/256 and an absolute one of 16 for the f32 rounding of the codes.
#[inline(always)]
pub(super) fn bound_limit(ssd: u32) -> u64 {
    let s = u64::from(ssd) * (CODE_SCALE * CODE_SCALE) as u64;
    s + s / 256 + 16
}

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations:
/// eigenvalues and the matrix whose columns are the eigenvectors.
#[allow(clippy::needless_range_loop)] // rows p and q updated together
fn jacobi_eigen(
    mut a: [[f64; BLOCK_DIMS]; BLOCK_DIMS],
) -> ([f64; BLOCK_DIMS], [[f64; BLOCK_DIMS]; BLOCK_DIMS]) {
    const N: usize = BLOCK_DIMS;
    let mut v = [[0f64; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..64 {
        let off: f64 = (0..N)
            .flat_map(|i| (0..N).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..N).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-24 * diag.max(1e-300) {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[p][q].abs() <= 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut e = [0f64; N];
    for (i, ei) in e.iter_mut().enumerate() {
        *ei = a[i][i];
    }
    (e, v)
}

/// A small deterministic generator (splitmix64).
pub(super) fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The principal axes of the block space over a sample of `db`'s patches,
/// largest variance first.
pub(super) fn pca_axes(db: &CropSet) -> Axes {
    let (w, h) = (db.width(), db.height());
    let stride = w * 3;
    let (px, py) = (w - PATCH_SIZE + 1, h - PATCH_SIZE + 1);
    let (sum, outer, n) = (0..db.len())
        .into_par_iter()
        .map(|i| {
            let crop = db.crop(i);
            let mut rng = i as u64 ^ 0x1DE5;
            let mut sum = [0f64; BLOCK_DIMS];
            let mut outer = vec![0f64; BLOCK_DIMS * BLOCK_DIMS];
            for _ in 0..PCA_SAMPLES_PER_CROP {
                let x = (splitmix(&mut rng) % px as u64) as usize;
                let y = (splitmix(&mut rng) % py as u64) as usize;
                let f = block_features(crop, (y * w + x) * 3, stride);
                for a in 0..BLOCK_DIMS {
                    sum[a] += f64::from(f[a]);
                    for b in 0..BLOCK_DIMS {
                        outer[a * BLOCK_DIMS + b] += f64::from(f[a]) * f64::from(f[b]);
                    }
                }
            }
            (sum, outer, PCA_SAMPLES_PER_CROP as f64)
        })
        .reduce(
            || ([0f64; BLOCK_DIMS], vec![0f64; BLOCK_DIMS * BLOCK_DIMS], 0.0),
            |(mut s1, mut o1, n1), (s2, o2, n2)| {
                for (a, b) in s1.iter_mut().zip(s2) {
                    *a += b;
                }
                for (a, b) in o1.iter_mut().zip(o2) {
                    *a += b;
                }
                (s1, o1, n1 + n2)
            },
        );
    let mut cov = [[0f64; BLOCK_DIMS]; BLOCK_DIMS];
    for a in 0..BLOCK_DIMS {
        for b in 0..BLOCK_DIMS {
            cov[a][b] = outer[a * BLOCK_DIMS + b] / n - sum[a] * sum[b] / (n * n);
        }
    }
    let (e, v) = jacobi_eigen(cov);
    let mut order: Vec<usize> = (0..BLOCK_DIMS).collect();
    order.sort_by(|&a, &b| e[b].total_cmp(&e[a]).then(a.cmp(&b)));
    let mut axes = [[0f32; CODE_DIMS]; BLOCK_DIMS];
    for (k, &col) in order.iter().take(CODE_DIMS).enumerate() {
        // Re-normalise in f64 before rounding to f32.
        let norm = (0..BLOCK_DIMS)
            .map(|j| v[j][col] * v[j][col])
            .sum::<f64>()
            .sqrt();
        for j in 0..BLOCK_DIMS {
            axes[j][k] = (v[j][col] / norm) as f32;
        }
    }
    axes
}
