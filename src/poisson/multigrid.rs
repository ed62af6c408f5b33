//! The geometric multigrid hierarchy of a region and its V-cycle, the
//! preconditioner of the conjugate gradients.
//!
//! Cell-centred 2x coarsening (a coarse cell is in the domain when three of
//! its four children are), rediscretised 5-point operators, bilinear
//! prolongation with restriction its transpose (so the preconditioner is
//! symmetric), natural boundaries mirrored at the frame's edge. On every
//! grid but the coarsest, two damped-Jacobi sweeps before and after the
//! coarse correction (each pair in one pass), plus two Gauss-Seidel sweeps
//! over the cells within two steps of the boundary, where the coarse grids
//! fit worst (backwards after the correction, so the cycle stays symmetric);
//! on the coarsest grid (at most 64 cells) a dense Cholesky solve.

#![allow(clippy::needless_range_loop)] // index-heavy stencil code reads best with indices

use super::grid::{Grid, PerChannel, Sides, CH};
use super::passes;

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

impl Grid {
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
}

/// Geometric multigrid hierarchy of one region.
#[derive(Debug, Clone, Default)]
pub(super) struct Multigrid {
    pub(super) grids: Vec<Grid>,
    pub(super) natural: Sides,
    /// Vector indices (channel 0) of the coarsest grid's unknowns.
    coarse_cells: Vec<usize>,
    /// Cholesky factor (row-major lower triangle, n x n) of the coarsest
    /// operator.
    chol: Vec<f64>,
}

/// Per-level work vectors of a V-cycle (channel-interleaved).
#[derive(Debug, Clone, Default)]
pub(super) struct VWork {
    x: Vec<Vec<f32>>,
    b: Vec<Vec<f32>>,
    t: Vec<Vec<f32>>,
    dense: Vec<f64>,
    /// Per level, the width and the spans the vectors were last cleared
    /// for (outside them they are still zero).
    cleared: Vec<(usize, Vec<(usize, usize)>)>,
}

impl Multigrid {
    pub(super) fn new(fine: Grid, natural: Sides) -> Multigrid {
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
    pub(super) fn work(&self, w: &mut VWork) {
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

    /// Coarse right-hand side of grid `k + 1` from the residual `r` of grid
    /// `k` (see [`passes::restrict`]).
    fn restrict(&self, k: usize, par: bool, on: [bool; CH], r: &[f32], bc: &mut [f32]) {
        let (f, c) = (&self.grids[k], &self.grids[k + 1]);
        passes::restrict(f, c, self.natural, par, on, r, bc);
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
        passes::prolong_add(f, c, par, on, xc, xf);
        c.zero_margins(xc);
    }

    /// z = M^-1 r: one symmetric V-cycle from zero; returns `r . z` per
    /// channel.
    #[inline(always)]
    pub(super) fn precondition(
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

#[cfg(test)]
mod tests {
    use super::*;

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
