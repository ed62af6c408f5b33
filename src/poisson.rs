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
//! compiler vectorises; each pair in one pass: before from zero, formed on
//! the fly, after with the first sweep's rows kept in three row slots per
//! task) plus two Gauss-Seidel sweeps over the cells within
//! two steps of the boundary (where the coarse grids fit worst; backwards
//! after the correction, so the cycle stays symmetric), and a dense
//! Cholesky solve on the coarsest grid (at most 64 cells). Convergence is the true relative residual
//! `||b - A f|| / max(||b||, 1)` of the fine system, recomputed in f64 from
//! the final iterate, below [`PoissonOptions::tolerance`] (default 1e-5).
//!
//! The three channels run through one solve: every vector holds a grid
//! row's three channel rows side by side, so each pass (a row loop, compiled
//! for AVX2 when the processor has it) reads the operator's arrays once for
//! three values per cell, while each channel keeps its own CG scalars and
//! stops on its own (the passes then skip it). The passes split their rows in fixed chunks
//! over the rayon pool (the solve runs on one of its workers), and their
//! sums add chunk by chunk in a fixed order, so the result is the same bit
//! for bit on one core or many. (A spinning helper thread of the solve's
//! own, which picked a pass up faster than a sleeping pool worker wakes,
//! was removed: `apply` ran as fast without it, see `docs/measurements.md`,
//! "Poisson blend".) Each row is
//! computed only from its first to its last domain cell (about a fifth of the
//! box around an ellipse is skipped), and the work vectors are kept between
//! blends (a `PoissonBlender`'s, and per thread for [`blend_into`]): their
//! fresh allocation cost more in page faults than the first iterations.
//! What depends only on the domain (the hierarchy, its bands and spans, the
//! boundary cells) is kept too and reused while the domain repeats: the same
//! box size, the same sides on the frame's edge and the same cells, wherever
//! the box lies in the frame, as for a mouth ellipse followed through a
//! video (checked by comparing the fine grid's cells, a few microseconds). A
//! [`PoissonBlender`] starts from the previous frame's correction where the
//! two regions overlap (a small gain, 4.6 to 4.9 iterations per channel on
//! real footage instead of 5).
//!
//! A direct DST solve was not chosen because it is exact only on rectangles:
//! the mouth region is an ellipse; the multigrid-preconditioned CG reaches
//! 1e-5 in 5 iterations from a cold start (the previous aggregation-based
//! multigrid needed 9, at about twice the cost per iteration).
//!
//! ## Speed
//! About 5 ms per 241x201 mouth ellipse on two cores, 5 iterations per
//! channel from a cold start; what paid and what did not, with the figures,
//! is in `docs/measurements.md` ("Poisson blend").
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
/// one pass, [`Grid::two_sweeps_from_zero`]; after: both in one pass,
/// [`Grid::two_jacobi`]; the counts must match for the cycle to be
/// symmetric).
const SMOOTH_SWEEPS: usize = 2;
const _: () = assert!(
    SMOOTH_SWEEPS == 2,
    "the smoothing passes do two sweeps each"
);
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

/// Colour channels, solved together: every vector holds the three channels
/// of a grid row next to each other (channel-interleaved rows), so one pass
/// of a stencil reads the operator's arrays once for three values per cell.
const CH: usize = 3;
/// Per-channel values of a pass (dot products, CG scalars).
type PerChannel = [f64; CH];
/// Cells (all channels) per parallel task of a pass: rows are handed out in
/// chunks of about this size, the same chunks whether run on one core or
/// many, so the sums (added in chunk order) are the same bit for bit.
const TASK_CELLS: usize = 8192;
/// Passes over grids smaller than two tasks run on the calling thread.
const PARALLEL_CELLS: usize = 2 * TASK_CELLS;

/// One grid of the multigrid hierarchy: `nx x ny` cells of the region's box
/// stored with a one-cell margin of zeros all round, so the stencil loops
/// have no edge cases and vectorise. The operator's arrays have row stride
/// `nx + 2`; the vectors are channel-interleaved, row stride `3 (nx + 2)`
/// (channel c of row r starts at `r * 3 (nx + 2) + c (nx + 2)`, each
/// channel row with its own margin cells). Cells off the domain have
/// `diag == inv_diag == act == 0` and their values are kept 0 (the Dirichlet
/// boundary of the correction).
#[derive(Debug, Clone, Default)]
struct Grid {
    nx: usize,
    ny: usize,
    /// Number of neighbours inside the frame (the operator's diagonal).
    diag: Vec<f32>,
    inv_diag: Vec<f32>,
    /// 1 on the domain, 0 elsewhere.
    act: Vec<f32>,
    /// Domain cells near the Dirichlet boundary, as vector indices of
    /// channel 0, in storage order: they get extra Gauss-Seidel sweeps (the
    /// irregular boundary is where the coarse grids approximate the fine
    /// operator worst).
    band: Vec<usize>,
    /// The same cells' operator indices.
    band_op: Vec<usize>,
    /// Per row, the columns `lo..hi` from its first to its last domain cell
    /// (`lo == hi` for none): the passes compute only there (everything
    /// outside is zero in every vector), which skips about a fifth of the
    /// box around an ellipse.
    span: Vec<(usize, usize)>,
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
            band_op: Vec::new(),
            span: Vec::new(),
        }
    }

    /// Fills [`Grid::span`].
    fn find_spans(&mut self) {
        self.span = (0..self.ny)
            .map(|j| {
                let row = &self.act[self.at(0, j)..][..self.nx];
                match row.iter().position(|&a| a != 0.0) {
                    Some(lo) => {
                        let hi = self.nx - row.iter().rev().position(|&a| a != 0.0).unwrap_or(0);
                        (lo, hi)
                    }
                    None => (0, 0),
                }
            })
            .collect();
    }

    /// Row j's span: its first column and its length.
    #[inline(always)]
    fn span(&self, j: usize) -> (usize, usize) {
        let (lo, hi) = self.span[j];
        (lo, hi - lo)
    }

    /// Fills [`Grid::band`]: domain cells within `depth` steps of a cell of
    /// the box that is off the domain (after [`Grid::find_spans`]).
    fn find_band(&mut self, depth: usize) {
        let s = self.stride();
        let mut mark = vec![false; self.len()];
        let mut front: Vec<usize> = Vec::new();
        for j in 0..self.ny {
            // Off the spans nothing is on the domain.
            let (lo, hi) = self.span[j];
            for i in lo..hi {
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
        self.band = band.iter().map(|&a| self.vec_index(a)).collect();
        self.band_op = band;
    }

    /// Gauss-Seidel sweeps over the band, forward or backward (the adjoint),
    /// the three channels at once.
    #[inline(always)]
    fn band_sweeps(&self, on: [bool; CH], x: &mut [f32], rhs: &[f32], forward: bool) {
        let (s, vr) = (self.stride(), self.vrow());
        for _ in 0..BAND_SWEEPS {
            let mut step = |k: usize| {
                let (v0, inv) = (self.band[k], self.inv_diag[self.band_op[k]]);
                for c in 0..CH {
                    if !on[c] {
                        continue;
                    }
                    let a = v0 + c * s;
                    let nb = x[a - 1] + x[a + 1] + x[a - vr] + x[a + vr];
                    x[a] = (rhs[a] + nb) * inv;
                }
            };
            if forward {
                (0..self.band.len()).for_each(&mut step);
            } else {
                (0..self.band.len()).rev().for_each(&mut step);
            }
        }
    }

    fn stride(&self) -> usize {
        self.nx + 2
    }

    /// Length of one interleaved vector row (all channels).
    fn vrow(&self) -> usize {
        CH * self.stride()
    }

    /// Length of the operator's arrays.
    fn len(&self) -> usize {
        self.diag.len()
    }

    /// Length of a vector (all channels).
    fn vlen(&self) -> usize {
        CH * self.len()
    }

    /// Storage index of logical cell (i, j) in the operator's arrays.
    fn at(&self, i: usize, j: usize) -> usize {
        (j + 1) * (self.nx + 2) + i + 1
    }

    /// Vector index of channel 0 of the cell at operator index `a`.
    fn vec_index(&self, a: usize) -> usize {
        let s = self.stride();
        (a / s) * CH * s + a % s
    }

    /// Whether passes over this grid are worth splitting over threads.
    fn parallel(&self, allowed: bool) -> bool {
        allowed && CH * self.nx * self.ny >= PARALLEL_CELLS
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

    /// [`Grid::activate`] for every cell whose `act` is already 1: whole
    /// rows with four neighbours, then the cells along natural edges.
    fn activate_marked(&mut self, natural: Sides) {
        for ((d, inv), &a) in self.diag.iter_mut().zip(&mut self.inv_diag).zip(&self.act) {
            (*d, *inv) = (4.0 * a, 0.25 * a);
        }
        let (nx, ny) = (self.nx, self.ny);
        let mut edge = |i: usize, j: usize| {
            if self.act[self.at(i, j)] != 0.0 {
                self.activate(i, j, natural);
            }
        };
        for j in 0..ny {
            if natural[0] {
                edge(0, j);
            }
            if natural[1] {
                edge(nx - 1, j);
            }
        }
        for i in 0..nx {
            if natural[2] {
                edge(i, 0);
            }
            if natural[3] {
                edge(i, ny - 1);
            }
        }
    }

    fn count(&self) -> usize {
        self.act.iter().filter(|&&a| a != 0.0).count()
    }

    /// Runs `kernel.row(j, rows)` for every row j of the grid, `rows` being
    /// row j (all channels, margins included) of each of the `K` output
    /// vectors; returns the per-channel sum of what the kernel returns. Rows
    /// go in chunks of about [`TASK_CELLS`], over the rayon pool when `par`;
    /// the chunk sums are added in chunk order, so the result does not
    /// depend on `par`.
    #[inline(always)]
    fn for_rows<const K: usize, R: Rows<K>>(
        &self,
        par: bool,
        outs: [&mut [f32]; K],
        kernel: &R,
    ) -> PerChannel {
        let (vr, ny) = (self.vrow(), self.ny);
        let rows = (TASK_CELLS / (CH * self.nx)).clamp(1, ny.max(1));
        if !par {
            // The same chunks in the same order, without the task lists.
            let mut rest = outs.map(|o| &mut o[vr..vr * (ny + 1)]);
            let mut total = [0.0; CH];
            for j0 in (0..ny).step_by(rows) {
                let j1 = (j0 + rows).min(ny);
                let o = std::array::from_fn(|k| {
                    let (head, tail) = std::mem::take(&mut rest[k]).split_at_mut((j1 - j0) * vr);
                    rest[k] = tail;
                    head
                });
                let p = rows_task(kernel, j0, j1, vr, o);
                for c in 0..CH {
                    total[c] += p[c];
                }
            }
            return total;
        }
        let mut chunks: Vec<_> = outs
            .into_iter()
            .map(|o| o[vr..vr * (ny + 1)].chunks_mut(rows * vr))
            .collect();
        let tasks: Vec<(usize, [&mut [f32]; K])> = (0..ny.div_ceil(rows))
            .map(|t| (t, std::array::from_fn(|k| chunks[k].next().expect("chunk"))))
            .collect();
        let run = |(t, o): (usize, [&mut [f32]; K])| -> PerChannel {
            rows_task(kernel, t * rows, ((t + 1) * rows).min(ny), vr, o)
        };
        let parts: Vec<PerChannel> = if tasks.len() < 2 {
            tasks.into_iter().map(run).collect()
        } else {
            tasks.into_par_iter().map(run).collect()
        };
        let mut total = [0.0; CH];
        for p in parts {
            for c in 0..CH {
                total[c] += p[c];
            }
        }
        total
    }

    /// r = b - A x on the interior, for the channels in `which` (the others'
    /// values in r are left alone).
    fn residual(&self, par: bool, x: &[f32], rhs: &[f32], r: &mut [f32], which: [bool; CH]) {
        self.for_rows(
            par,
            [r],
            &Residual {
                g: self,
                x,
                rhs,
                which,
            },
        );
    }

    /// Two damped-Jacobi sweeps, each `x + omega D^-1 (b - A x)`, in one
    /// pass (the first sweep's rows kept only while the second needs them);
    /// returns `b . out` per channel (used by the conjugate gradients after
    /// the last sweep).
    fn two_jacobi(
        &self,
        par: bool,
        on: [bool; CH],
        x: &[f32],
        rhs: &[f32],
        out: &mut [f32],
    ) -> PerChannel {
        self.for_rows(
            par,
            [out],
            &TwoJacobi {
                g: self,
                x,
                rhs,
                on,
            },
        )
    }

    /// Two damped-Jacobi sweeps from x = 0 in one pass (the first sweep's
    /// values, `omega D^-1 b`, are formed on the fly); writes the interior
    /// of `out`.
    fn two_sweeps_from_zero(&self, par: bool, on: [bool; CH], rhs: &[f32], out: &mut [f32]) {
        self.for_rows(par, [out], &TwoSweepsFromZero { g: self, rhs, on });
    }

    /// The new search direction `d = z + beta d_old` (just `z` for the
    /// channels in `fresh`) into `d_new`, and `q = A d`, in one pass (the
    /// neighbours' directions are formed on the fly); returns `d . q`.
    #[allow(clippy::too_many_arguments)]
    fn direction_and_apply(
        &self,
        par: bool,
        z: &[f32],
        d_old: &[f32],
        beta: [f32; CH],
        fresh: [bool; CH],
        on: [bool; CH],
        d_new: &mut [f32],
        q: &mut [f32],
    ) -> PerChannel {
        let k = DirectionAndApply {
            g: self,
            z,
            d_old,
            beta,
            fresh,
            on,
        };
        self.for_rows(par, [d_new, q], &k)
    }

    /// h += alpha d, r -= alpha q; returns `r . r` per channel.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        par: bool,
        on: [bool; CH],
        alpha: [f32; CH],
        d: &[f32],
        q: &[f32],
        h: &mut [f32],
        r: &mut [f32],
    ) -> PerChannel {
        self.for_rows(
            par,
            [h, r],
            &Step {
                g: self,
                alpha,
                d,
                q,
                on,
            },
        )
    }

    /// `x . y` per channel.
    fn dots(&self, par: bool, x: &[f32], y: &[f32]) -> PerChannel {
        self.for_rows(par, [], &Dots { g: self, x, y })
    }

    /// `||b - A h||^2` per channel, in f64 from the f32 iterate.
    fn true_residual_sq(&self, par: bool, h: &[f32], rhs: &[f32]) -> PerChannel {
        self.for_rows(par, [], &TrueResidual { g: self, h, rhs })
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

    /// Zeroes vector `x` outside the rows' spans (margins included): the
    /// passes never write there, so it stays zero for the whole solve.
    fn clear_outside_spans(&self, x: &mut [f32]) {
        let (s, vr) = (self.stride(), self.vrow());
        self.zero_margins(x);
        for j in 0..self.ny {
            let (lo, m) = self.span(j);
            for c in 0..CH {
                let row = &mut x[(j + 1) * vr + c * s + 1..][..self.nx];
                row[..lo].iter_mut().for_each(|v| *v = 0.0);
                row[lo + m..].iter_mut().for_each(|v| *v = 0.0);
            }
        }
    }

    /// Sizes the vectors `vs` for this grid, zero outside its spans:
    /// reused ones of the right size are cleared outside the spans, unless
    /// `cleared` says they were last cleared for the same spans (nothing is
    /// ever written outside them).
    fn prepare<const K: usize>(
        &self,
        vs: [&mut Vec<f32>; K],
        cleared: &mut (usize, Vec<(usize, usize)>),
    ) {
        let same = cleared.0 == self.nx && cleared.1 == self.span;
        for v in vs {
            if v.len() != self.vlen() {
                zeroed(v, self.vlen());
            } else if !same {
                self.clear_outside_spans(v);
            }
        }
        cleared.0 = self.nx;
        cleared.1.clone_from(&self.span);
    }

    /// Zeroes the margin cells of every channel row of vector `x`.
    #[inline(always)]
    fn zero_margins(&self, x: &mut [f32]) {
        let (s, vr) = (self.stride(), self.vrow());
        let rows = self.ny + 2;
        x[..vr].iter_mut().for_each(|v| *v = 0.0);
        x[(rows - 1) * vr..].iter_mut().for_each(|v| *v = 0.0);
        for r in 1..rows - 1 {
            for c in 0..CH {
                x[r * vr + c * s] = 0.0;
                x[r * vr + c * s + s - 1] = 0.0;
            }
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
    /// Vector indices (channel 0) of the coarsest grid's unknowns.
    coarse_cells: Vec<usize>,
    /// Cholesky factor (row-major lower triangle, n x n) of the coarsest
    /// operator.
    chol: Vec<f64>,
}

/// Per-level work vectors of a V-cycle (channel-interleaved).
#[derive(Debug, Clone, Default)]
struct VWork {
    x: Vec<Vec<f32>>,
    b: Vec<Vec<f32>>,
    t: Vec<Vec<f32>>,
    dense: Vec<f64>,
    /// Per level, the width and the spans the vectors were last cleared
    /// for (outside them they are still zero).
    cleared: Vec<(usize, Vec<(usize, usize)>)>,
}

/// Sizes `v` for an `nx x ny` box in operator layout (a one-cell margin
/// all round) and sets its margin cells to the default value; the box's
/// cells are left as they are, for the caller to write every one.
fn zero_margins_of<T: Copy + Default>(v: &mut Vec<T>, nx: usize, ny: usize) {
    let (s, z) = (nx + 2, T::default());
    let n = s * (ny + 2);
    v.resize(n, z);
    v[..s].iter_mut().for_each(|x| *x = z);
    v[n - s..].iter_mut().for_each(|x| *x = z);
    for r in 1..=ny {
        v[r * s] = z;
        v[r * s + s - 1] = z;
    }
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
            g.find_spans();
            if k + 1 < nl {
                g.find_band(BAND_DEPTH);
            }
        }
        let g = grids.last().expect("non-empty");
        let cells: Vec<usize> = (0..g.len()).filter(|&a| g.act[a] != 0.0).collect();
        let n = cells.len();
        let mut m = vec![0.0f64; n * n];
        for (r, &a) in cells.iter().enumerate() {
            m[r * n + r] = f64::from(g.diag[a]) * (1.0 + COARSEST_SHIFT) + COARSEST_SHIFT;
            for (c, &q) in cells.iter().enumerate() {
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
        let coarse_cells = cells.iter().map(|&a| g.vec_index(a)).collect();
        Multigrid {
            grids,
            natural,
            coarse_cells,
            chol: m,
        }
    }

    /// Sizes the work vectors. Every vector a V-cycle reads is written first
    /// (the spans) or kept zero (the rest) by the cycle itself, so reused
    /// vectors of the right size are only cleared outside the spans.
    fn work(&self, w: &mut VWork) {
        let k = self.grids.len();
        w.x.resize_with(k, Vec::new);
        w.b.resize_with(k, Vec::new);
        w.t.resize_with(k, Vec::new);
        w.cleared.resize_with(k, Default::default);
        for (l, g) in self.grids.iter().enumerate() {
            g.prepare([&mut w.x[l], &mut w.b[l], &mut w.t[l]], &mut w.cleared[l]);
        }
        w.dense.resize(self.coarse_cells.len(), 0.0);
    }

    /// x = (coarsest operator)^-1 b, densely, per channel.
    #[inline(always)]
    fn coarse_solve(&self, on: [bool; CH], b: &[f32], x: &mut [f32], y: &mut [f64]) {
        let n = self.coarse_cells.len();
        let l = &self.chol;
        let s = self.grids.last().expect("non-empty").stride();
        x.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..CH {
            if !on[c] {
                continue;
            }
            for (r, &a) in self.coarse_cells.iter().enumerate() {
                let mut v = f64::from(b[a + c * s]);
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
            for (r, &a) in self.coarse_cells.iter().enumerate() {
                x[a + c * s] = y[r] as f32;
            }
        }
    }

    /// Coarse right-hand side: the transpose of [`Self::prolong_add`]
    /// applied to the fine residual `r` (zero off the domain), formed per
    /// coarse row from the (up to four) fine rows it gathers; the mirrored
    /// natural-boundary ghosts are folded back into the edge cells.
    fn restrict(&self, k: usize, par: bool, on: [bool; CH], r: &[f32], bc: &mut [f32]) {
        let (f, c) = (&self.grids[k], &self.grids[k + 1]);
        let kernel = Restrict {
            f,
            c,
            natural: self.natural,
            r,
            on,
        };
        c.for_rows(par, [bc], &kernel);
    }

    /// Natural boundaries: margin (ghost) values mirror the edge cells.
    #[inline(always)]
    fn fill_ghosts(&self, c: &Grid, x: &mut [f32]) {
        let (cs, vr, n) = (c.stride(), c.vrow(), self.natural);
        for ch in 0..CH {
            for r in 1..=c.ny {
                let b = r * vr + ch * cs;
                x[b] = if n[0] { x[b + 1] } else { 0.0 };
                x[b + cs - 1] = if n[1] { x[b + cs - 2] } else { 0.0 };
            }
            let last = (c.ny + 1) * vr + ch * cs;
            for i in 0..cs {
                x[ch * cs + i] = if n[2] { x[vr + ch * cs + i] } else { 0.0 };
                x[last + i] = if n[3] { x[last - vr + i] } else { 0.0 };
            }
        }
    }

    /// xf += P xc (bilinear, only on the fine domain); uses xc's margins.
    fn prolong_add(&self, k: usize, par: bool, on: [bool; CH], xc: &mut [f32], xf: &mut [f32]) {
        let (f, c) = (&self.grids[k], &self.grids[k + 1]);
        self.fill_ghosts(c, xc);
        f.for_rows(par, [xf], &ProlongAdd { f, c, xc, on });
        c.zero_margins(xc);
    }

    /// z = M^-1 r: one symmetric V-cycle from zero; returns `r . z` per
    /// channel.
    #[inline(always)]
    fn precondition(
        &self,
        par: bool,
        on: [bool; CH],
        r: &[f32],
        z: &mut Vec<f32>,
        w: &mut VWork,
    ) -> PerChannel {
        let last = self.grids.len() - 1;
        if last == 0 {
            self.coarse_solve(on, r, z, &mut w.dense);
            return self.grids[0].dots(false, r, z);
        }
        for k in 0..last {
            let g = &self.grids[k];
            let p = g.parallel(par);
            let rhs: &[f32] = if k == 0 { r } else { &w.b[k] };
            // The first two sweeps from zero, in one pass.
            g.two_sweeps_from_zero(p, on, rhs, &mut w.x[k]);
            g.band_sweeps(on, &mut w.x[k], rhs, true);
            g.residual(p, &w.x[k], rhs, &mut w.t[k], on);
            let (lo, hi) = w.b.split_at_mut(k + 1);
            let _ = lo;
            self.restrict(k, self.grids[k + 1].parallel(par), on, &w.t[k], &mut hi[0]);
        }
        {
            let (b, x) = (&w.b[last], &mut w.x[last]);
            self.coarse_solve(on, b, x, &mut w.dense);
        }
        let mut rz_fine = [0.0; CH];
        for k in (0..last).rev() {
            let g = &self.grids[k];
            let p = g.parallel(par);
            {
                let (lo, hi) = w.x.split_at_mut(k + 1);
                self.prolong_add(k, p, on, &mut hi[0], &mut lo[k]);
            }
            let rhs: &[f32] = if k == 0 { r } else { &w.b[k] };
            g.band_sweeps(on, &mut w.x[k], rhs, false);
            // The two sweeps after, in one pass.
            let rz = g.two_jacobi(p, on, &w.x[k], rhs, &mut w.t[k]);
            std::mem::swap(&mut w.x[k], &mut w.t[k]);
            if k == 0 {
                rz_fine = rz;
            }
        }
        std::mem::swap(z, &mut w.x[0]);
        rz_fine
    }
}

/// One row of a pass over a grid (see [`Grid::for_rows`]): row `j`'s part
/// of the result, written into `out` (row j of each output vector), and its
/// per-channel contribution to the pass's sums.
trait Rows<const K: usize>: Sync {
    fn row(&self, j: usize, out: [&mut [f32]; K]) -> PerChannel;

    /// Rows `j0..j1`, `o` holding those rows of the outputs (`vr` values
    /// each); the row sums added in row order. By default row by row; a
    /// kernel that keeps values from one row to the next overrides it.
    #[inline(always)]
    fn rows(&self, j0: usize, j1: usize, vr: usize, mut o: [&mut [f32]; K]) -> PerChannel {
        let mut acc = [0.0; CH];
        for j in j0..j1 {
            let r = j - j0;
            let row = o.each_mut().map(|v| &mut v[r * vr..(r + 1) * vr]);
            let v = self.row(j, row);
            for c in 0..CH {
                acc[c] += v[c];
            }
        }
        acc
    }
}

/// Rows `j0..j1` of a pass, `o` holding those rows of the outputs. The row
/// loops are compiled twice: for AVX2 (eight f32 lanes, chosen at run time
/// when the processor has it) and for the baseline target.
fn rows_task<const K: usize, R: Rows<K>>(
    kernel: &R,
    j0: usize,
    j1: usize,
    vr: usize,
    o: [&mut [f32]; K],
) -> PerChannel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above), the
            // only requirement of calling a `target_feature(enable = "avx2")`
            // function; the body is safe Rust.
            return unsafe { rows_avx2(kernel, j0, j1, vr, o) };
        }
    }
    rows_body(kernel, j0, j1, vr, o)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn rows_avx2<const K: usize, R: Rows<K>>(
    kernel: &R,
    j0: usize,
    j1: usize,
    vr: usize,
    o: [&mut [f32]; K],
) -> PerChannel {
    rows_body(kernel, j0, j1, vr, o)
}

#[inline(always)]
fn rows_body<const K: usize, R: Rows<K>>(
    kernel: &R,
    j0: usize,
    j1: usize,
    vr: usize,
    o: [&mut [f32]; K],
) -> PerChannel {
    kernel.rows(j0, j1, vr, o)
}

/// The slices of channel `c`'s row `j` of vector `x` over the row's span,
/// at the cell and its four neighbours (centre, left, right, up, down).
#[inline(always)]
fn five<'a>(x: &'a [f32], g: &Grid, j: usize, c: usize) -> [&'a [f32]; 5] {
    let ((lo, m), vr) = (g.span(j), g.vrow());
    let b = (j + 1) * vr + c * g.stride() + 1 + lo;
    [
        &x[b..b + m],
        &x[b - 1..b - 1 + m],
        &x[b + 1..b + 1 + m],
        &x[b - vr..b - vr + m],
        &x[b + vr..b + vr + m],
    ]
}

/// The span of channel `c` in output row `j` (the rest of the row stays
/// zero, see [`Grid::clear_outside_spans`]).
#[inline(always)]
fn interior<'a>(o: &'a mut [f32], g: &Grid, j: usize, c: usize) -> &'a mut [f32] {
    let ((lo, m), s) = (g.span(j), g.stride());
    &mut o[c * s + 1 + lo..c * s + 1 + lo + m]
}

/// The operator's array `v` on row `j`'s span.
#[inline(always)]
fn op_row<'a>(v: &'a [f32], g: &Grid, j: usize) -> &'a [f32] {
    let (lo, m) = g.span(j);
    let b = (j + 1) * g.stride() + 1 + lo;
    &v[b..b + m]
}

struct Residual<'a> {
    g: &'a Grid,
    x: &'a [f32],
    rhs: &'a [f32],
    which: [bool; CH],
}

impl Rows<1> for Residual<'_> {
    #[inline(always)]
    fn row(&self, j: usize, [o]: [&mut [f32]; 1]) -> PerChannel {
        let g = self.g;
        let (d, a) = (op_row(&g.diag, g, j), op_row(&g.act, g, j));
        for c in 0..CH {
            if !self.which[c] {
                continue;
            }
            let [xc, xl, xr, xu, xd] = five(self.x, g, j, c);
            let f = five(self.rhs, g, j, c)[0];
            let o = interior(o, g, j, c);
            for k in 0..o.len() {
                o[k] = a[k] * (f[k] - (d[k] * xc[k] - (xl[k] + xr[k] + xu[k] + xd[k])));
            }
        }
        [0.0; CH]
    }
}

struct TwoJacobi<'a> {
    g: &'a Grid,
    x: &'a [f32],
    rhs: &'a [f32],
    /// The channels still being solved (the others are left alone).
    on: [bool; CH],
}

impl TwoJacobi<'_> {
    /// The first sweep on row `jj` (`None`: the margin row above the
    /// grid; `jj == ny`: the one below), all channels, into `y` (one
    /// vector row), over the storage columns the second sweep reads on
    /// rows `jj - 1..=jj + 1`: their spans widened by one (off the domain
    /// the sweep gives 0, as in the vector of a separate sweep).
    #[inline(always)]
    fn first(&self, jj: Option<usize>, y: &mut [f32]) {
        let (g, w) = (self.g, JACOBI_OMEGA);
        let (s, vr) = (g.stride(), g.vrow());
        let Some(jj) = jj.filter(|&jj| jj < g.ny) else {
            y.iter_mut().for_each(|v| *v = 0.0);
            return;
        };
        let (mut e0, mut e1) = (usize::MAX, 0);
        for r in jj.saturating_sub(1)..(jj + 2).min(g.ny) {
            let (lo, m) = g.span(r);
            if m > 0 {
                (e0, e1) = (e0.min(lo), e1.max(lo + m + 2));
            }
        }
        if e0 >= e1 {
            return;
        }
        let n = e1 - e0;
        let ob = (jj + 1) * s + e0;
        let (d, inv) = (&g.diag[ob..ob + n], &g.inv_diag[ob..ob + n]);
        for c in 0..CH {
            if !self.on[c] {
                continue;
            }
            let (x, vb) = (self.x, (jj + 1) * vr + c * s + e0);
            let (xc, xl, xr) = (
                &x[vb..vb + n],
                &x[vb - 1..vb - 1 + n],
                &x[vb + 1..vb + 1 + n],
            );
            let (xu, xd) = (&x[vb - vr..vb - vr + n], &x[vb + vr..vb + vr + n]);
            let f = &self.rhs[vb..vb + n];
            let y = &mut y[c * s + e0..c * s + e1];
            for k in 0..n {
                let ax = d[k] * xc[k] - (xl[k] + xr[k] + xu[k] + xd[k]);
                y[k] = xc[k] + w * inv[k] * (f[k] - ax);
            }
        }
    }
}

impl Rows<1> for TwoJacobi<'_> {
    fn row(&self, j: usize, o: [&mut [f32]; 1]) -> PerChannel {
        self.rows(j, j + 1, self.g.vrow(), o)
    }

    #[inline(always)]
    fn rows(&self, j0: usize, j1: usize, vr: usize, [o]: [&mut [f32]; 1]) -> PerChannel {
        let (g, w, s) = (self.g, JACOBI_OMEGA, self.g.stride());
        // The first sweep's rows j - 1, j, j + 1 in three slots (row jj in
        // slot (jj + 1) % 3), each computed once per task.
        let mut buf = take_row_buffer(3 * vr);
        let slot = |jj: usize| (jj.wrapping_add(1) % 3) * vr;
        {
            let b = &mut buf[..3 * vr];
            self.first(j0.checked_sub(1), &mut b[slot(j0.wrapping_sub(1))..][..vr]);
            self.first(Some(j0), &mut b[slot(j0)..][..vr]);
        }
        let mut acc = [0.0; CH];
        for j in j0..j1 {
            self.first(Some(j + 1), &mut buf[slot(j + 1)..][..vr]);
            let (lo, m) = g.span(j);
            if m == 0 {
                continue;
            }
            let (d, inv) = (op_row(&g.diag, g, j), op_row(&g.inv_diag, g, j));
            let row = &mut o[(j - j0) * vr..(j - j0 + 1) * vr];
            for c in 0..CH {
                if !self.on[c] {
                    continue;
                }
                let col = c * s + 1 + lo;
                let ym = &buf[slot(j) + col - 1..][..m + 2];
                let (yc, yl, yr) = (&ym[1..m + 1], &ym[..m], &ym[2..m + 2]);
                let yu = &buf[slot(j.wrapping_sub(1)) + col..][..m];
                let yd = &buf[slot(j + 1) + col..][..m];
                let f = five(self.rhs, g, j, c)[0];
                let o = interior(row, g, j, c);
                for k in 0..m {
                    let ax = d[k] * yc[k] - (yl[k] + yr[k] + yu[k] + yd[k]);
                    o[k] = yc[k] + w * inv[k] * (f[k] - ax);
                }
                acc[c] += row_dot(f, o);
            }
        }
        return_row_buffer(buf);
        acc
    }
}

struct TwoSweepsFromZero<'a> {
    g: &'a Grid,
    rhs: &'a [f32],
    /// The channels still being solved (the others are left alone).
    on: [bool; CH],
}

impl Rows<1> for TwoSweepsFromZero<'_> {
    #[inline(always)]
    fn row(&self, j: usize, [o]: [&mut [f32]; 1]) -> PerChannel {
        let (g, w) = (self.g, JACOBI_OMEGA);
        let (s, (lo, n)) = (g.stride(), g.span(j));
        let (inv, ob) = (&g.inv_diag, (j + 1) * s + 1 + lo);
        let (ic, il, ir) = (
            &inv[ob..ob + n],
            &inv[ob - 1..ob - 1 + n],
            &inv[ob + 1..ob + 1 + n],
        );
        let (iu, id) = (&inv[ob - s..ob - s + n], &inv[ob + s..ob + s + n]);
        let d = op_row(&g.diag, g, j);
        for c in 0..CH {
            if !self.on[c] {
                continue;
            }
            let [fc, fl, fr, fu, fd] = five(self.rhs, g, j, c);
            let o = interior(o, g, j, c);
            for k in 0..o.len() {
                let x1 = w * ic[k] * fc[k];
                let nb = w * (il[k] * fl[k] + ir[k] * fr[k] + iu[k] * fu[k] + id[k] * fd[k]);
                o[k] = x1 + w * ic[k] * (fc[k] - (d[k] * x1 - nb));
            }
        }
        [0.0; CH]
    }
}

struct DirectionAndApply<'a> {
    g: &'a Grid,
    z: &'a [f32],
    d_old: &'a [f32],
    beta: [f32; CH],
    fresh: [bool; CH],
    /// The channels still being solved (the others are left alone).
    on: [bool; CH],
}

impl Rows<2> for DirectionAndApply<'_> {
    #[inline(always)]
    fn row(&self, j: usize, [dn, qo]: [&mut [f32]; 2]) -> PerChannel {
        let g = self.g;
        let (dg, a) = (op_row(&g.diag, g, j), op_row(&g.act, g, j));
        let mut dots = [0.0; CH];
        for c in 0..CH {
            if !self.on[c] {
                continue;
            }
            // A fresh direction: z + 0 z (d_old may hold anything).
            let (p, bt) = if self.fresh[c] {
                (self.z, 0.0)
            } else {
                (self.d_old, self.beta[c])
            };
            let [zc, zl, zr, zu, zd] = five(self.z, g, j, c);
            let [pc, pl, pr, pu, pd] = five(p, g, j, c);
            let dn = interior(dn, g, j, c);
            let qo = interior(qo, g, j, c);
            for k in 0..dn.len() {
                let xc = zc[k] + bt * pc[k];
                let nb = (zl[k] + bt * pl[k])
                    + (zr[k] + bt * pr[k])
                    + (zu[k] + bt * pu[k])
                    + (zd[k] + bt * pd[k]);
                dn[k] = xc;
                qo[k] = a[k] * (dg[k] * xc - nb);
            }
            dots[c] = row_dot(dn, qo);
        }
        dots
    }
}

struct Step<'a> {
    g: &'a Grid,
    alpha: [f32; CH],
    d: &'a [f32],
    q: &'a [f32],
    /// The channels still being solved (the others are left alone).
    on: [bool; CH],
}

impl Rows<2> for Step<'_> {
    #[inline(always)]
    fn row(&self, j: usize, [ho, ro]: [&mut [f32]; 2]) -> PerChannel {
        let (s, vr, (lo, m)) = (self.g.stride(), self.g.vrow(), self.g.span(j));
        let mut dots = [0.0; CH];
        for c in 0..CH {
            if !self.on[c] {
                continue;
            }
            let (b, bo) = ((j + 1) * vr + c * s + 1 + lo, c * s + 1 + lo);
            let (dc, qc) = (&self.d[b..b + m], &self.q[b..b + m]);
            let (ho, ro) = (&mut ho[bo..bo + m], &mut ro[bo..bo + m]);
            let al = self.alpha[c];
            for k in 0..m {
                ho[k] += al * dc[k];
                ro[k] -= al * qc[k];
            }
            dots[c] = row_dot(ro, ro);
        }
        dots
    }
}

struct Dots<'a> {
    g: &'a Grid,
    x: &'a [f32],
    y: &'a [f32],
}

impl Rows<0> for Dots<'_> {
    #[inline(always)]
    fn row(&self, j: usize, _: [&mut [f32]; 0]) -> PerChannel {
        let (s, vr, (lo, m)) = (self.g.stride(), self.g.vrow(), self.g.span(j));
        let b = (j + 1) * vr + 1 + lo;
        [0, 1, 2].map(|c| row_dot(&self.x[b + c * s..][..m], &self.y[b + c * s..][..m]))
    }
}

struct TrueResidual<'a> {
    g: &'a Grid,
    h: &'a [f32],
    rhs: &'a [f32],
}

impl Rows<0> for TrueResidual<'_> {
    #[inline(always)]
    fn row(&self, j: usize, _: [&mut [f32]; 0]) -> PerChannel {
        let g = self.g;
        let (d, a) = (op_row(&g.diag, g, j), op_row(&g.act, g, j));
        let mut sums = [0.0; CH];
        for c in 0..CH {
            let [xc, xl, xr, xu, xd] = five(self.h, g, j, c);
            let f = five(self.rhs, g, j, c)[0];
            // Four lanes of sums (independent chains: they pipeline).
            // Whole groups of four first (a fixed-length inner loop, which
            // the compiler vectorises), then the rest.
            let mut acc = [0.0f64; 4];
            let m = xc.len();
            let res = |k: usize| {
                let nb = f64::from(xl[k]) + f64::from(xr[k]) + f64::from(xu[k]) + f64::from(xd[k]);
                f64::from(a[k]) * (f64::from(f[k]) - (f64::from(d[k]) * f64::from(xc[k]) - nb))
            };
            let whole = m / 4 * 4;
            // Per group, fixed-size arrays (one bounds check each, not one
            // per value, which kept the loop scalar).
            let quad = |v: &[f32], k0: usize| -> [f64; 4] {
                let q: &[f32; 4] = v[k0..k0 + 4].try_into().expect("four values");
                q.map(f64::from)
            };
            for k0 in (0..whole).step_by(4) {
                let (xc, xl, xr) = (quad(xc, k0), quad(xl, k0), quad(xr, k0));
                let (xu, xd, f) = (quad(xu, k0), quad(xd, k0), quad(f, k0));
                let (d, a) = (quad(d, k0), quad(a, k0));
                for l in 0..4 {
                    let nb = xl[l] + xr[l] + xu[l] + xd[l];
                    let r = a[l] * (f[l] - (d[l] * xc[l] - nb));
                    acc[l] += r * r;
                }
            }
            for k in whole..m {
                let r = res(k);
                acc[k - whole] += r * r;
            }
            sums[c] = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        }
        sums
    }
}

/// Restriction of a fine residual to coarse row `j` (see
/// [`Multigrid::restrict`]).
struct Restrict<'a> {
    f: &'a Grid,
    c: &'a Grid,
    natural: Sides,
    r: &'a [f32],
    /// The channels still being solved (the others are left alone).
    on: [bool; CH],
}

impl Rows<1> for Restrict<'_> {
    #[inline(always)]
    fn row(&self, jc: usize, [o]: [&mut [f32]; 1]) -> PerChannel {
        let n = self.f.stride() + 1;
        let mut t = take_row_buffer(n);
        self.channels(jc, &mut t[..n], o);
        return_row_buffer(t);
        [0.0; CH]
    }
}

impl Restrict<'_> {
    /// [`Rows::row`] with `t`, a buffer of a fine row's length plus one.
    #[inline(always)]
    fn channels(&self, jc: usize, t: &mut [f32], o: &mut [f32]) {
        let (f, cg, nat, r) = (self.f, self.c, self.natural, self.r);
        let (fs, fvr, cn) = (f.stride(), f.vrow(), cg.nx);
        let act = op_row(&cg.act, cg, jc);
        // Coarse row of fine row j's far weight: its parent's neighbour on
        // its side, or the mirror of a ghost row beyond a natural edge.
        let far_of = |j: usize| -> Option<usize> {
            if j % 2 == 0 {
                (j / 2).checked_sub(1).or(nat[2].then_some(0))
            } else if j / 2 + 1 < cg.ny {
                Some(j / 2 + 1)
            } else {
                nat[3].then_some(cg.ny - 1)
            }
        };
        // The contributing fine rows blended vertically (whole rows, with
        // one zero beyond the margin for the odd-width case), then the
        // horizontal weights: coarse logical column I gathers fine columns
        // 2I, 2I+1 (near) and 2I-1, 2I+2 (far); the ghost columns' far
        // weights fold back into the edge columns.
        let (lo, m) = cg.span(jc);
        for ch in 0..CH {
            if !self.on[ch] {
                continue;
            }
            let o = interior(o, cg, jc, ch);
            if m == 0 {
                continue;
            }
            t.iter_mut().for_each(|v| *v = 0.0);
            for jf in (2 * jc).saturating_sub(1)..(2 * jc + 3).min(f.ny) {
                let mut wv = 0.0;
                if jf / 2 == jc {
                    wv += NEAR;
                }
                if far_of(jf) == Some(jc) {
                    wv += FAR;
                }
                if wv == 0.0 {
                    continue;
                }
                let fr = &r[(jf + 1) * fvr + ch * fs..][..fs];
                for (tv, &rv) in t.iter_mut().zip(fr) {
                    *tv += wv * rv;
                }
            }
            // t[k] is fine storage column k: coarse column I takes storage
            // columns 2I + 1, 2I + 2 (near) and 2I, 2I + 3 (far).
            let tt = &t[2 * lo..2 * (lo + m) + 2];
            for (v, w) in o.iter_mut().zip(tt.windows(4).step_by(2)) {
                *v = NEAR * (w[1] + w[2]) + FAR * (w[0] + w[3]);
            }
            if nat[0] && lo == 0 {
                o[0] += FAR * t[1];
            }
            if nat[1] && lo + m == cn {
                o[m - 1] += FAR * t[2 * cn];
            }
            for (v, &a) in o.iter_mut().zip(act) {
                *v *= a;
            }
        }
    }
}

/// Bilinear prolongation added into fine row `j` (see
/// [`Multigrid::prolong_add`]).
struct ProlongAdd<'a> {
    f: &'a Grid,
    c: &'a Grid,
    xc: &'a [f32],
    /// The channels still being solved (the others are left alone).
    on: [bool; CH],
}

impl Rows<1> for ProlongAdd<'_> {
    #[inline(always)]
    fn row(&self, j: usize, [o]: [&mut [f32]; 1]) -> PerChannel {
        let (lo, m) = self.f.span(j);
        if m == 0 {
            return [0.0; CH];
        }
        // Fine columns p0..p1: the span widened to whole pairs (2I, 2I + 1)
        // of coarse columns I0..I1 (the added cells are off the domain).
        let (p0, p1) = (lo & !1, (lo + m + 1).min(self.f.nx));
        let (i0, i1) = (p0 / 2, p1.div_ceil(2));
        let n = self.c.stride() + 2 * (i1 - i0);
        let mut t = take_row_buffer(n);
        self.channels(j, (p0, p1), (i0, i1), &mut t[..n], o);
        return_row_buffer(t);
        [0.0; CH]
    }
}

impl ProlongAdd<'_> {
    /// [`Rows::row`] over fine columns `p0..p1` (coarse `i0..i1`) with `t`, a
    /// buffer of a coarse row's length plus `2 (i1 - i0)`.
    #[inline(always)]
    fn channels(
        &self,
        j: usize,
        (p0, p1): (usize, usize),
        (i0, i1): (usize, usize),
        t: &mut [f32],
        o: &mut [f32],
    ) {
        let (f, cg, xc) = (self.f, self.c, self.xc);
        let (fs, cs, cvr) = (f.stride(), cg.stride(), cg.vrow());
        let act = &f.act[(j + 1) * fs + 1 + p0..][..p1 - p0];
        let near = (j / 2 + 1) * cvr;
        let far = if j % 2 == 0 { near - cvr } else { near + cvr };
        let (t, eo) = t.split_at_mut(cs);
        let (even, odd) = eo.split_at_mut(i1 - i0);
        for ch in 0..CH {
            if !self.on[ch] {
                continue;
            }
            // Vertical blend of the two coarse rows (storage columns), then
            // per coarse column I the values of its fine columns 2I (with
            // its left neighbour) and 2I + 1 (with its right one).
            let (xn, xf) = (&xc[near + ch * cs..][..cs], &xc[far + ch * cs..][..cs]);
            for ((tv, &a), &b) in t.iter_mut().zip(xn).zip(xf) {
                *tv = NEAR * a + FAR * b;
            }
            let (tl, tm, tr) = (&t[i0..i1], &t[i0 + 1..i1 + 1], &t[i0 + 2..i1 + 2]);
            for k in 0..i1 - i0 {
                even[k] = NEAR * tm[k] + FAR * tl[k];
                odd[k] = NEAR * tm[k] + FAR * tr[k];
            }
            let o = &mut o[ch * fs + 1 + p0..ch * fs + 1 + p1];
            let mut pairs = o.chunks_exact_mut(2);
            let mut acts = act.chunks_exact(2);
            for ((op, ap), (&e, &d)) in (&mut pairs).zip(&mut acts).zip(even.iter().zip(&*odd)) {
                op[0] += ap[0] * e;
                op[1] += ap[1] * d;
            }
            if let ([ov], [av]) = (pairs.into_remainder(), acts.remainder()) {
                *ov += av * even[i1 - i0 - 1];
            }
        }
    }
}

thread_local! {
    /// Per thread, the row buffer of [`take_row_buffer`].
    static ROW_BUFFER: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// This thread's row buffer, at least `n` values long (contents
/// unspecified); hand it back with [`return_row_buffer`]. Kept per thread:
/// a pass's row kernels would otherwise allocate one per row. (Not a
/// closure-taking helper: the closure was kept out of line, compiled
/// without the row loop's target features.)
#[inline(always)]
fn take_row_buffer(n: usize) -> Vec<f32> {
    let mut v = ROW_BUFFER.take();
    if v.len() < n {
        v.resize(n, 0.0);
    }
    v
}

/// See [`take_row_buffer`].
#[inline(always)]
fn return_row_buffer(v: Vec<f32>) {
    ROW_BUFFER.set(v);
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

/// The vectors of a solve, channel-interleaved in the fine grid's storage.
#[derive(Debug, Clone, Default)]
struct SolveWork {
    /// Right-hand side of the correction's system.
    b: Vec<f32>,
    /// The correction h = f - s.
    h: Vec<f32>,
    r: Vec<f32>,
    z: Vec<f32>,
    d: Vec<f32>,
    /// The previous search direction (d and d_old swap every iteration).
    d_old: Vec<f32>,
    q: Vec<f32>,
    v: VWork,
    /// The frame and the source per channel on the box (operator layout),
    /// and which box cells lie inside the source: kept only for their
    /// allocations.
    frame_t: [Vec<f32>; 3],
    source_s: [Vec<f32>; 3],
    in_src: Vec<bool>,
    /// See [`VWork::cleared`].
    cleared: (usize, Vec<(usize, usize)>),
    /// The last region's hierarchy, reused while the domain repeats.
    region: Option<Region>,
    /// The domain of the fine grid being set up (operator layout), kept for
    /// its allocation.
    act: Vec<f32>,
    /// How many times a hierarchy was built (not reused).
    builds: usize,
}

/// What depends only on the region's domain (its cells in the box, the box
/// size and which sides are the frame's edge), not on the images or where
/// the box lies in the frame: the multigrid hierarchy and the boundary.
/// Kept between blends, so a region that only moves (a mouth followed
/// through a video) skips its setup.
#[derive(Debug, Clone)]
struct Region {
    mg: Multigrid,
    /// Fine-grid cells off the domain next to it (operator indices).
    ring: Vec<usize>,
}

impl Region {
    /// The hierarchy of the fine grid whose domain is `act` (1 on it, 0
    /// elsewhere, operator layout of an `nx x ny` grid).
    fn new(nx: usize, ny: usize, act: &[f32], natural: Sides) -> Region {
        let mut fine = Grid::new(nx, ny);
        fine.act.copy_from_slice(act);
        fine.activate_marked(natural);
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
        Region {
            mg: Multigrid::new(fine, natural),
            ring,
        }
    }

    /// Whether this is the hierarchy of the domain `act` (see
    /// [`Region::new`]).
    fn matches(&self, nx: usize, ny: usize, act: &[f32], natural: Sides) -> bool {
        let g = &self.mg.grids[0];
        g.nx == nx && g.ny == ny && self.mg.natural == natural && g.act == act
    }
}

/// Outcome of one channel's conjugate gradients: iterations and the final
/// true relative residual.
type ChannelSolve = (usize, f64);

/// Preconditioned conjugate gradients on the fine grid, the three channels
/// at once (each with its own scalars; a channel that has converged is
/// frozen), from `w.h`, until every channel's true relative residual
/// `||b - A h|| / norm_b` is below `tol`. Compiled twice: for AVX2 (eight
/// f32 lanes, chosen at run time when the processor has it) and for the
/// baseline target.
fn pcg(
    mg: &Multigrid,
    w: &mut SolveWork,
    norm_b: PerChannel,
    tol: f64,
    max_it: usize,
    par: bool,
) -> [ChannelSolve; CH] {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above), the
            // only requirement of calling a `target_feature(enable = "avx2")`
            // function; the body is safe Rust.
            return unsafe { pcg_avx2(mg, w, norm_b, tol, max_it, par) };
        }
    }
    pcg_body(mg, w, norm_b, tol, max_it, par)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pcg_avx2(
    mg: &Multigrid,
    w: &mut SolveWork,
    norm_b: PerChannel,
    tol: f64,
    max_it: usize,
    par: bool,
) -> [ChannelSolve; CH] {
    pcg_body(mg, w, norm_b, tol, max_it, par)
}

#[inline(always)]
fn pcg_body(
    mg: &Multigrid,
    w: &mut SolveWork,
    norm_b: PerChannel,
    tol: f64,
    max_it: usize,
    par: bool,
) -> [ChannelSolve; CH] {
    let g = &mg.grids[0];
    let p = g.parallel(par);
    let true_rel = |h: &[f32], b: &[f32]| -> PerChannel {
        let sq = g.true_residual_sq(p, h, b);
        [0, 1, 2].map(|c| sq[c].sqrt() / norm_b[c])
    };
    g.residual(p, &w.h, &w.b, &mut w.r, [true; CH]);
    let mut rz_old: [Option<f64>; CH] = [None; CH];
    let mut done: [Option<ChannelSolve>; CH] = [None; CH];
    let mut check = [true; CH];
    let mut it = 0;
    let mut rr = g.dots(p, &w.r, &w.r);
    loop {
        // Channels whose recurrence residual says converged: verify on the
        // true residual; restart the ones that drifted.
        let candidate: [bool; CH] =
            [0, 1, 2].map(|c| done[c].is_none() && check[c] && rr[c].sqrt() / norm_b[c] <= tol);
        let mut restart = [false; CH];
        if candidate.iter().any(|&v| v) {
            let rel = true_rel(&w.h, &w.b);
            for c in 0..CH {
                if candidate[c] {
                    if rel[c] <= tol {
                        done[c] = Some((it, rel[c]));
                    } else {
                        restart[c] = true;
                    }
                }
            }
        }
        for c in 0..CH {
            check[c] = !restart[c];
        }
        if restart.iter().any(|&v| v) {
            g.residual(p, &w.h, &w.b, &mut w.r, restart);
            for c in 0..CH {
                if restart[c] {
                    rz_old[c] = None;
                }
            }
        }
        if done.iter().all(Option::is_some) {
            break;
        }
        if it >= max_it {
            let rel = true_rel(&w.h, &w.b);
            for c in 0..CH {
                done[c].get_or_insert((it, rel[c]));
            }
            break;
        }
        let on: [bool; CH] = [0, 1, 2].map(|c| done[c].is_none());
        let rz = mg.precondition(par, on, &w.r, &mut w.z, &mut w.v);
        let mut beta = [0.0f32; CH];
        let mut fresh = [true; CH];
        for c in 0..CH {
            if let (None, Some(old)) = (done[c], rz_old[c]) {
                beta[c] = (rz[c] / old) as f32;
                fresh[c] = false;
            }
            rz_old[c] = Some(rz[c]);
        }
        std::mem::swap(&mut w.d, &mut w.d_old);
        let dq = g.direction_and_apply(p, &w.z, &w.d_old, beta, fresh, on, &mut w.d, &mut w.q);
        let mut alpha = [0.0f32; CH];
        let mut broke = false;
        for c in 0..CH {
            if done[c].is_some() {
                continue;
            }
            if dq[c].is_nan() || dq[c] <= 0.0 {
                broke = true;
            } else {
                alpha[c] = (rz[c] / dq[c]) as f32;
            }
        }
        if broke {
            // No descent left in some channel: give up on it with its true
            // residual (the caller reports it if above the tolerance).
            let rel = true_rel(&w.h, &w.b);
            for c in 0..CH {
                if done[c].is_none() && (dq[c].is_nan() || dq[c] <= 0.0) {
                    done[c] = Some((it, rel[c]));
                }
            }
        }
        rr = g.step(p, on, alpha, &w.d, &w.q, &mut w.h, &mut w.r);
        it += 1;
    }
    done.map(|v| v.expect("every channel finished"))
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
    let mut blender = PoissonBlender::new(*opts, None)?;
    // The work vectors (several MB) are kept per thread between calls: a
    // fresh allocation costs more in page faults than the solve's first
    // iterations. Their contents never carry over (see `SolveWork`).
    SCRATCH.with(|cell| {
        if let Ok(mut kept) = cell.try_borrow_mut() {
            std::mem::swap(&mut blender.work, &mut kept);
            let res = blender.blend_into(frame, source, origin, mask);
            std::mem::swap(&mut blender.work, &mut kept);
            res
        } else {
            blender.blend_into(frame, source, origin, mask)
        }
    })
}

thread_local! {
    /// The work vectors of [`blend_into`], reused by later calls on the
    /// same thread.
    static SCRATCH: std::cell::RefCell<SolveWork> = std::cell::RefCell::new(SolveWork::default());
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
    /// The correction, channel-interleaved like the solver's vectors.
    h: Vec<f32>,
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
    work: SolveWork,
    /// Whether the solver's passes may use the rayon pool.
    parallel: bool,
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
            work: SolveWork::default(),
            parallel: true,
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

        // 2. The fine grid, the source s on the box (s = 0 and `in_src`
        //    false outside the source) and, for mixed gradients, the frame t
        //    (otherwise the frame is read where needed, on the boundary).
        //    Every box cell is written below, the margins here.
        let mixed = self.opts.mixed_gradients;
        let at = |i: usize, j: usize| (j + 1) * (nx + 2) + i + 1;
        let mut act = std::mem::take(&mut self.work.act);
        let (mut t, mut s) = (
            std::mem::take(&mut self.work.frame_t),
            std::mem::take(&mut self.work.source_s),
        );
        let mut in_src = std::mem::take(&mut self.work.in_src);
        zero_margins_of(&mut act, nx, ny);
        zero_margins_of(&mut in_src, nx, ny);
        for v in &mut s {
            zero_margins_of(v, nx, ny);
        }
        if mixed {
            for v in &mut t {
                zero_margins_of(v, nx, ny);
            }
        }
        let (fraw, sraw) = (frame.as_raw(), source.as_raw());
        // Box columns that lie inside the source: i in ilo..ihi.
        let ilo = (ox - bx).clamp(0, nx as i64) as usize;
        let ihi = (ox + sw - bx).clamp(0, nx as i64) as usize;
        for j in 0..ny {
            let y = by + j as i64;
            let my = y - oy;
            let a0 = at(0, j);
            if mixed {
                let frow = &fraw[((y * fw + bx) * 3) as usize..((y * fw + bx) as usize + nx) * 3];
                let [t0, t1, t2] = t.each_mut().map(|v| &mut v[a0..a0 + nx]);
                for (((px, v0), v1), v2) in frow.chunks_exact(3).zip(t0).zip(t1).zip(t2) {
                    (*v0, *v1, *v2) = (px[0].into(), px[1].into(), px[2].into());
                }
            }
            // Off the source: s = 0, not in the source nor the domain.
            let (i0, i1) = if my < 0 || my >= sh || ilo >= ihi {
                (nx, nx)
            } else {
                (ilo, ihi)
            };
            for range in [a0..a0 + i0, a0 + i1.max(i0)..a0 + nx] {
                act[range.clone()].iter_mut().for_each(|v| *v = 0.0);
                in_src[range.clone()].iter_mut().for_each(|v| *v = false);
                for v in &mut s {
                    v[range.clone()].iter_mut().for_each(|v| *v = 0.0);
                }
            }
            if i0 >= i1 {
                continue;
            }
            let mx0 = (bx + ilo as i64 - ox) as usize;
            let srow = &sraw[(my as usize * sw as usize + mx0) * 3..][..(ihi - ilo) * 3];
            let mrow = &mraw[my as usize * sw as usize + mx0..][..ihi - ilo];
            let (ar, ir) = (
                &mut act[a0 + ilo..a0 + ihi],
                &mut in_src[a0 + ilo..a0 + ihi],
            );
            let [s0, s1, s2] = s.each_mut().map(|v| &mut v[a0 + ilo..a0 + ihi]);
            for (k, (px, &m)) in srow.chunks_exact(3).zip(mrow).enumerate() {
                (s0[k], s1[k], s2[k]) = (px[0].into(), px[1].into(), px[2].into());
                ir[k] = true;
                ar[k] = if m >= MASK_INSIDE { 1.0 } else { 0.0 };
            }
        }
        // The frame's channel c at box cell a (operator index).
        let frame_at = |a: usize, c: usize| -> f32 {
            let (j, i) = ((a / (nx + 2)) as i64 - 1, (a % (nx + 2)) as i64 - 1);
            f32::from(fraw[(((by + j) * fw + bx + i) * 3) as usize + c])
        };
        // 3. The hierarchy (the last one when the domain repeats) and the
        //    boundary: cells off the domain next to it, and their offset t - s
        //    (smoothed over time).
        let region = match self.work.region.take() {
            Some(r) if r.matches(nx, ny, &act, natural) => r,
            _ => {
                self.work.builds += 1;
                Region::new(nx, ny, &act, natural)
            }
        };
        self.work.act = act;
        let (mg, ring) = (&region.mg, &region.ring);
        let fine = &mg.grids[0];
        let st = fine.stride();
        let mut offset: Vec<[f32; 3]> = ring
            .iter()
            .map(|&a| [0, 1, 2].map(|c| frame_at(a, c) - s[c][a]))
            .collect();
        if let Some(sm) = self.smoothing {
            self.smooth_offsets(
                &sm,
                mask,
                (ox, oy),
                (bx, by),
                fine,
                ring,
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

        // 4. Right-hand sides, start and solve, the three channels at once.
        let g = fine;
        let (vr, vn) = (g.vrow(), g.vlen());
        let (tol, max_it) = (self.opts.tolerance, self.opts.max_iterations);
        let prev = self
            .previous
            .as_ref()
            .filter(|p| p.frame == frame.dimensions());
        let w = &mut self.work;
        // Every vector but b is written before it is read (the spans) or kept
        // zero (the rest): reused ones are only cleared outside the spans.
        zeroed(&mut w.b, vn);
        g.prepare(
            [
                &mut w.h,
                &mut w.r,
                &mut w.z,
                &mut w.d,
                &mut w.d_old,
                &mut w.q,
            ],
            &mut w.cleared,
        );
        mg.work(&mut w.v);
        // Boundary terms.
        for (k, &q) in ring.iter().enumerate() {
            for p in [q - 1, q + 1, q - st, q + st] {
                if g.act[p] != 0.0 {
                    let v0 = g.vec_index(p);
                    for c in 0..3 {
                        w.b[v0 + c * st] += if in_src[q] {
                            offset[k][c]
                        } else {
                            frame_at(p, c) - s[c][p]
                        };
                    }
                }
            }
        }
        if mixed {
            for c in 0..3 {
                add_mixed_guidance(g, &t[c], &s[c], &in_src, c, &mut w.b);
            }
        }
        // ||b|| of the system for f = s + h: b_f = b + A s (s taken as 0 off
        // the domain).
        let mut norm_b = [0f64; 3];
        let mut row = vec![0f32; nx];
        for j in 0..ny {
            let ob = g.at(0, j);
            let (d, a) = (&g.diag[ob..ob + nx], &g.act[ob..ob + nx]);
            let (al, ar) = (&g.act[ob - 1..ob - 1 + nx], &g.act[ob + 1..ob + 1 + nx]);
            let (au, ad) = (&g.act[ob - st..ob - st + nx], &g.act[ob + st..ob + st + nx]);
            for c in 0..3 {
                let sc = &s[c];
                let (sl, sr) = (&sc[ob - 1..ob - 1 + nx], &sc[ob + 1..ob + 1 + nx]);
                let (su, sd) = (&sc[ob - st..ob - st + nx], &sc[ob + st..ob + st + nx]);
                let sm = &sc[ob..ob + nx];
                let b = &w.b[(j + 1) * vr + c * st + 1..][..nx];
                // In f32 per row (a norm for scaling), rows summed in f64.
                for k in 0..nx {
                    let z = sm[k] * a[k];
                    let nb = sl[k] * al[k] + sr[k] * ar[k] + su[k] * au[k] + sd[k] * ad[k];
                    let q = a[k] * (d[k] * z - nb);
                    row[k] = (b[k] + q) * a[k];
                }
                norm_b[c] += row_dot(&row, &row);
            }
        }
        let norm_b = norm_b.map(|v| v.sqrt().max(1.0));
        // Start: the previous correction where the regions overlap, the mean
        // boundary offset elsewhere (0 off the domain: `w.h` may hold an
        // older blend's values there, see the end of this function).
        for j in 0..ny {
            let (lo, m) = g.span(j);
            let a = &g.act[g.at(lo, j)..][..m];
            for c in 0..3 {
                let row = &mut w.h[(j + 1) * vr + c * st + 1..][..nx];
                row[..lo].iter_mut().for_each(|v| *v = 0.0);
                row[lo + m..].iter_mut().for_each(|v| *v = 0.0);
                let mc = mean[c] as f32;
                for (hv, &av) in row[lo..lo + m].iter_mut().zip(a) {
                    *hv = mc * av;
                }
            }
            let Some(p) = prev else { continue };
            // The row of the previous box at this frame row, and the columns
            // i0..i1 of this row's span that lie in it.
            let pj = by + j as i64 - p.by;
            if pj < 0 || pj >= p.grid_ny as i64 {
                continue;
            }
            let pj = pj as usize;
            let shift = bx - p.bx;
            let i0 = (lo as i64).max(-shift);
            let i1 = ((lo + m) as i64).min(p.grid_nx as i64 - shift);
            if i0 >= i1 {
                continue;
            }
            let ps = p.grid_nx + 2;
            let (i0, i1) = (i0 as usize, i1 as usize);
            let pi0 = (i0 as i64 + shift) as usize;
            let pa = &p.act[(pj + 1) * ps + pi0 + 1..][..i1 - i0];
            let a = &g.act[g.at(i0, j)..][..i1 - i0];
            for c in 0..3 {
                let ph = &p.h[(pj + 1) * 3 * ps + c * ps + pi0 + 1..][..i1 - i0];
                let h = &mut w.h[(j + 1) * vr + c * st + 1 + i0..][..i1 - i0];
                for k in 0..h.len() {
                    if pa[k] != 0.0 && a[k] != 0.0 {
                        h[k] = ph[k];
                    }
                }
            }
        }
        // On a worker of the rayon pool (entered once per blend), so that the
        // passes split over threads are not each handed over from outside.
        // (A pool of one thread would only add the hand-overs.)
        let par = self.parallel && rayon::current_num_threads() > 1;
        let solved = if par {
            rayon::scope(|_| pcg(mg, w, norm_b, tol, max_it, par))
        } else {
            pcg(mg, w, norm_b, tol, max_it, par)
        };
        let mut stats = BlendStats {
            pixels,
            ..BlendStats::default()
        };
        for (c, &(it, rel)) in solved.iter().enumerate() {
            stats.iterations[c] = it;
            stats.residual[c] = rel;
            if rel.is_nan() || rel > tol {
                self.work.region = Some(region);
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
            let (lo, m) = g.span(j);
            let a0 = g.at(lo, j);
            let hb = (j + 1) * vr + 1 + lo;
            let [h0, h1, h2] = [0, 1, 2].map(|c| &self.work.h[hb + c * st..][..m]);
            let [s0, s1, s2] = [0, 1, 2].map(|c| &s[c][a0..a0 + m]);
            let act = &g.act[a0..a0 + m];
            let fp = ((y * fw + bx + lo as i64) * 3) as usize;
            let px = &mut fraw[fp..fp + 3 * m];
            for k in 0..m {
                if act[k] != 0.0 {
                    // Round half up; the cast saturates at 0 and 255.
                    px[3 * k] = (s0[k] + h0[k] + 0.5) as u8;
                    px[3 * k + 1] = (s1[k] + h1[k] + 0.5) as u8;
                    px[3 * k + 2] = (s2[k] + h2[k] + 0.5) as u8;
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
        // The next blend writes every value of `work.h` it reads: swap
        // rather than copy.
        std::mem::swap(&mut p.h, &mut self.work.h);
        self.previous = Some(p);
        self.work.region = Some(region);
        (self.work.frame_t, self.work.source_s, self.work.in_src) = (t, s, in_src);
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
/// difference minus the source's where the frame's is larger in magnitude,
/// into channel `c` of the interleaved right-hand side `b`.
fn add_mixed_guidance(g: &Grid, t: &[f32], s: &[f32], in_src: &[bool], c: usize, b: &mut [f32]) {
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
                    b[g.vec_index(p) + c * st] += dt - ds;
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn noise(w: u32, h: u32, seed: u64) -> RgbImage {
        let mut x = seed | 1;
        RgbImage::from_fn(w, h, |px, py| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let base = 40 + (px * 3 + py * 5) % 150;
            let n = (x >> 58) as u32;
            image::Rgb([
                (base + n) as u8,
                (base / 2 + n) as u8,
                (220 - base + n) as u8,
            ])
        })
    }

    /// A blob mask: the ellipse, or random discs (holes and islands).
    fn mask(w: u32, h: u32, seed: u64, ellipse: bool) -> GrayImage {
        if ellipse {
            return ellipse_mask(w, h);
        }
        let mut x = seed ^ 0x9e37_79b9_7f4a_7c15;
        let mut next = |m: u32| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 33) % u64::from(m.max(1))) as i64
        };
        let discs: Vec<(i64, i64, i64, bool)> = (0..6)
            .map(|k| (next(w), next(h), 3 + next(w.min(h) / 2), k % 3 != 2))
            .collect();
        GrayImage::from_fn(w, h, |px, py| {
            let mut inside = false;
            for &(cx, cy, r, add) in &discs {
                let (dx, dy) = (i64::from(px) - cx, i64::from(py) - cy);
                if dx * dx + dy * dy <= r * r {
                    inside = add;
                }
            }
            image::Luma([if inside { 255 } else { 0 }])
        })
    }

    /// Blends running at once on the pool's threads (each solve's helper
    /// then finds the other thread busy, or is taken by the other solve's
    /// thread between its own passes) give the serial results bit for bit.
    #[test]
    fn concurrent_blends_match_serial() {
        let frame = noise(320, 240, 7);
        let sources = [noise(241, 201, 11), noise(241, 201, 13)];
        let region = ellipse_mask(241, 201);
        let blend = |source: &RgbImage, parallel: bool| {
            let mut b = PoissonBlender::new(PoissonOptions::default(), None).unwrap();
            b.parallel = parallel;
            let mut out = frame.clone();
            b.blend_into(&mut out, source, (30, 20), &region).unwrap();
            out
        };
        let serial = sources.each_ref().map(|s| blend(s, false));
        for _ in 0..4 {
            let (a, b) = rayon::join(|| blend(&sources[0], true), || blend(&sources[1], true));
            assert!(
                a == serial[0] && b == serial[1],
                "a concurrent blend differs"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// Passes split over threads give the serial result bit for bit,
        /// on regions big enough to be split (several row chunks per pass
        /// on the fine and the first coarse grids), touching or leaving
        /// the frame, with and without mixed gradients.
        #[test]
        fn parallel_passes_match_serial(
            fw in 60u32..160, fh in 60u32..160, sw in 40u32..150, sh in 40u32..150,
            ox in -40i32..120, oy in -40i32..120, seed in any::<u64>(),
            mixed in any::<bool>(), ellipse in any::<bool>(),
        ) {
            let frame = noise(fw, fh, seed);
            let source = noise(sw, sh, seed.rotate_left(23));
            let mask = mask(sw, sh, seed, ellipse);
            let opts = PoissonOptions { mixed_gradients: mixed, ..PoissonOptions::default() };
            let mut outs = Vec::new();
            for parallel in [false, true] {
                let mut b = PoissonBlender::new(opts, Some(BoundarySmoothing::default())).unwrap();
                b.parallel = parallel;
                let mut out = frame.clone();
                let first = b.blend_into(&mut out, &source, (ox, oy), &mask);
                // A second, warm-started frame with the region moved.
                let mut out2 = frame.clone();
                let second = b.blend_into(&mut out2, &source, (ox + 1, oy - 1), &mask);
                outs.push((first.ok(), second.ok(), out, out2));
            }
            let (a, b) = (&outs[0], &outs[1]);
            prop_assert_eq!(a.0, b.0);
            prop_assert_eq!(a.1, b.1);
            prop_assert!(a.2 == b.2 && a.3 == b.3, "images differ");
            for stats in [a.0, a.1].into_iter().flatten() {
                for c in 0..3 {
                    prop_assert!(stats.residual[c] <= DEFAULT_TOLERANCE);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]

        /// A hierarchy kept from the previous blend (same domain, the box
        /// moved and the images changed) gives the result of a fresh
        /// blender bit for bit; a changed domain of the same box size is
        /// rebuilt.
        #[test]
        fn reused_hierarchy_matches_fresh(
            fw in 40u32..120, fh in 40u32..120, sw in 20u32..90, sh in 20u32..90,
            ox in -20i32..80, oy in -20i32..80, seed in any::<u64>(),
            mixed in any::<bool>(), ellipse in any::<bool>(),
        ) {
            let frame = noise(fw, fh, seed);
            let frame2 = noise(fw, fh, seed.rotate_left(7));
            let source = noise(sw, sh, seed.rotate_left(23));
            let mask = mask(sw, sh, seed, ellipse);
            let opts = PoissonOptions { mixed_gradients: mixed, ..PoissonOptions::default() };
            let mut kept = PoissonBlender::new(opts, None).unwrap();
            let mut out = frame.clone();
            let first = kept.blend_into(&mut out, &source, (ox, oy), &mask);
            let builds = kept.work.builds;
            kept.reset();
            // Moved by a whole 2x2 block of the frame, far from its edges the
            // box and the domain are the same.
            let o2 = (ox + 2, oy - 2);
            let mut out_kept = frame2.clone();
            let second = kept.blend_into(&mut out_kept, &source, o2, &mask);
            let mut fresh = PoissonBlender::new(opts, None).unwrap();
            let mut out_fresh = frame2.clone();
            let reference = fresh.blend_into(&mut out_fresh, &source, o2, &mask);
            prop_assert_eq!(second.ok(), reference.ok());
            prop_assert!(out_kept == out_fresh, "images differ");
            let inner = ox >= 4 && oy >= 4 && ox + sw as i32 + 4 <= fw as i32
                && oy + sh as i32 + 4 <= fh as i32;
            if first.is_ok_and(|s| s.pixels > 0) && inner {
                prop_assert_eq!(kept.work.builds, builds, "hierarchy rebuilt");
            }
            // Another domain in a box of the same size: rebuilt, and right.
            let mut other = mask.clone();
            let (cx, cy) = (sw / 2, sh / 2);
            other.put_pixel(cx, cy, image::Luma([255 - other.get_pixel(cx, cy).0[0]]));
            kept.reset();
            let mut out_kept = frame2.clone();
            let third = kept.blend_into(&mut out_kept, &source, o2, &other);
            let mut fresh = PoissonBlender::new(opts, None).unwrap();
            let mut out_fresh = frame2.clone();
            let reference = fresh.blend_into(&mut out_fresh, &source, o2, &other);
            prop_assert_eq!(third.ok(), reference.ok());
            prop_assert!(out_kept == out_fresh, "images differ (changed domain)");
            // Warm-started blends after a change of the rows' spans agree
            // with a cold one to within the rounding.
            let mut narrow = other.clone();
            for x in 0..sw {
                narrow.put_pixel(x, sh / 2, image::Luma([0]));
            }
            let mut last = None;
            for _ in 0..2 {
                let mut out = frame2.clone();
                last = Some((kept.blend_into(&mut out, &source, o2, &narrow), out));
            }
            let (warm, out_warm) = last.unwrap();
            let mut out_cold = frame2.clone();
            let cold = PoissonBlender::new(opts, None)
                .unwrap()
                .blend_into(&mut out_cold, &source, o2, &narrow);
            prop_assert_eq!(warm.is_ok(), cold.is_ok());
            let worst = out_warm
                .as_raw()
                .iter()
                .zip(out_cold.as_raw())
                .map(|(&p, &q)| (i16::from(p) - i16::from(q)).abs())
                .max();
            prop_assert!(worst <= Some(1), "warm and cold differ by {:?}", worst);
        }
    }

    /// The restriction is the transpose of the prolongation (the V-cycle,
    /// so the preconditioner, is symmetric), natural boundaries included.
    #[test]
    fn restriction_is_prolongation_transposed() {
        for (nx, ny, natural) in [
            (9, 7, [false; 4]),
            (10, 8, [true, false, true, false]),
            (11, 6, [false, true, false, true]),
            (8, 9, [true; 4]),
        ] {
            let mut fine = Grid::new(nx, ny);
            for j in 0..ny {
                for i in 0..nx {
                    if (i * 7 + j * 3) % 11 != 0 {
                        fine.activate(i, j, natural);
                    }
                }
            }
            let mut c = fine.coarsen(natural);
            fine.find_spans();
            c.find_spans();
            let mg = Multigrid {
                grids: vec![fine, c],
                natural,
                ..Multigrid::default()
            };
            let (f, c) = (&mg.grids[0], &mg.grids[1]);
            let fill = |g: &Grid, seed: usize| -> Vec<f32> {
                let mut v = vec![0.0f32; g.vlen()];
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        let a = g.at(i, j);
                        for ch in 0..CH {
                            let x = ((a * 31 + ch * 17 + seed) % 13) as f32 - 6.0;
                            v[g.vec_index(a) + ch * g.stride()] = x * g.act[a];
                        }
                    }
                }
                v
            };
            let (rf, mut xc) = (fill(f, 1), fill(c, 5));
            let mut rc = vec![0.0f32; c.vlen()];
            mg.restrict(0, false, [true; CH], &rf, &mut rc);
            let mut px = vec![0.0f32; f.vlen()];
            mg.prolong_add(0, false, [true; CH], &mut xc, &mut px);
            let lhs: f64 = rc.iter().zip(&xc).map(|(&p, &q)| f64::from(p * q)).sum();
            let rhs: f64 = rf.iter().zip(&px).map(|(&p, &q)| f64::from(p * q)).sum();
            assert!(
                (lhs - rhs).abs() <= 1e-4 * lhs.abs().max(1.0),
                "{nx}x{ny} {natural:?}: <R r, x> = {lhs}, <r, P x> = {rhs}"
            );
        }
    }
}
