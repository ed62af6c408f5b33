//! Poisson image editing (Perez, Gangnet and Blake 2003) of a source crop
//! into a frame over a mask: METHOD.md 4.5, the transfer of the re-generated
//! mouth back into the frame (colours follow the frame, gradients the crop).
//!
//! ## The equations
//! The region Omega is the set of frame pixels under the mask (mask value >=
//! 128, the mask placed with its top-left corner at `origin`), clipped to the
//! frame; the mask is used as given: no shrinking, no one-pixel shift. For
//! every pixel p of Omega, with N_p its 4-neighbours inside the frame
//! (Perez et al. eq. 7):
//!
//! `|N_p| f_p - sum_{q in N_p, q in Omega} f_q = sum_{q in N_p, q not in Omega} t_q + sum_{q in N_p} v_pq`
//!
//! where t is the frame (Dirichlet boundary values) and v_pq the guidance,
//! `s_p - s_q` of the source (or, in mixed mode, whichever of the source's and
//! the frame's difference is larger in magnitude; `t_p - t_q` where q lies
//! outside the source). At the frame's edge the missing neighbours are simply
//! absent (a natural boundary), so a region that touches or leaves the frame
//! is handled exactly, where OpenCV's `seamlessClone` refuses.
//!
//! ## The solver
//! The unknown is the correction `h = f - s`. Without mixed gradients it is
//! harmonic in Omega, and the right-hand side is only the boundary offset
//! `t_q - s_q` summed into the pixels next to the boundary; mixed gradients
//! add their guidance difference. Per channel, conjugate gradients on exactly
//! the fine masked system, preconditioned by one geometric multigrid V-cycle
//! on the region's bounding box: cell-centred 2x coarsening (a coarse cell is
//! in the domain when three of its four children are), rediscretised 5-point
//! operators, bilinear prolongation with restriction its transpose (so the
//! preconditioner is symmetric), natural boundaries mirrored at the frame's
//! edge, two damped-Jacobi sweeps before and after (whole-row loops that the
//! compiler vectorises) plus two Gauss-Seidel sweeps over the cells within
//! two steps of the boundary (where the coarse grids fit worst; backwards
//! after the correction, so the cycle stays symmetric), and a dense
//! Cholesky solve on the coarsest grid (at most 64 cells). Convergence is the true relative residual
//! `||b - A f|| / max(||b||, 1)` of the fine system, recomputed in f64 from
//! the final iterate, below [`PoissonOptions::tolerance`] (default 1e-5).
//! The three channels are solved in parallel. Building the hierarchy takes
//! less than one iteration (0.4 ms), so nothing is cached between frames and
//! a region that moves every frame costs the same as a fixed one; a
//! [`PoissonBlender`] starts from the previous frame's correction where the
//! two regions overlap (a small gain, 4.6 to 4.9 iterations per channel on
//! real footage instead of 5).
//!
//! A direct DST solve was not chosen because it is exact only on rectangles:
//! the mouth region is an ellipse; the multigrid-preconditioned CG reaches
//! 1e-5 in 5 iterations from a cold start (the previous aggregation-based
//! multigrid needed 9, at about twice the cost per iteration).
//!
//! ## Measured speed
//! 241x201 ellipse (38049 unknowns per channel) into a 512x512 frame, on a
//! 2-core machine shared with other jobs (load 5 to 6 while measuring, so
//! every figure is noisy and about 2.5x what a quiet machine gives; ratios
//! are from the same run):
//! - `cargo bench --bench poisson`: cold 12.8 ms, warm with the region
//!   moving 13.1 ms, warm with nothing changing (no iteration needed, so
//!   the setup alone) 5.2 ms;
//! - `examples/poisson_blend` back to back with the previous solver (9
//!   iterations of an aggregation multigrid): 11.0 to 12.4 ms median against
//!   23.9 to 24.3 ms; single-threaded CPU time per blend 9.3 ms against
//!   22.5 ms (2.4x);
//! - OpenCV `seamlessClone` on the same input (`scripts/poisson_vs_opencv.py`)
//!   in the same minute: 40.5 ms, this blend 10.4 ms (3.9x faster).
//!
//! The 3 ms target is not reached. The solve is bound by memory traffic:
//! each of the about ten passes over the fine grid per iteration streams
//! five or six 200 KB arrays per channel, more than the per-core cache holds
//! for three channels. Next steps, not done: the three channels in one pass
//! (the operator's arrays read once), two Jacobi sweeps fused into one pass
//! over a few rows at a time, and splitting rows rather than channels over
//! the two cores (three channels on two cores leave one idle half the time).
//!
//! ## Flicker
//! Blending frame by frame makes the region's colour follow the noise of its
//! boundary. [`PoissonBlender`] can smooth the boundary offset (frame minus
//! source on the boundary) over time. The region moves every frame, so the
//! smoothed state is not kept per pixel but per angle around the mask's
//! centroid: each frame, the offsets of the boundary pixels are averaged in
//! [`BoundarySmoothing::angle_bins`] sectors, each sector's average is
//! blended with its smoothed value of the previous frame (an exponential
//! moving average), clamped to within [`BoundarySmoothing::max_deviation`] of
//! the current average (so the seam error stays bounded and a real change,
//! a cut or a head turn, is followed at once), and the difference is added
//! back to every boundary pixel, interpolated linearly between sectors. The
//! pixel-to-pixel detail of the current boundary is kept; only its slowly
//! varying part is smoothed over time, which is the part that spreads deep
//! into the region.

#![allow(clippy::needless_range_loop)]
// index-heavy stencil code reads best with indices
// One `unsafe` call: the AVX2 build of the solver, after checking the
// processor has AVX2 (measured: about twice the baseline's speed).
#![allow(unsafe_code)]

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::raster::{GrayImage, RgbImage};

/// Default relative residual the solver stops at.
pub const DEFAULT_TOLERANCE: f64 = 1e-5;

/// Mask values from this up are inside the region.
const MASK_INSIDE: u8 = 128;
/// Damping of the Jacobi smoother (4/5 is the best smoothing factor for the
/// 5-point Laplacian).
const JACOBI_OMEGA: f32 = 0.8;
/// Jacobi sweeps before and after each coarse correction (before: both in
/// one pass, [`Grid::two_sweeps_from_zero`]; the counts must match for the
/// cycle to be symmetric).
const SMOOTH_SWEEPS: usize = 2;
const _: () = assert!(SMOOTH_SWEEPS == 2, "the pre-smoothing pass does two sweeps");
/// A coarse cell is in the domain when at least this many of its four
/// children are (3 of 4 converged fastest on the mouth ellipse: 7 iterations
/// to 1e-5 against 11 with any child).
const COARSE_CHILDREN: f32 = 3.0;
/// Cells within this many steps of the Dirichlet boundary get extra
/// Gauss-Seidel sweeps on every grid but the coarsest ...
const BAND_DEPTH: usize = 2;
/// ... this many, before the coarse correction and (backwards) after it:
/// 5 iterations to 1e-5 on the mouth ellipse instead of 7, for about 4% of
/// the work of one iteration.
const BAND_SWEEPS: usize = 2;
/// Coarsening stops at this many unknowns, solved densely.
const COARSEST_UNKNOWNS: usize = 64;
/// Relative diagonal shift of the coarsest dense matrix (keeps it definite
/// when the coarse domain has only natural boundaries).
const COARSEST_SHIFT: f64 = 1e-3;

/// Options of a Poisson blend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoissonOptions {
    /// Mixed gradients: per neighbour pair, the larger of the source's and the
    /// frame's difference (keeps frame detail such as moles showing through).
    /// Default: false.
    pub mixed_gradients: bool,
    /// Relative residual to stop at. Default: [`DEFAULT_TOLERANCE`].
    pub tolerance: f64,
    /// Conjugate-gradient iterations allowed per channel before giving up with
    /// an error. Default: 200.
    pub max_iterations: usize,
}

impl Default for PoissonOptions {
    fn default() -> Self {
        PoissonOptions {
            mixed_gradients: false,
            tolerance: DEFAULT_TOLERANCE,
            max_iterations: 200,
        }
    }
}

/// What a blend did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BlendStats {
    /// Pixels of the region (inside the frame).
    pub pixels: usize,
    /// Conjugate-gradient iterations, per channel.
    pub iterations: [usize; 3],
    /// Final true relative residual, per channel.
    pub residual: [f64; 3],
}

/// The mask of the ellipse inscribed in a `width x height` rectangle (255
/// inside, 0 outside): the default region around the mouth (METHOD.md 4.5).
#[must_use]
pub fn ellipse_mask(width: u32, height: u32) -> GrayImage {
    let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
    let (ax, ay) = (width as f64 / 2.0, height as f64 / 2.0);
    GrayImage::from_fn(width, height, |x, y| {
        let (u, v) = ((x as f64 - cx) / ax, (y as f64 - cy) / ay);
        image::Luma([if u * u + v * v <= 1.0 { 255 } else { 0 }])
    })
}

/// Which sides of the region's box are the frame's edge (natural boundary),
/// in the order left, right, top, bottom.
type Sides = [bool; 4];

/// One grid of the multigrid hierarchy: `nx x ny` cells of the region's box
/// stored with a one-cell margin of zeros all round (row stride `nx + 2`),
/// so the stencil loops have no edge cases and vectorise. Cells off the
/// domain have `diag == inv_diag == act == 0` and their values are kept 0
/// (the Dirichlet boundary of the correction).
#[derive(Debug, Clone, Default)]
struct Grid {
    nx: usize,
    ny: usize,
    /// Number of neighbours inside the frame (the operator's diagonal).
    diag: Vec<f32>,
    inv_diag: Vec<f32>,
    /// 1 on the domain, 0 elsewhere.
    act: Vec<f32>,
    /// Domain cells near the Dirichlet boundary, in storage order: they get
    /// extra Gauss-Seidel sweeps (the irregular boundary is where the coarse
    /// grids approximate the fine operator worst).
    band: Vec<usize>,
}

impl Grid {
    fn new(nx: usize, ny: usize) -> Grid {
        let n = (nx + 2) * (ny + 2);
        Grid {
            nx,
            ny,
            diag: vec![0.0; n],
            inv_diag: vec![0.0; n],
            act: vec![0.0; n],
            band: Vec::new(),
        }
    }

    /// Fills [`Grid::band`]: domain cells within `depth` steps of a cell of
    /// the box that is off the domain.
    fn find_band(&mut self, depth: usize) {
        let s = self.stride();
        let mut mark = vec![false; self.len()];
        let mut front: Vec<usize> = Vec::new();
        for j in 0..self.ny {
            for i in 0..self.nx {
                let a = self.at(i, j);
                if self.act[a] == 0.0 {
                    continue;
                }
                let near = |q: usize, inside: bool| inside && self.act[q] == 0.0;
                if near(a - 1, i > 0)
                    || near(a + 1, i + 1 < self.nx)
                    || near(a - s, j > 0)
                    || near(a + s, j + 1 < self.ny)
                {
                    mark[a] = true;
                    front.push(a);
                }
            }
        }
        let mut band = front.clone();
        for _ in 1..depth {
            let mut next = Vec::new();
            for &a in &front {
                for q in [a - 1, a + 1, a - s, a + s] {
                    if self.act[q] != 0.0 && !mark[q] {
                        mark[q] = true;
                        next.push(q);
                    }
                }
            }
            band.extend_from_slice(&next);
            front = next;
        }
        band.sort_unstable();
        self.band = band;
    }

    /// Gauss-Seidel sweeps over the band, forward or backward (the adjoint).
    #[inline(always)]
    fn band_sweeps(&self, x: &mut [f32], rhs: &[f32], forward: bool) {
        let s = self.stride();
        for _ in 0..BAND_SWEEPS {
            let mut step = |a: usize| {
                let nb = x[a - 1] + x[a + 1] + x[a - s] + x[a + s];
                x[a] = (rhs[a] + nb) * self.inv_diag[a];
            };
            if forward {
                self.band.iter().for_each(|&a| step(a));
            } else {
                self.band.iter().rev().for_each(|&a| step(a));
            }
        }
    }

    fn stride(&self) -> usize {
        self.nx + 2
    }

    fn len(&self) -> usize {
        self.diag.len()
    }

    /// Storage index of logical cell (i, j).
    fn at(&self, i: usize, j: usize) -> usize {
        (j + 1) * (self.nx + 2) + i + 1
    }

    /// Marks cell (i, j) as an unknown; its diagonal counts the neighbours
    /// that are not across a natural boundary.
    fn activate(&mut self, i: usize, j: usize, natural: Sides) {
        let a = self.at(i, j);
        let d = 4
            - usize::from(i == 0 && natural[0])
            - usize::from(i + 1 == self.nx && natural[1])
            - usize::from(j == 0 && natural[2])
            - usize::from(j + 1 == self.ny && natural[3]);
        self.act[a] = 1.0;
        self.diag[a] = d as f32;
        self.inv_diag[a] = if d > 0 { 1.0 / d as f32 } else { 0.0 };
    }

    fn count(&self) -> usize {
        self.act.iter().filter(|&&a| a != 0.0).count()
    }

    /// y = A x on the interior (the margin of y is left alone); returns
    /// `x . y`.
    #[inline(always)]
    fn apply(&self, x: &[f32], y: &mut [f32]) -> f64 {
        let (s, n) = (self.stride(), self.nx);
        let mut total = 0.0f64;
        for j in 0..self.ny {
            let b = (j + 1) * s + 1;
            let (xc, xl, xr) = (&x[b..b + n], &x[b - 1..b - 1 + n], &x[b + 1..b + 1 + n]);
            let (xu, xd) = (&x[b - s..b - s + n], &x[b + s..b + s + n]);
            let (d, a) = (&self.diag[b..b + n], &self.act[b..b + n]);
            let y = &mut y[b..b + n];
            for k in 0..n {
                y[k] = a[k] * (d[k] * xc[k] - (xl[k] + xr[k] + xu[k] + xd[k]));
            }
            total += row_dot(xc, y);
        }
        total
    }

    /// r = b - A x on the interior.
    #[inline(always)]
    fn residual(&self, x: &[f32], rhs: &[f32], r: &mut [f32]) {
        let (s, n) = (self.stride(), self.nx);
        for j in 0..self.ny {
            let b = (j + 1) * s + 1;
            let (xc, xl, xr) = (&x[b..b + n], &x[b - 1..b - 1 + n], &x[b + 1..b + 1 + n]);
            let (xu, xd) = (&x[b - s..b - s + n], &x[b + s..b + s + n]);
            let (d, a, f) = (&self.diag[b..b + n], &self.act[b..b + n], &rhs[b..b + n]);
            let r = &mut r[b..b + n];
            for k in 0..n {
                r[k] = a[k] * (f[k] - (d[k] * xc[k] - (xl[k] + xr[k] + xu[k] + xd[k])));
            }
        }
    }

    /// One damped-Jacobi sweep: out = x + omega D^-1 (b - A x); returns
    /// `b . out` (used by the conjugate gradients after the last sweep).
    #[inline(always)]
    fn jacobi(&self, x: &[f32], rhs: &[f32], out: &mut [f32]) -> f64 {
        let (s, n) = (self.stride(), self.nx);
        let mut total = 0.0f64;
        for j in 0..self.ny {
            let b = (j + 1) * s + 1;
            let (xc, xl, xr) = (&x[b..b + n], &x[b - 1..b - 1 + n], &x[b + 1..b + 1 + n]);
            let (xu, xd) = (&x[b - s..b - s + n], &x[b + s..b + s + n]);
            let (d, inv, f) = (
                &self.diag[b..b + n],
                &self.inv_diag[b..b + n],
                &rhs[b..b + n],
            );
            let o = &mut out[b..b + n];
            for k in 0..n {
                let ax = d[k] * xc[k] - (xl[k] + xr[k] + xu[k] + xd[k]);
                o[k] = xc[k] + JACOBI_OMEGA * inv[k] * (f[k] - ax);
            }
            total += row_dot(f, o);
        }
        total
    }

    /// Two damped-Jacobi sweeps from x = 0 in one pass (the first sweep's
    /// values, `omega D^-1 b`, are formed on the fly); writes the interior
    /// of `out`.
    #[inline(always)]
    fn two_sweeps_from_zero(&self, rhs: &[f32], out: &mut [f32]) {
        let (s, n) = (self.stride(), self.nx);
        let (inv, w) = (&self.inv_diag, JACOBI_OMEGA);
        for j in 0..self.ny {
            let b = (j + 1) * s + 1;
            let (fc, fl, fr) = (
                &rhs[b..b + n],
                &rhs[b - 1..b - 1 + n],
                &rhs[b + 1..b + 1 + n],
            );
            let (fu, fd) = (&rhs[b - s..b - s + n], &rhs[b + s..b + s + n]);
            let (ic, il, ir) = (
                &inv[b..b + n],
                &inv[b - 1..b - 1 + n],
                &inv[b + 1..b + 1 + n],
            );
            let (iu, id) = (&inv[b - s..b - s + n], &inv[b + s..b + s + n]);
            let d = &self.diag[b..b + n];
            let o = &mut out[b..b + n];
            for k in 0..n {
                let x1 = w * ic[k] * fc[k];
                let nb = w * (il[k] * fl[k] + ir[k] * fr[k] + iu[k] * fu[k] + id[k] * fd[k]);
                o[k] = x1 + w * ic[k] * (fc[k] - (d[k] * x1 - nb));
            }
        }
    }

    /// d = z + beta d, then q = A d; returns `d . q`. One pass: row j + 1
    /// of d is updated before row j of q is formed.
    #[inline(always)]
    fn update_and_apply(&self, z: &[f32], beta: f32, d: &mut [f32], q: &mut [f32]) -> f64 {
        let (s, n) = (self.stride(), self.nx);
        let update = |d: &mut [f32], j: usize| {
            let b = (j + 1) * s + 1;
            for (dv, &zv) in d[b..b + n].iter_mut().zip(&z[b..b + n]) {
                *dv = zv + beta * *dv;
            }
        };
        let mut total = 0.0f64;
        update(d, 0);
        for j in 0..self.ny {
            if j + 1 < self.ny {
                update(d, j + 1);
            }
            let b = (j + 1) * s + 1;
            let (xc, xl, xr) = (&d[b..b + n], &d[b - 1..b - 1 + n], &d[b + 1..b + 1 + n]);
            let (xu, xd) = (&d[b - s..b - s + n], &d[b + s..b + s + n]);
            let (dg, a) = (&self.diag[b..b + n], &self.act[b..b + n]);
            let y = &mut q[b..b + n];
            for k in 0..n {
                y[k] = a[k] * (dg[k] * xc[k] - (xl[k] + xr[k] + xu[k] + xd[k]));
            }
            total += row_dot(xc, y);
        }
        total
    }

    /// The next coarser grid: 2x2 cells into one, in the domain when at
    /// least [`COARSE_CHILDREN`] children are.
    fn coarsen(&self, natural: Sides) -> Grid {
        let mut c = Grid::new(self.nx.div_ceil(2), self.ny.div_ceil(2));
        for j in 0..self.ny {
            for i in 0..self.nx {
                if self.act[self.at(i, j)] != 0.0 {
                    let a = c.at(i / 2, j / 2);
                    c.act[a] += 1.0;
                }
            }
        }
        for j in 0..c.ny {
            for i in 0..c.nx {
                let a = c.at(i, j);
                if c.act[a] >= COARSE_CHILDREN {
                    c.activate(i, j, natural);
                } else {
                    c.act[a] = 0.0;
                }
            }
        }
        c
    }

    #[inline(always)]
    fn zero_margins(&self, x: &mut [f32]) {
        let s = self.stride();
        let rows = self.ny + 2;
        x[..s].iter_mut().for_each(|v| *v = 0.0);
        x[(rows - 1) * s..].iter_mut().for_each(|v| *v = 0.0);
        for r in 1..rows - 1 {
            x[r * s] = 0.0;
            x[r * s + s - 1] = 0.0;
        }
    }
}

/// Bilinear weights of cell-centred 2x coarsening: a fine cell takes 3/4 of
/// its parent and 1/4 of the parent's neighbour on its side, per axis.
const NEAR: f32 = 0.75;
const FAR: f32 = 0.25;

/// Geometric multigrid hierarchy of one region.
#[derive(Debug, Clone, Default)]
struct Multigrid {
    grids: Vec<Grid>,
    natural: Sides,
    /// Storage indices of the coarsest grid's unknowns.
    coarse_cells: Vec<usize>,
    /// Cholesky factor (row-major lower triangle, n x n) of the coarsest
    /// operator.
    chol: Vec<f64>,
}

/// Per-level work vectors of a V-cycle.
#[derive(Debug, Clone, Default)]
struct VWork {
    x: Vec<Vec<f32>>,
    b: Vec<Vec<f32>>,
    t: Vec<Vec<f32>>,
    row: Vec<f32>,
    dense: Vec<f64>,
}

fn zeroed(v: &mut Vec<f32>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}

impl Multigrid {
    fn new(fine: Grid, natural: Sides) -> Multigrid {
        let mut grids = vec![fine];
        loop {
            let g = grids.last().expect("non-empty");
            if g.count() <= COARSEST_UNKNOWNS || (g.nx == 1 && g.ny == 1) {
                break;
            }
            let c = g.coarsen(natural);
            grids.push(c);
        }
        let nl = grids.len();
        for (k, g) in grids.iter_mut().enumerate() {
            if k + 1 < nl {
                g.find_band(BAND_DEPTH);
            }
        }
        let g = grids.last().expect("non-empty");
        let coarse_cells: Vec<usize> = (0..g.len()).filter(|&a| g.act[a] != 0.0).collect();
        let n = coarse_cells.len();
        let mut m = vec![0.0f64; n * n];
        for (r, &a) in coarse_cells.iter().enumerate() {
            m[r * n + r] = f64::from(g.diag[a]) * (1.0 + COARSEST_SHIFT) + COARSEST_SHIFT;
            for (c, &q) in coarse_cells.iter().enumerate() {
                if q == a + 1 || q + 1 == a || q == a + g.stride() || q + g.stride() == a {
                    m[r * n + c] = -1.0;
                }
            }
        }
        // In-place Cholesky (lower triangle).
        for k in 0..n {
            let mut d = m[k * n + k];
            for p in 0..k {
                d -= m[k * n + p] * m[k * n + p];
            }
            let d = d.max(1e-12).sqrt();
            m[k * n + k] = d;
            for i in k + 1..n {
                let mut v = m[i * n + k];
                for p in 0..k {
                    v -= m[i * n + p] * m[k * n + p];
                }
                m[i * n + k] = v / d;
            }
        }
        Multigrid {
            grids,
            natural,
            coarse_cells,
            chol: m,
        }
    }

    fn work(&self, w: &mut VWork) {
        let k = self.grids.len();
        w.x.resize_with(k, Vec::new);
        w.b.resize_with(k, Vec::new);
        w.t.resize_with(k, Vec::new);
        for (l, g) in self.grids.iter().enumerate() {
            zeroed(&mut w.x[l], g.len());
            zeroed(&mut w.b[l], g.len());
            zeroed(&mut w.t[l], g.len());
        }
        w.row.resize(self.grids[0].stride() + 2, 0.0);
        w.dense.resize(self.coarse_cells.len(), 0.0);
    }

    /// x = (coarsest operator)^-1 b, densely.
    #[inline(always)]
    fn coarse_solve(&self, b: &[f32], x: &mut [f32], y: &mut [f64]) {
        let n = self.coarse_cells.len();
        let l = &self.chol;
        for (r, &a) in self.coarse_cells.iter().enumerate() {
            let mut v = f64::from(b[a]);
            for p in 0..r {
                v -= l[r * n + p] * y[p];
            }
            y[r] = v / l[r * n + r];
        }
        for r in (0..n).rev() {
            let mut v = y[r];
            for p in r + 1..n {
                v -= l[p * n + r] * y[p];
            }
            y[r] = v / l[r * n + r];
        }
        x.iter_mut().for_each(|v| *v = 0.0);
        for (r, &a) in self.coarse_cells.iter().enumerate() {
            x[a] = y[r] as f32;
        }
    }

    /// Coarse right-hand side: the transpose of [`Self::prolong_add`]
    /// applied to the fine residual `r` (zero off the domain).
    #[inline(always)]
    fn restrict(&self, k: usize, r: &[f32], bc: &mut [f32], row: &mut [f32]) {
        let (f, c) = (&self.grids[k], &self.grids[k + 1]);
        let (fs, cs) = (f.stride(), c.stride());
        bc.iter_mut().for_each(|v| *v = 0.0);
        let row = &mut row[..cs];
        for j in 0..f.ny {
            let fb = (j + 1) * fs + 1;
            // Horizontal: coarse logical column I (storage I + 1) gathers
            // fine columns 2I, 2I+1 (near) and 2I-1, 2I+2 (far).
            row[0] = FAR * r[fb];
            for i in 0..c.nx {
                let p = fb + 2 * i;
                row[i + 1] = NEAR * (r[p] + r[p + 1]) + FAR * (r[p - 1] + r[p + 2]);
            }
            row[cs - 1] = FAR * r[fb + 2 * c.nx - 1];
            let near = (j / 2 + 1) * cs;
            let far = if j % 2 == 0 { near - cs } else { near + cs };
            for (i, &v) in row.iter().enumerate() {
                bc[near + i] += NEAR * v;
                bc[far + i] += FAR * v;
            }
        }
        self.fold_ghosts(c, bc);
        for (v, &a) in bc.iter_mut().zip(&c.act) {
            *v *= a;
        }
    }

    /// Natural boundaries: margin (ghost) values mirror the edge cells; the
    /// transpose adds the margins back into the edge cells.
    #[inline(always)]
    fn fill_ghosts(&self, c: &Grid, x: &mut [f32]) {
        let (cs, n) = (c.stride(), self.natural);
        for r in 1..=c.ny {
            x[r * cs] = if n[0] { x[r * cs + 1] } else { 0.0 };
            x[r * cs + cs - 1] = if n[1] { x[r * cs + cs - 2] } else { 0.0 };
        }
        for i in 0..cs {
            x[i] = if n[2] { x[cs + i] } else { 0.0 };
            let last = (c.ny + 1) * cs;
            x[last + i] = if n[3] { x[last - cs + i] } else { 0.0 };
        }
    }

    #[inline(always)]
    fn fold_ghosts(&self, c: &Grid, x: &mut [f32]) {
        let (cs, n) = (c.stride(), self.natural);
        let last = (c.ny + 1) * cs;
        for i in 0..cs {
            if n[2] {
                x[cs + i] += x[i];
            }
            if n[3] {
                x[last - cs + i] += x[last + i];
            }
        }
        for r in 1..=c.ny {
            if n[0] {
                x[r * cs + 1] += x[r * cs];
            }
            if n[1] {
                x[r * cs + cs - 2] += x[r * cs + cs - 1];
            }
        }
        c.zero_margins(x);
    }

    /// xf += P xc (bilinear, only on the fine domain); uses xc's margins.
    #[inline(always)]
    fn prolong_add(&self, k: usize, xc: &mut [f32], xf: &mut [f32], row: &mut [f32]) {
        let (f, c) = (&self.grids[k], &self.grids[k + 1]);
        let (fs, cs) = (f.stride(), c.stride());
        self.fill_ghosts(c, xc);
        let row = &mut row[..cs];
        for j in 0..f.ny {
            let near = (j / 2 + 1) * cs;
            let far = if j % 2 == 0 { near - cs } else { near + cs };
            for i in 0..cs {
                row[i] = NEAR * xc[near + i] + FAR * xc[far + i];
            }
            let fb = (j + 1) * fs + 1;
            for i in 0..c.nx {
                let p = fb + 2 * i;
                xf[p] += f.act[p] * (NEAR * row[i + 1] + FAR * row[i]);
                xf[p + 1] += f.act[p + 1] * (NEAR * row[i + 1] + FAR * row[i + 2]);
            }
        }
        c.zero_margins(xc);
    }

    /// z = M^-1 r: one symmetric V-cycle from zero; returns `r . z`.
    #[inline(always)]
    fn precondition(&self, r: &[f32], z: &mut Vec<f32>, w: &mut VWork) -> f64 {
        let last = self.grids.len() - 1;
        if last == 0 {
            self.coarse_solve(r, z, &mut w.dense);
            return dot(r, z);
        }
        for k in 0..last {
            let g = &self.grids[k];
            let rhs: &[f32] = if k == 0 { r } else { &w.b[k] };
            // The first two sweeps from zero, in one pass.
            g.two_sweeps_from_zero(rhs, &mut w.x[k]);
            g.band_sweeps(&mut w.x[k], rhs, true);
            g.residual(&w.x[k], rhs, &mut w.t[k]);
            let (lo, hi) = w.b.split_at_mut(k + 1);
            let _ = lo;
            self.restrict(k, &w.t[k], &mut hi[0], &mut w.row);
        }
        {
            let (b, x) = (&w.b[last], &mut w.x[last]);
            self.coarse_solve(b, x, &mut w.dense);
        }
        let mut rz_fine = 0.0;
        for k in (0..last).rev() {
            let g = &self.grids[k];
            {
                let (lo, hi) = w.x.split_at_mut(k + 1);
                self.prolong_add(k, &mut hi[0], &mut lo[k], &mut w.row);
            }
            let rhs: &[f32] = if k == 0 { r } else { &w.b[k] };
            g.band_sweeps(&mut w.x[k], rhs, false);
            for sweep in 0..SMOOTH_SWEEPS {
                let rz = g.jacobi(&w.x[k], rhs, &mut w.t[k]);
                std::mem::swap(&mut w.x[k], &mut w.t[k]);
                if k == 0 && sweep + 1 == SMOOTH_SWEEPS {
                    rz_fine = rz;
                }
            }
        }
        std::mem::swap(z, &mut w.x[0]);
        rz_fine
    }
}

/// `sum a[i] * b[i]` of one row (eight f32 lanes), in f64.
#[inline(always)]
fn row_dot(a: &[f32], b: &[f32]) -> f64 {
    let mut acc = [0.0f32; 8];
    let mut xs = a.chunks_exact(8);
    let mut ys = b.chunks_exact(8);
    for (cx, cy) in (&mut xs).zip(&mut ys) {
        for l in 0..8 {
            acc[l] += cx[l] * cy[l];
        }
    }
    let tail: f32 = xs
        .remainder()
        .iter()
        .zip(ys.remainder())
        .map(|(p, q)| p * q)
        .sum();
    acc.iter().map(|&v| f64::from(v)).sum::<f64>() + f64::from(tail)
}

/// `sum a[i] * b[i]`: eight f32 lanes per block of 256 (vectorises), blocks
/// summed in f64 (keeps the 1e-5 stopping test meaningful).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f64 {
    const BLOCK: usize = 256;
    let mut total = 0.0f64;
    for (x, y) in a.chunks(BLOCK).zip(b.chunks(BLOCK)) {
        let mut acc = [0.0f32; 8];
        let mut xs = x.chunks_exact(8);
        let mut ys = y.chunks_exact(8);
        for (cx, cy) in (&mut xs).zip(&mut ys) {
            for l in 0..8 {
                acc[l] += cx[l] * cy[l];
            }
        }
        let tail: f32 = xs
            .remainder()
            .iter()
            .zip(ys.remainder())
            .map(|(p, q)| p * q)
            .sum();
        total += acc.iter().map(|&v| f64::from(v)).sum::<f64>() + f64::from(tail);
    }
    total
}

/// `||b - A h||` of the fine grid, in f64 from the f32 iterate.
#[inline(always)]
fn true_residual(g: &Grid, h: &[f32], rhs: &[f32]) -> f64 {
    let s = g.stride();
    let mut sum = 0.0f64;
    for j in 0..g.ny {
        for i in 0..g.nx {
            let p = g.at(i, j);
            if g.act[p] == 0.0 {
                continue;
            }
            let nb = f64::from(h[p - 1])
                + f64::from(h[p + 1])
                + f64::from(h[p - s])
                + f64::from(h[p + s]);
            let r = f64::from(rhs[p]) - (f64::from(g.diag[p]) * f64::from(h[p]) - nb);
            sum += r * r;
        }
    }
    sum.sqrt()
}

/// Per-channel vectors of a solve, all in the fine grid's storage.
#[derive(Debug, Clone, Default)]
struct ChannelWork {
    /// Right-hand side of the correction's system.
    b: Vec<f32>,
    /// The correction h = f - s.
    h: Vec<f32>,
    r: Vec<f32>,
    z: Vec<f32>,
    d: Vec<f32>,
    q: Vec<f32>,
    v: VWork,
}

/// Preconditioned conjugate gradients on the fine grid, from `w.h`, until
/// the true relative residual `||b - A h|| / norm_b` is below `tol`.
/// Returns the iterations and that residual. Compiled twice: for AVX2 (eight
/// f32 lanes, chosen at run time when the processor has it) and for the
/// baseline target.
fn pcg(mg: &Multigrid, w: &mut ChannelWork, norm_b: f64, tol: f64, max_it: usize) -> (usize, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above), the
            // only requirement of calling a `target_feature(enable = "avx2")`
            // function; the body is safe Rust.
            return unsafe { pcg_avx2(mg, w, norm_b, tol, max_it) };
        }
    }
    pcg_body(mg, w, norm_b, tol, max_it)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pcg_avx2(
    mg: &Multigrid,
    w: &mut ChannelWork,
    norm_b: f64,
    tol: f64,
    max_it: usize,
) -> (usize, f64) {
    pcg_body(mg, w, norm_b, tol, max_it)
}

#[inline(always)]
fn pcg_body(
    mg: &Multigrid,
    w: &mut ChannelWork,
    norm_b: f64,
    tol: f64,
    max_it: usize,
) -> (usize, f64) {
    let g = &mg.grids[0];
    g.residual(&w.h, &w.b, &mut w.r);
    let mut rz_old: Option<f64> = None;
    let mut it = 0;
    let mut check = true;
    let mut rr = dot(&w.r, &w.r);
    loop {
        if check && rr.sqrt() / norm_b <= tol {
            let rel = true_residual(g, &w.h, &w.b) / norm_b;
            if rel <= tol {
                return (it, rel);
            }
            // The recurrence drifted from the true residual: restart.
            g.residual(&w.h, &w.b, &mut w.r);
            rz_old = None;
            check = false;
        } else {
            check = true;
        }
        if it >= max_it {
            return (it, true_residual(g, &w.h, &w.b) / norm_b);
        }
        let rz = mg.precondition(&w.r, &mut w.z, &mut w.v);
        let beta = rz_old.map_or(0.0, |old| (rz / old) as f32);
        if rz_old.is_none() {
            // A restart: no previous direction (and none of its values).
            w.d.iter_mut().for_each(|v| *v = 0.0);
        }
        rz_old = Some(rz);
        let dq = g.update_and_apply(&w.z, beta, &mut w.d, &mut w.q);
        if dq.is_nan() || dq <= 0.0 {
            return (it, true_residual(g, &w.h, &w.b) / norm_b);
        }
        let alpha = (rz / dq) as f32;
        rr = 0.0;
        let chunks = w.h.chunks_mut(256).zip(w.r.chunks_mut(256));
        for ((hc, rc), (dc, qc)) in chunks.zip(w.d.chunks(256).zip(w.q.chunks(256))) {
            for ((h, r), (&d, &q)) in hc.iter_mut().zip(rc.iter_mut()).zip(dc.iter().zip(qc)) {
                *h += alpha * d;
                *r -= alpha * q;
            }
            rr += row_dot(rc, rc);
        }
        it += 1;
    }
}

/// Most angle sectors [`BoundarySmoothing::angle_bins`] may have.
pub const MAX_ANGLE_BINS: usize = 4096;

/// Temporal smoothing of the boundary offset (see the module docs).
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

/// Blends `source` into `frame` over `mask` (the source's size; >= 128 is
/// inside), the mask's top-left corner at `origin` in frame coordinates (may
/// be negative or beyond the frame: the region is clipped). One frame, no
/// state; see [`PoissonBlender`] for video.
pub fn blend_into(
    frame: &mut RgbImage,
    source: &RgbImage,
    origin: (i32, i32),
    mask: &GrayImage,
    opts: &PoissonOptions,
) -> Result<BlendStats> {
    PoissonBlender::new(*opts, None)?.blend_into(frame, source, origin, mask)
}

/// The previous frame's correction, kept for the warm start.
#[derive(Debug, Clone, Default)]
struct Previous {
    frame: (u32, u32),
    /// Box origin in the frame and its grid (the domain and the storage).
    bx: i64,
    by: i64,
    grid_nx: usize,
    grid_ny: usize,
    act: Vec<f32>,
    h: [Vec<f32>; 3],
}

/// Blends frame after frame: keeps its work buffers, warm-starts from the
/// previous frame's correction where the regions overlap, and (optionally)
/// smooths the boundary offset over time per angle around the region's
/// centroid, which survives a region that moves every frame.
#[derive(Debug, Clone)]
pub struct PoissonBlender {
    opts: PoissonOptions,
    smoothing: Option<BoundarySmoothing>,
    /// Smoothed offset per angle sector and channel (None until seen).
    sectors: Vec<Option<[f32; 3]>>,
    previous: Option<Previous>,
    work: [ChannelWork; 3],
}

impl PoissonBlender {
    /// A blender with `opts`, and boundary smoothing if `smoothing` is given.
    pub fn new(opts: PoissonOptions, smoothing: Option<BoundarySmoothing>) -> Result<Self> {
        if !(opts.tolerance > 0.0 && opts.tolerance < 1.0) {
            return Err(Error::Invalid {
                what: "Poisson tolerance",
                value: opts.tolerance.to_string(),
                expected: "a relative residual in (0, 1)".into(),
            });
        }
        if let Some(s) = smoothing {
            if !(0.0..1.0).contains(&s.previous_weight)
                || s.max_deviation.is_nan()
                || s.max_deviation < 0.0
                || !(1..=MAX_ANGLE_BINS).contains(&s.angle_bins)
            {
                return Err(Error::Invalid {
                    what: "boundary smoothing",
                    value: format!("{s:?}"),
                    expected: format!(
                        "previous_weight in [0, 1), max_deviation >= 0, angle_bins in 1..={MAX_ANGLE_BINS}"
                    ),
                });
            }
        }
        Ok(PoissonBlender {
            opts,
            smoothing,
            sectors: Vec::new(),
            previous: None,
            work: Default::default(),
        })
    }

    /// Forgets the previous frame (e.g. at a cut).
    pub fn reset(&mut self) {
        self.sectors.clear();
        self.previous = None;
    }

    /// Blends one frame; see [`blend_into`].
    pub fn blend_into(
        &mut self,
        frame: &mut RgbImage,
        source: &RgbImage,
        origin: (i32, i32),
        mask: &GrayImage,
    ) -> Result<BlendStats> {
        if mask.dimensions() != source.dimensions() {
            return Err(Error::Invalid {
                what: "Poisson mask size",
                value: format!("{}x{}", mask.width(), mask.height()),
                expected: format!("{}x{} like the source", source.width(), source.height()),
            });
        }
        let (fw, fh) = (i64::from(frame.width()), i64::from(frame.height()));
        let (sw, sh) = (i64::from(source.width()), i64::from(source.height()));
        let (ox, oy) = (i64::from(origin.0), i64::from(origin.1));
        let mraw = mask.as_raw();
        // 1. The region's bounding box, clipped to the frame.
        let (mx0, mx1) = ((-ox).max(0), (fw - ox).min(sw));
        let (my0, my1) = ((-oy).max(0), (fh - oy).min(sh));
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        let mut pixels = 0usize;
        for my in my0..my1 {
            let row = &mraw[(my * sw) as usize..((my + 1) * sw) as usize];
            for mx in mx0..mx1 {
                if row[mx as usize] >= MASK_INSIDE {
                    pixels += 1;
                    x0 = x0.min(mx);
                    x1 = x1.max(mx);
                    y0 = y0.min(my);
                    y1 = y1.max(my);
                }
            }
        }
        if pixels == 0 {
            return Ok(BlendStats::default());
        }
        if pixels == (fw * fh) as usize {
            return Err(Error::Invalid {
                what: "Poisson region",
                value: "the whole frame".into(),
                expected: "a region with at least one frame pixel outside it (the boundary)".into(),
            });
        }
        let (x0, x1, y0, y1) = (x0 + ox, x1 + ox, y0 + oy, y1 + oy);
        let (bx, by) = ((x0 - 1).max(0), (y0 - 1).max(0));
        let (bx1, by1) = ((x1 + 1).min(fw - 1), (y1 + 1).min(fh - 1));
        let (nx, ny) = ((bx1 - bx + 1) as usize, (by1 - by + 1) as usize);
        let natural: Sides = [bx == 0, bx1 == fw - 1, by == 0, by1 == fh - 1];

        // 2. The fine grid, the frame t and the source s on the box (s = 0
        //    and `in_src` false outside the source).
        let mut fine = Grid::new(nx, ny);
        let n = fine.len();
        let mut t = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
        let mut s = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
        let mut in_src = vec![false; n];
        let (fraw, sraw) = (frame.as_raw(), source.as_raw());
        // Box columns that lie inside the source: i in ilo..ihi.
        let ilo = (ox - bx).clamp(0, nx as i64) as usize;
        let ihi = (ox + sw - bx).clamp(0, nx as i64) as usize;
        for j in 0..ny {
            let y = by + j as i64;
            let my = y - oy;
            let a0 = fine.at(0, j);
            let frow = &fraw[((y * fw + bx) * 3) as usize..((y * fw + bx) as usize + nx) * 3];
            for (i, px) in frow.chunks_exact(3).enumerate() {
                for c in 0..3 {
                    t[c][a0 + i] = f32::from(px[c]);
                }
            }
            if my < 0 || my >= sh || ilo >= ihi {
                continue;
            }
            let mx0 = (bx + ilo as i64 - ox) as usize;
            let srow = &sraw[(my as usize * sw as usize + mx0) * 3..][..(ihi - ilo) * 3];
            let mrow = &mraw[my as usize * sw as usize + mx0..][..ihi - ilo];
            for (k, (px, &m)) in srow.chunks_exact(3).zip(mrow).enumerate() {
                let a = a0 + ilo + k;
                for c in 0..3 {
                    s[c][a] = f32::from(px[c]);
                }
                in_src[a] = true;
                if m >= MASK_INSIDE {
                    fine.activate(ilo + k, j, natural);
                }
            }
        }
        // 3. The boundary: cells off the domain next to it, and their offset
        //    t - s (smoothed over time).
        let st = fine.stride();
        let mut ring: Vec<usize> = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let a = fine.at(i, j);
                if fine.act[a] == 0.0
                    && (fine.act[a - 1] != 0.0
                        || fine.act[a + 1] != 0.0
                        || fine.act[a - st] != 0.0
                        || fine.act[a + st] != 0.0)
                {
                    ring.push(a);
                }
            }
        }
        let mut offset: Vec<[f32; 3]> = ring
            .iter()
            .map(|&a| [0, 1, 2].map(|c| t[c][a] - s[c][a]))
            .collect();
        if let Some(sm) = self.smoothing {
            self.smooth_offsets(
                &sm,
                mask,
                (ox, oy),
                (bx, by),
                &fine,
                &ring,
                &in_src,
                &mut offset,
            );
        }
        let mut mean = [0f64; 3];
        let mut counted = 0usize;
        for (k, &a) in ring.iter().enumerate() {
            if in_src[a] {
                for c in 0..3 {
                    mean[c] += f64::from(offset[k][c]);
                }
                counted += 1;
            }
        }
        if counted > 0 {
            mean.iter_mut().for_each(|m| *m /= counted as f64);
        }

        // 4. Per channel: right-hand side, start, solve.
        let mg = Multigrid::new(fine, natural);
        let g = &mg.grids[0];
        let mixed = self.opts.mixed_gradients;
        let (tol, max_it) = (self.opts.tolerance, self.opts.max_iterations);
        let prev = self
            .previous
            .as_ref()
            .filter(|p| p.frame == frame.dimensions());
        let solved: Vec<(usize, f64)> = self
            .work
            .par_iter_mut()
            .enumerate()
            .map(|(c, w)| {
                let (t, s) = (&t[c], &s[c]);
                for v in [&mut w.b, &mut w.h, &mut w.r, &mut w.z, &mut w.d, &mut w.q] {
                    zeroed(v, n);
                }
                mg.work(&mut w.v);
                // Boundary terms.
                for (k, &q) in ring.iter().enumerate() {
                    for p in [q - 1, q + 1, q - st, q + st] {
                        if g.act[p] != 0.0 {
                            w.b[p] += if in_src[q] { offset[k][c] } else { t[p] - s[p] };
                        }
                    }
                }
                if mixed {
                    add_mixed_guidance(g, t, s, &in_src, &mut w.b);
                }
                // ||b|| of the system for f = s + h: b_f = b + A s.
                for (z, (&sv, &a)) in w.z.iter_mut().zip(s.iter().zip(&g.act)) {
                    *z = sv * a;
                }
                g.apply(&w.z, &mut w.q);
                let norm_b =
                    w.b.iter()
                        .zip(&w.q)
                        .zip(&g.act)
                        .map(|((&b, &q), &a)| {
                            let v = f64::from(b) + f64::from(q);
                            v * v * f64::from(a)
                        })
                        .sum::<f64>()
                        .sqrt()
                        .max(1.0);
                w.z.iter_mut().for_each(|v| *v = 0.0);
                w.q.iter_mut().for_each(|v| *v = 0.0);
                // Start: the previous correction where the regions overlap,
                // the mean boundary offset elsewhere.
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        let a = g.at(i, j);
                        if g.act[a] == 0.0 {
                            continue;
                        }
                        let mut v = mean[c] as f32;
                        if let Some(p) = prev {
                            let (pi, pj) = (bx + i as i64 - p.bx, by + j as i64 - p.by);
                            if pi >= 0
                                && pj >= 0
                                && (pi as usize) < p.grid_nx
                                && (pj as usize) < p.grid_ny
                            {
                                let pa = (pj as usize + 1) * (p.grid_nx + 2) + pi as usize + 1;
                                if p.act[pa] != 0.0 {
                                    v = p.h[c][pa];
                                }
                            }
                        }
                        w.h[a] = v;
                    }
                }
                pcg(&mg, w, norm_b, tol, max_it)
            })
            .collect();
        let mut stats = BlendStats {
            pixels,
            ..BlendStats::default()
        };
        for (c, &(it, rel)) in solved.iter().enumerate() {
            stats.iterations[c] = it;
            stats.residual[c] = rel;
            if rel.is_nan() || rel > tol {
                return Err(Error::Invalid {
                    what: "Poisson solve",
                    value: format!(
                        "relative residual {rel:.3e} after {it} iterations (channel {c})"
                    ),
                    expected: format!("<= {tol:e}; raise max_iterations"),
                });
            }
        }
        // 5. f = s + h into the frame.
        let fraw: &mut [u8] = frame;
        for j in 0..ny {
            let y = by + j as i64;
            for i in 0..nx {
                let a = g.at(i, j);
                if g.act[a] == 0.0 {
                    continue;
                }
                let fp = ((y * fw + bx + i as i64) * 3) as usize;
                for c in 0..3 {
                    // Round half up; the cast saturates at 0 and 255.
                    let f = s[c][a] + self.work[c].h[a];
                    fraw[fp + c] = (f + 0.5) as u8;
                }
            }
        }
        let mut p = self.previous.take().unwrap_or_default();
        p.frame = frame.dimensions();
        p.bx = bx;
        p.by = by;
        p.grid_nx = nx;
        p.grid_ny = ny;
        p.act.clone_from(&g.act);
        for c in 0..3 {
            p.h[c].clone_from(&self.work[c].h);
        }
        self.previous = Some(p);
        Ok(stats)
    }

    /// Replaces each boundary offset's slowly varying part (its sector's
    /// mean) by that mean smoothed over time; see the module docs.
    #[allow(clippy::too_many_arguments)]
    fn smooth_offsets(
        &mut self,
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
        if self.sectors.len() != bins {
            self.sectors = vec![None; bins];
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
            let mut smoothed = match self.sectors[b] {
                Some(prev) => [0, 1, 2].map(|c| w * prev[c] + (1.0 - w) * m[c]),
                None => m,
            };
            for c in 0..3 {
                smoothed[c] = smoothed[c].clamp(m[c] - sm.max_deviation, m[c] + sm.max_deviation);
                delta[b][c] = smoothed[c] - m[c];
            }
            self.sectors[b] = Some(smoothed);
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
}

/// Mixed gradients: adds, per neighbour pair inside the source, the frame's
/// difference minus the source's where the frame's is larger in magnitude.
fn add_mixed_guidance(g: &Grid, t: &[f32], s: &[f32], in_src: &[bool], b: &mut [f32]) {
    let st = g.stride();
    for j in 0..g.ny {
        for i in 0..g.nx {
            let p = g.at(i, j);
            if g.act[p] == 0.0 {
                continue;
            }
            let nbs = [
                (i > 0, p - 1),
                (i + 1 < g.nx, p + 1),
                (j > 0, p - st),
                (j + 1 < g.ny, p + st),
            ];
            for (inside, q) in nbs {
                if !inside || !in_src[q] {
                    continue;
                }
                let (dt, ds) = (t[p] - t[q], s[p] - s[q]);
                if dt.abs() > ds.abs() {
                    b[p] += dt - ds;
                }
            }
        }
    }
}

/// The unknowns' values of a blend as f64, solved densely by Gaussian
/// elimination: the test oracle (small regions only). Returns the blended
/// frame without rounding, as `(x, y, [r, g, b])` per region pixel.
#[doc(hidden)]
pub fn dense_reference(
    frame: &RgbImage,
    source: &RgbImage,
    origin: (i32, i32),
    mask: &GrayImage,
    mixed: bool,
) -> Vec<(u32, u32, [f64; 3])> {
    let (fw, fh) = (i64::from(frame.width()), i64::from(frame.height()));
    let org = (i64::from(origin.0), i64::from(origin.1));
    let src = |x: i64, y: i64| -> Option<[u8; 3]> {
        let (sx, sy) = (x - org.0, y - org.1);
        (sx >= 0 && sy >= 0 && sx < i64::from(source.width()) && sy < i64::from(source.height()))
            .then(|| source.get_pixel(sx as u32, sy as u32).0)
    };
    let inside = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && x < fw
            && y < fh
            && src(x, y).is_some()
            && mask.get_pixel((x - org.0) as u32, (y - org.1) as u32).0[0] >= 128
    };
    let mut idx = std::collections::HashMap::new();
    let mut pts = Vec::new();
    for y in 0..fh {
        for x in 0..fw {
            if inside(x, y) {
                idx.insert((x, y), pts.len());
                pts.push((x, y));
            }
        }
    }
    let n = pts.len();
    let mut out: Vec<(u32, u32, [f64; 3])> = pts
        .iter()
        .map(|&(x, y)| (x as u32, y as u32, [0.0; 3]))
        .collect();
    for ch in 0..3 {
        let mut a = vec![vec![0.0f64; n + 1]; n];
        for (r, &(x, y)) in pts.iter().enumerate() {
            let sp = src(x, y).expect("inside")[ch] as f64;
            let tp = frame.get_pixel(x as u32, y as u32).0[ch] as f64;
            for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (qx, qy) = (x + dx, y + dy);
                if qx < 0 || qy < 0 || qx >= fw || qy >= fh {
                    continue;
                }
                a[r][r] += 1.0;
                let tq = frame.get_pixel(qx as u32, qy as u32).0[ch] as f64;
                let v = match src(qx, qy) {
                    Some(s) => {
                        let ds = sp - s[ch] as f64;
                        if mixed && (tp - tq).abs() > ds.abs() {
                            tp - tq
                        } else {
                            ds
                        }
                    }
                    None => tp - tq,
                };
                a[r][n] += v;
                match idx.get(&(qx, qy)) {
                    Some(&q) => a[r][q] -= 1.0,
                    None => a[r][n] += tq,
                }
            }
        }
        // Gaussian elimination with partial pivoting.
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&i, &j| {
                    a[i][col]
                        .abs()
                        .partial_cmp(&a[j][col].abs())
                        .expect("finite")
                })
                .expect("rows");
            a.swap(col, piv);
            let d = a[col][col];
            for r in 0..n {
                if r != col && a[r][col] != 0.0 {
                    let f = a[r][col] / d;
                    for k in col..=n {
                        a[r][k] -= f * a[col][k];
                    }
                }
            }
        }
        for r in 0..n {
            out[r].2[ch] = a[r][n] / a[r][r];
        }
    }
    out
}
