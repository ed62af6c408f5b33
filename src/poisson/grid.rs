//! One grid of the region's bounding box, the fine grid or a coarser one of
//! the hierarchy: its storage, its domain and the operator on it.
//!
//! Every grid keeps a one-cell margin of zeros all round, so the stencil
//! loops have no edge cases and vectorise, and holds the three colour
//! channels of a row side by side in its vectors, so one pass reads the
//! operator's arrays once for three values per cell. Each row is computed
//! only from its first to its last domain cell (its span: about a fifth of
//! the box around an ellipse is skipped); outside the spans every vector
//! stays zero for the whole solve, so reused vectors are only cleared there
//! when the spans change.

#![allow(clippy::needless_range_loop)] // index-heavy stencil code reads best with indices

/// Mask values from this up are inside the region.
pub(super) const MASK_INSIDE: u8 = 128;

/// Which sides of the region's box are the frame's edge (natural boundary),
/// in the order left, right, top, bottom.
pub(super) type Sides = [bool; 4];

/// Colour channels, solved together: every vector holds the three channels
/// of a grid row next to each other (channel-interleaved rows), so one pass
/// of a stencil reads the operator's arrays once for three values per cell.
pub(super) const CH: usize = 3;
/// Per-channel values of a pass (dot products, CG scalars).
pub(super) type PerChannel = [f64; CH];

/// One grid of the multigrid hierarchy: `nx x ny` cells of the region's box
/// stored with a one-cell margin of zeros all round, so the stencil loops
/// have no edge cases and vectorise. The operator's arrays have row stride
/// `nx + 2`; the vectors are channel-interleaved, row stride `3 (nx + 2)`
/// (channel c of row r starts at `r * 3 (nx + 2) + c (nx + 2)`, each
/// channel row with its own margin cells). Cells off the domain have
/// `diag == inv_diag == act == 0` and their values are kept 0 (the Dirichlet
/// boundary of the correction).
#[derive(Debug, Clone, Default)]
pub(super) struct Grid {
    pub(super) nx: usize,
    pub(super) ny: usize,
    /// Number of neighbours inside the frame (the operator's diagonal).
    pub(super) diag: Vec<f32>,
    pub(super) inv_diag: Vec<f32>,
    /// 1 on the domain, 0 elsewhere.
    pub(super) act: Vec<f32>,
    /// Domain cells near the Dirichlet boundary, as vector indices of
    /// channel 0, in storage order: they get extra Gauss-Seidel sweeps (the
    /// irregular boundary is where the coarse grids approximate the fine
    /// operator worst).
    pub(super) band: Vec<usize>,
    /// The same cells' operator indices.
    pub(super) band_op: Vec<usize>,
    /// Per row, the columns `lo..hi` from its first to its last domain cell
    /// (`lo == hi` for none): the passes compute only there (everything
    /// outside is zero in every vector), which skips about a fifth of the
    /// box around an ellipse.
    pub(super) span: Vec<(usize, usize)>,
}

impl Grid {
    pub(super) fn new(nx: usize, ny: usize) -> Grid {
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
    pub(super) fn find_spans(&mut self) {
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
    pub(super) fn span(&self, j: usize) -> (usize, usize) {
        let (lo, hi) = self.span[j];
        (lo, hi - lo)
    }

    /// Fills [`Grid::band`]: domain cells within `depth` steps of a cell of
    /// the box that is off the domain (after [`Grid::find_spans`]).
    pub(super) fn find_band(&mut self, depth: usize) {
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

    /// Row stride of the operator's arrays: the width plus the margins.
    #[inline]
    pub(super) fn stride(&self) -> usize {
        self.nx + 2
    }

    /// Length of one interleaved vector row (all channels).
    #[inline]
    pub(super) fn vrow(&self) -> usize {
        CH * self.stride()
    }

    /// Length of the operator's arrays.
    #[inline]
    pub(super) fn len(&self) -> usize {
        self.diag.len()
    }

    /// Length of a vector (all channels).
    #[inline]
    pub(super) fn vlen(&self) -> usize {
        CH * self.len()
    }

    /// Storage index of logical cell (i, j) in the operator's arrays.
    #[inline]
    pub(super) fn at(&self, i: usize, j: usize) -> usize {
        (j + 1) * (self.nx + 2) + i + 1
    }

    /// Vector index of channel 0 of the cell at operator index `a`.
    #[inline]
    pub(super) fn vec_index(&self, a: usize) -> usize {
        let s = self.stride();
        (a / s) * CH * s + a % s
    }

    /// Marks cell (i, j) as an unknown; its diagonal counts the neighbours
    /// that are not across a natural boundary.
    pub(super) fn activate(&mut self, i: usize, j: usize, natural: Sides) {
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
    pub(super) fn activate_marked(&mut self, natural: Sides) {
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

    pub(super) fn count(&self) -> usize {
        self.act.iter().filter(|&&a| a != 0.0).count()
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
    pub(super) fn prepare<const K: usize>(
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
    pub(super) fn zero_margins(&self, x: &mut [f32]) {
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

/// Sizes `v` for an `nx x ny` box in operator layout (a one-cell margin
/// all round) and sets its margin cells to the default value; the box's
/// cells are left as they are, for the caller to write every one.
pub(super) fn zero_margins_of<T: Copy + Default>(v: &mut Vec<T>, nx: usize, ny: usize) {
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

pub(super) fn zeroed(v: &mut Vec<f32>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}
