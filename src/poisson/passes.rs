//! The passes over a grid: one loop over its rows per step of the solve (the
//! residual, two damped-Jacobi sweeps, the conjugate gradients' direction
//! and step, dot products, the true residual, restriction and
//! prolongation).
//!
//! Each pass is a row kernel ([`Rows`]) run by `Grid::for_rows`: whole-row
//! loops over the row's span that the compiler vectorises, compiled twice,
//! for AVX2 (chosen at run time when the processor has it: about twice the
//! baseline's speed) and for the baseline target. Rows go in fixed chunks
//! over the rayon pool and the chunks' sums are added in chunk order, so a
//! pass gives the same result bit for bit on one core or many. Passes that
//! follow each other are fused where that saves a pass over the operator:
//! the two Jacobi sweeps before the coarse correction in one pass from zero
//! (the first sweep formed on the fly), the two after in one pass (the first
//! sweep's rows kept in three row slots per task), the new search direction
//! with the operator applied to it.

#![allow(clippy::needless_range_loop)]
// index-heavy stencil code reads best with indices
// One `unsafe` call: the AVX2 build of the row loops, after checking the
// processor has AVX2 (measured: about twice the baseline's speed).
#![allow(unsafe_code)]

use rayon::prelude::*;

use super::grid::{Grid, PerChannel, Sides, CH};

/// Damping of the Jacobi smoother (4/5 is the best smoothing factor for the
/// 5-point Laplacian).
const JACOBI_OMEGA: f32 = 0.8;
/// Cells (all channels) per parallel task of a pass: rows are handed out in
/// chunks of about this size, the same chunks whether run on one core or
/// many, so the sums (added in chunk order) are the same bit for bit.
const TASK_CELLS: usize = 8192;
/// Passes over grids smaller than two tasks run on the calling thread.
const PARALLEL_CELLS: usize = 2 * TASK_CELLS;
/// Bilinear weights of cell-centred 2x coarsening: a fine cell takes 3/4 of
/// its parent and 1/4 of the parent's neighbour on its side, per axis.
const NEAR: f32 = 0.75;
const FAR: f32 = 0.25;

impl Grid {
    /// Whether passes over this grid are worth splitting over threads.
    #[inline]
    pub(super) fn parallel(&self, allowed: bool) -> bool {
        allowed && CH * self.nx * self.ny >= PARALLEL_CELLS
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
    pub(super) fn residual(
        &self,
        par: bool,
        x: &[f32],
        rhs: &[f32],
        r: &mut [f32],
        which: [bool; CH],
    ) {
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
    pub(super) fn two_jacobi(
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
    pub(super) fn two_sweeps_from_zero(
        &self,
        par: bool,
        on: [bool; CH],
        rhs: &[f32],
        out: &mut [f32],
    ) {
        self.for_rows(par, [out], &TwoSweepsFromZero { g: self, rhs, on });
    }

    /// The new search direction `d = z + beta d_old` (just `z` for the
    /// channels in `fresh`) into `d_new`, and `q = A d`, in one pass (the
    /// neighbours' directions are formed on the fly); returns `d . q`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn direction_and_apply(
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
    pub(super) fn step(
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
    pub(super) fn dots(&self, par: bool, x: &[f32], y: &[f32]) -> PerChannel {
        self.for_rows(par, [], &Dots { g: self, x, y })
    }

    /// `||b - A h||^2` per channel, in f64 from the f32 iterate.
    pub(super) fn true_residual_sq(&self, par: bool, h: &[f32], rhs: &[f32]) -> PerChannel {
        self.for_rows(par, [], &TrueResidual { g: self, h, rhs })
    }
}

/// The coarse right-hand side `bc` on grid `c`: the transpose of
/// [`prolong_add`] applied to the fine residual `r` on grid `f` (zero off
/// the domain), formed per coarse row from the (up to four) fine rows it
/// gathers; the mirrored natural-boundary ghosts are folded back into the
/// edge cells.
#[allow(clippy::too_many_arguments)]
pub(super) fn restrict(
    f: &Grid,
    c: &Grid,
    natural: Sides,
    par: bool,
    on: [bool; CH],
    r: &[f32],
    bc: &mut [f32],
) {
    let kernel = Restrict {
        f,
        c,
        natural,
        r,
        on,
    };
    c.for_rows(par, [bc], &kernel);
}

/// `xf += P xc`: the bilinear prolongation from grid `c` (its margins
/// holding the natural boundaries' ghosts) added on grid `f`'s domain.
pub(super) fn prolong_add(
    f: &Grid,
    c: &Grid,
    par: bool,
    on: [bool; CH],
    xc: &[f32],
    xf: &mut [f32],
) {
    f.for_rows(par, [xf], &ProlongAdd { f, c, xc, on });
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

/// Restriction of a fine residual to coarse row `j` (see [`restrict`]).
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

/// Bilinear prolongation added into fine row `j` (see [`prolong_add`]).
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
pub(super) fn row_dot(a: &[f32], b: &[f32]) -> f64 {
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
