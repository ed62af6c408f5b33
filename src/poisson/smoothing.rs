//! Temporal smoothing of the boundary offset, against flicker: the state a
//! [`PoissonBlender`](super::PoissonBlender) keeps per angle around the
//! region (see [`BoundarySmoothing`]).

#![allow(clippy::needless_range_loop)] // per-channel loops over 3 values

use super::grid::{Grid, MASK_INSIDE};
use crate::raster::GrayImage;

/// Most angle sectors [`BoundarySmoothing::angle_bins`] may have.
pub const MAX_ANGLE_BINS: usize = 4096;

/// Temporal smoothing of the boundary offset.
///
/// Blending frame by frame makes the region's colour follow the noise of its
/// boundary. [`PoissonBlender`](super::PoissonBlender) can smooth the
/// boundary offset (frame minus source on the boundary) over time. The
/// region moves every frame, so the smoothed state is not kept per pixel but
/// per angle around the mask's centroid: each frame, the offsets of the
/// boundary pixels are averaged in [`BoundarySmoothing::angle_bins`]
/// sectors, each sector's average is blended with its smoothed value of the
/// previous frame (an exponential moving average), clamped to within
/// [`BoundarySmoothing::max_deviation`] of the current average (so the seam
/// error stays bounded and a real change, a cut or a head turn, is followed
/// at once), and the difference is added back to every boundary pixel,
/// interpolated linearly between sectors. The pixel-to-pixel detail of the
/// current boundary is kept; only its slowly varying part is smoothed over
/// time, which is the part that spreads deep into the region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundarySmoothing {
    /// Weight of the previous frame's smoothed offset in the moving average,
    /// in 0..1. Default: 0.8.
    pub previous_weight: f32,
    /// Largest allowed difference between the smoothed and the current
    /// boundary offset, in 8-bit levels (bounds the seam). Default: 4.
    pub max_deviation: f32,
    /// Sectors around the region's centroid in which the offset is averaged
    /// and smoothed (the state that survives a moving region). Default: 64.
    pub angle_bins: usize,
}

impl Default for BoundarySmoothing {
    fn default() -> Self {
        BoundarySmoothing {
            previous_weight: 0.8,
            max_deviation: 4.0,
            angle_bins: 64,
        }
    }
}

/// Replaces each boundary offset's slowly varying part (its sector's
/// mean) by that mean smoothed over time; see [`BoundarySmoothing`].
#[allow(clippy::too_many_arguments)]
pub(super) fn smooth_offsets(
    sectors: &mut Vec<Option<[f32; 3]>>,
    sm: &BoundarySmoothing,
    mask: &GrayImage,
    origin: (i64, i64),
    bxy: (i64, i64),
    g: &Grid,
    ring: &[usize],
    in_src: &[bool],
    offset: &mut [[f32; 3]],
) {
    // The mask's centroid in frame coordinates (unclipped, so a region
    // leaving the frame keeps its centre).
    let (mut cx, mut cy, mut cn) = (0f64, 0f64, 0f64);
    for (x, y, v) in mask.enumerate_pixels() {
        if v.0[0] >= MASK_INSIDE {
            cx += f64::from(x);
            cy += f64::from(y);
            cn += 1.0;
        }
    }
    let (cx, cy) = (cx / cn + origin.0 as f64, cy / cn + origin.1 as f64);
    let bins = sm.angle_bins;
    if sectors.len() != bins {
        *sectors = vec![None; bins];
    }
    let st = g.stride();
    // Position of a boundary cell in sectors, 0..bins.
    let sector_pos: Vec<f64> = ring
        .iter()
        .map(|&a| {
            let (i, j) = ((a % st) as i64 - 1, (a / st) as i64 - 1);
            let (x, y) = ((bxy.0 + i) as f64, (bxy.1 + j) as f64);
            let ang = (y - cy).atan2(x - cx);
            (ang / std::f64::consts::TAU + 0.5) * bins as f64
        })
        .collect();
    let mut sum = vec![[0f64; 3]; bins];
    let mut count = vec![0usize; bins];
    for (k, &a) in ring.iter().enumerate() {
        if !in_src[a] {
            continue;
        }
        let b = (sector_pos[k] as usize).min(bins - 1);
        for c in 0..3 {
            sum[b][c] += f64::from(offset[k][c]);
        }
        count[b] += 1;
    }
    let w = sm.previous_weight;
    let mut delta = vec![[0f32; 3]; bins];
    for b in 0..bins {
        if count[b] == 0 {
            continue;
        }
        let m = sum[b].map(|v| (v / count[b] as f64) as f32);
        let mut smoothed = match sectors[b] {
            Some(prev) => [0, 1, 2].map(|c| w * prev[c] + (1.0 - w) * m[c]),
            None => m,
        };
        for c in 0..3 {
            smoothed[c] = smoothed[c].clamp(m[c] - sm.max_deviation, m[c] + sm.max_deviation);
            delta[b][c] = smoothed[c] - m[c];
        }
        sectors[b] = Some(smoothed);
    }
    for (k, &a) in ring.iter().enumerate() {
        if !in_src[a] {
            continue;
        }
        // Linear between sector centres.
        let u = sector_pos[k] - 0.5;
        let lo = u.floor();
        let frac = (u - lo) as f32;
        let b0 = (lo as i64).rem_euclid(bins as i64) as usize;
        let b1 = (b0 + 1) % bins;
        for c in 0..3 {
            offset[k][c] += (1.0 - frac) * delta[b0][c] + frac * delta[b1][c];
        }
    }
}
