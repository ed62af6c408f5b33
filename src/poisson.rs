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
//! the frame's difference is larger in magnitude). At the frame's edge the
//! missing neighbours are simply absent (a natural boundary), so a region that
//! touches or leaves the frame is handled exactly, where OpenCV's
//! `seamlessClone` refuses.
//!
//! ## The solver
//! Per channel, preconditioned conjugate gradients on exactly that system,
//! to a relative residual `||b - A f|| / ||b||` below
//! [`PoissonOptions::tolerance`] (default 1e-5). The preconditioner is one
//! symmetric multigrid V-cycle built by 2x2 aggregation with Galerkin coarse
//! operators (so any mask shape coarsens correctly) and damped-Jacobi
//! smoothing (branch-free loops over whole rows that the compiler
//! vectorises). The start is the source shifted by the mean boundary offset,
//! or, in a [`PoissonBlender`], the previous frame's correction. The three
//! channels are solved in parallel. A direct DST solve was not chosen because
//! it is exact only on rectangles; the mouth region is an ellipse.
//!
//! ## Flicker
//! Blending frame by frame makes the region's colour follow the noise of its
//! boundary. [`PoissonBlender`] can smooth the boundary offset (frame minus
//! source on the boundary) over time: an exponential moving average, clamped
//! to within [`BoundarySmoothing::max_deviation`] of the current frame's
//! offset, so the seam error stays bounded and a real change (a cut, a head
//! turn) is followed at once.

#![allow(clippy::needless_range_loop)] // index-heavy stencil code reads best with indices

use crate::error::{Error, Result};
use crate::raster::{GrayImage, RgbImage};

/// Default relative residual the solver stops at.
pub const DEFAULT_TOLERANCE: f64 = 1e-5;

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
    /// Final relative residual, per channel.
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

/// One level of the operator: a symmetric 5-point stencil on an `nx x ny`
/// grid stored with a one-cell margin of zeros all round (row stride
/// `nx + 2`), so the stencil loops have no edge cases and vectorise;
/// `diag == 0` marks cells that are not unknowns.
#[derive(Debug, Clone, Default)]
struct Level {
    nx: usize,
    ny: usize,
    diag: Vec<f32>,
    inv_diag: Vec<f32>,
    /// Coupling to the east neighbour (x + 1).
    we: Vec<f32>,
    /// Coupling to the south neighbour (y + 1).
    ws: Vec<f32>,
    /// 1 for unknowns, 0 elsewhere.
    active: Vec<f32>,
}

impl Level {
    fn zeros(nx: usize, ny: usize) -> Level {
        let n = (nx + 2) * (ny + 2);
        Level {
            nx,
            ny,
            diag: vec![0.0; n],
            inv_diag: vec![0.0; n],
            we: vec![0.0; n],
            ws: vec![0.0; n],
            active: vec![0.0; n],
        }
    }

    fn stride(&self) -> usize {
        self.nx + 2
    }

    /// Storage index of logical cell (i, j).
    fn at(&self, i: usize, j: usize) -> usize {
        (j + 1) * (self.nx + 2) + i + 1
    }

    /// y = A x (on the interior; the margin of y is left alone).
    fn apply(&self, x: &[f32], y: &mut [f32]) {
        let s = self.stride();
        for j in 0..self.ny {
            let b = (j + 1) * s + 1;
            let e = b + self.nx;
            let yr = &mut y[b..e];
            let (xc, xl, xr) = (&x[b..e], &x[b - 1..e - 1], &x[b + 1..e + 1]);
            let (xu, xd) = (&x[b - s..e - s], &x[b + s..e + s]);
            let (d, wc, wl) = (&self.diag[b..e], &self.we[b..e], &self.we[b - 1..e - 1]);
            let (sc, su) = (&self.ws[b..e], &self.ws[b - s..e - s]);
            for k in 0..self.nx {
                yr[k] =
                    d[k] * xc[k] - wc[k] * xr[k] - wl[k] * xl[k] - sc[k] * xd[k] - su[k] * xu[k];
            }
        }
    }

    /// Galerkin coarsening by 2x2 aggregation.
    fn coarsen(&self) -> Level {
        let mut c = Level::zeros(self.nx.div_ceil(2), self.ny.div_ceil(2));
        for j in 0..self.ny {
            for i in 0..self.nx {
                let f = self.at(i, j);
                if self.active[f] == 0.0 {
                    continue;
                }
                let a = c.at(i / 2, j / 2);
                c.diag[a] += self.diag[f];
                c.active[a] = 1.0;
                if self.we[f] != 0.0 {
                    if i % 2 == 0 {
                        c.diag[a] -= 2.0 * self.we[f];
                    } else {
                        c.we[a] += self.we[f];
                    }
                }
                if self.ws[f] != 0.0 {
                    if j % 2 == 0 {
                        c.diag[a] -= 2.0 * self.ws[f];
                    } else {
                        c.ws[a] += self.ws[f];
                    }
                }
            }
        }
        for a in 0..c.diag.len() {
            c.inv_diag[a] = if c.diag[a] > 0.0 {
                1.0 / c.diag[a]
            } else {
                0.0
            };
        }
        c
    }

    fn len(&self) -> usize {
        self.diag.len()
    }
}

/// Multigrid hierarchy.
#[derive(Debug, Clone, Default)]
struct Hierarchy {
    levels: Vec<Level>,
}

const SMOOTH_SWEEPS: usize = 2;
const JACOBI_OMEGA: f32 = 0.8;
const COARSE_SCALE: f32 = 1.6;
const COARSEST_CELLS: usize = 64;
const COARSEST_SWEEPS: usize = 30;

#[derive(Debug, Clone, Default)]
struct VScratch {
    x: Vec<Vec<f32>>,
    b: Vec<Vec<f32>>,
    r: Vec<Vec<f32>>,
}

impl Hierarchy {
    fn new(fine: Level) -> Self {
        let mut levels = vec![fine];
        loop {
            let l = levels.last().expect("non-empty");
            if l.nx * l.ny <= COARSEST_CELLS || l.nx <= 2 || l.ny <= 2 {
                break;
            }
            let c = l.coarsen();
            levels.push(c);
        }
        Hierarchy { levels }
    }

    fn scratch(&self) -> VScratch {
        VScratch {
            x: self.levels.iter().map(|l| vec![0.0; l.len()]).collect(),
            b: self.levels.iter().map(|l| vec![0.0; l.len()]).collect(),
            r: self.levels.iter().map(|l| vec![0.0; l.len()]).collect(),
        }
    }

    fn jacobi(l: &Level, x: &mut [f32], b: &[f32], r: &mut [f32], sweeps: usize) {
        for _ in 0..sweeps {
            l.apply(x, r);
            for ((x, r), (b, d)) in x.iter_mut().zip(r.iter()).zip(b.iter().zip(&l.inv_diag)) {
                *x += JACOBI_OMEGA * d * (b - r);
            }
        }
    }

    /// z = M^-1 r, one symmetric V-cycle from zero.
    fn precondition(&self, r: &[f32], z: &mut [f32], s: &mut VScratch) {
        s.b[0].copy_from_slice(r);
        let last = self.levels.len() - 1;
        for k in 0..self.levels.len() {
            let l = &self.levels[k];
            s.x[k].iter_mut().for_each(|v| *v = 0.0);
            let sweeps = if k == last {
                COARSEST_SWEEPS
            } else {
                SMOOTH_SWEEPS
            };
            {
                let (x, b, rr) = (&mut s.x[k], &s.b[k], &mut s.r[k]);
                Self::jacobi(l, x, b, rr, sweeps);
            }
            if k == last {
                break;
            }
            // Residual, restricted by summing 2x2 children.
            l.apply(&s.x[k], &mut s.r[k]);
            let c = &self.levels[k + 1];
            let (lo, hi) = s.b.split_at_mut(k + 1);
            let (bf, bc) = (&lo[k], &mut hi[0]);
            bc.iter_mut().for_each(|v| *v = 0.0);
            for j in 0..l.ny {
                let fb = l.at(0, j);
                let cb = c.at(0, j / 2);
                for i in 0..l.nx {
                    let f = fb + i;
                    bc[cb + i / 2] += (bf[f] - s.r[k][f]) * l.active[f];
                }
            }
        }
        for k in (0..last).rev() {
            let l = &self.levels[k];
            let c = &self.levels[k + 1];
            let (lo, hi) = s.x.split_at_mut(k + 1);
            let (xf, xc) = (&mut lo[k], &hi[0]);
            for j in 0..l.ny {
                let fb = l.at(0, j);
                let cb = c.at(0, j / 2);
                for i in 0..l.nx {
                    let f = fb + i;
                    xf[f] += COARSE_SCALE * xc[cb + i / 2] * l.active[f];
                }
            }
            let (x, b, rr) = (&mut s.x[k], &s.b[k], &mut s.r[k]);
            Self::jacobi(l, x, b, rr, SMOOTH_SWEEPS);
        }
        z.copy_from_slice(&s.x[0]);
    }
}

/// The region of one blend: the frame box it lives in, which cells are
/// unknowns, and the multigrid hierarchy. Depends only on the mask, the
/// origin and the frame size, so a [`PoissonBlender`] caches it.
#[derive(Debug, Clone)]
struct Region {
    key: (u32, u32, i64, i64, u64),
    /// Box in frame coordinates: x0, y0, width, height (the region plus a
    /// one-pixel ring of boundary pixels, clipped to the frame).
    bx: usize,
    by: usize,
    hier: Hierarchy,
    pixels: usize,
}

fn mask_hash(mask: &GrayImage) -> u64 {
    // FNV-1a over the binarised mask.
    let mut h: u64 = 0xcbf29ce484222325;
    for &v in mask.as_raw() {
        h ^= u64::from(v >= 128);
        h = h.wrapping_mul(0x100000001b3);
    }
    h ^ (u64::from(mask.width()) << 32 | u64::from(mask.height()))
}

impl Region {
    fn new(frame: (u32, u32), origin: (i64, i64), mask: &GrayImage) -> Option<Region> {
        let (fw, fh) = (frame.0 as i64, frame.1 as i64);
        let in_omega = |x: i64, y: i64| -> bool {
            let (mx, my) = (x - origin.0, y - origin.1);
            x >= 0
                && y >= 0
                && x < fw
                && y < fh
                && mx >= 0
                && my >= 0
                && mx < i64::from(mask.width())
                && my < i64::from(mask.height())
                && mask.get_pixel(mx as u32, my as u32).0[0] >= 128
        };
        // Bounding box of Omega.
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for my in 0..i64::from(mask.height()) {
            for mx in 0..i64::from(mask.width()) {
                let (x, y) = (mx + origin.0, my + origin.1);
                if in_omega(x, y) {
                    x0 = x0.min(x);
                    y0 = y0.min(y);
                    x1 = x1.max(x);
                    y1 = y1.max(y);
                }
            }
        }
        if x0 > x1 {
            return None;
        }
        let (bx0, by0) = ((x0 - 1).max(0), (y0 - 1).max(0));
        let (bx1, by1) = ((x1 + 1).min(fw - 1), (y1 + 1).min(fh - 1));
        let (nx, ny) = ((bx1 - bx0 + 1) as usize, (by1 - by0 + 1) as usize);
        let mut l = Level::zeros(nx, ny);
        let mut pixels = 0;
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = (bx0 + i as i64, by0 + j as i64);
                if !in_omega(x, y) {
                    continue;
                }
                pixels += 1;
                let c = l.at(i, j);
                l.active[c] = 1.0;
                let nb = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                    .iter()
                    .filter(|&&(qx, qy)| qx >= 0 && qy >= 0 && qx < fw && qy < fh)
                    .count();
                l.diag[c] = nb as f32;
                l.inv_diag[c] = 1.0 / nb as f32;
                if in_omega(x + 1, y) {
                    l.we[c] = 1.0;
                }
                if in_omega(x, y + 1) {
                    l.ws[c] = 1.0;
                }
            }
        }
        Some(Region {
            key: (frame.0, frame.1, origin.0, origin.1, mask_hash(mask)),
            bx: bx0 as usize,
            by: by0 as usize,
            hier: Hierarchy::new(l),
            pixels,
        })
    }
}

/// Per-channel inputs of the solve, on the region's box.
struct ChannelProblem {
    /// Right-hand side b.
    b: Vec<f32>,
    /// Start value of f.
    x0: Vec<f32>,
}

/// `sum a[i] * b[i]`: eight f32 lanes per block of 256 (vectorises), blocks
/// summed in f64 (keeps the 1e-5 stopping test meaningful).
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

/// Preconditioned conjugate gradients on the region's fine operator.
fn pcg(hier: &Hierarchy, p: &ChannelProblem, tol: f64, max_it: usize) -> (Vec<f32>, usize, f64) {
    let l = &hier.levels[0];
    let n = l.len();
    let mut s = hier.scratch();
    let mut x = p.x0.clone();
    let mut r = vec![0.0f32; n];
    l.apply(&x, &mut r);
    for i in 0..n {
        r[i] = (p.b[i] - r[i]) * l.active[i];
    }
    let norm_b = dot(&p.b, &p.b).sqrt().max(1e-30);
    let mut rel = dot(&r, &r).sqrt() / norm_b;
    if rel <= tol {
        return (x, 0, rel);
    }
    let mut z = vec![0.0f32; n];
    hier.precondition(&r, &mut z, &mut s);
    let mut d = z.clone();
    let mut rz = dot(&r, &z);
    let mut q = vec![0.0f32; n];
    for it in 1..=max_it {
        // q = A d; A d is zero off the region (no couplings there).
        l.apply(&d, &mut q);
        let dq = dot(&d, &q);
        if dq <= 0.0 {
            return (x, it, rel);
        }
        let alpha = (rz / dq) as f32;
        for ((x, r), (d, q)) in x.iter_mut().zip(r.iter_mut()).zip(d.iter().zip(&q)) {
            *x += alpha * d;
            *r -= alpha * q;
        }
        rel = dot(&r, &r).sqrt() / norm_b;
        if rel <= tol {
            return (x, it, rel);
        }
        hier.precondition(&r, &mut z, &mut s);
        let rz_new = dot(&r, &z);
        let beta = (rz_new / rz) as f32;
        rz = rz_new;
        for (d, z) in d.iter_mut().zip(&z) {
            *d = z + beta * *d;
        }
    }
    (x, max_it, rel)
}

/// Temporal smoothing of the boundary offset (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundarySmoothing {
    /// Weight of the previous frame's smoothed offset in the moving average,
    /// in 0..1. Default: 0.8.
    pub previous_weight: f32,
    /// Largest allowed difference between the smoothed and the current
    /// boundary offset, in 8-bit levels (bounds the seam). Default: 4.
    pub max_deviation: f32,
}

impl Default for BoundarySmoothing {
    fn default() -> Self {
        BoundarySmoothing {
            previous_weight: 0.8,
            max_deviation: 4.0,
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

/// Blends frame after frame, caching the region's multigrid hierarchy while
/// the mask and origin stay the same, warm-starting from the previous frame's
/// correction and (optionally) smoothing the boundary offset over time.
#[derive(Debug, Clone)]
pub struct PoissonBlender {
    opts: PoissonOptions,
    smoothing: Option<BoundarySmoothing>,
    region: Option<Region>,
    /// Smoothed boundary offset per box cell and channel (NaN where unset).
    offset: Vec<[f32; 3]>,
    /// Previous correction f - s per box cell and channel.
    correction: Vec<[f32; 3]>,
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
            {
                return Err(Error::Invalid {
                    what: "boundary smoothing",
                    value: format!("{s:?}"),
                    expected: "previous_weight in [0, 1) and max_deviation >= 0".into(),
                });
            }
        }
        Ok(PoissonBlender {
            opts,
            smoothing,
            region: None,
            offset: Vec::new(),
            correction: Vec::new(),
        })
    }

    /// Forgets the previous frame (e.g. at a cut).
    pub fn reset(&mut self) {
        self.offset.clear();
        self.correction.clear();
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
        let org = (i64::from(origin.0), i64::from(origin.1));
        let key = (frame.width(), frame.height(), org.0, org.1, mask_hash(mask));
        if self.region.as_ref().map_or(true, |r| r.key != key) {
            self.region = Region::new(frame.dimensions(), org, mask);
            self.reset();
        }
        let Some(region) = self.region.as_ref() else {
            return Ok(BlendStats::default());
        };
        if region.pixels == frame.width() as usize * frame.height() as usize {
            return Err(Error::Invalid {
                what: "Poisson region",
                value: "the whole frame".into(),
                expected: "a region with at least one frame pixel outside it (the boundary)".into(),
            });
        }
        let l = &region.hier.levels[0];
        let (nx, ny) = (l.nx, l.ny);
        let n = l.len();
        let (fw, fh) = (frame.width() as i64, frame.height() as i64);
        let (sw, sh) = (i64::from(source.width()), i64::from(source.height()));
        let (bx, by) = (region.bx as i64, region.by as i64);
        let src = |x: i64, y: i64| -> Option<[u8; 3]> {
            let (sx, sy) = (x - org.0, y - org.1);
            (sx >= 0 && sy >= 0 && sx < sw && sy < sh)
                .then(|| source.get_pixel(sx as u32, sy as u32).0)
        };
        let target = |x: i64, y: i64| frame.get_pixel(x as u32, y as u32).0;

        // Dirichlet values, with the temporal smoothing of the offset.
        let mut dirichlet = vec![[0f32; 3]; n];
        let mut boundary: Vec<(usize, i64, i64)> = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let c = l.at(i, j);
                if l.active[c] != 0.0 {
                    continue;
                }
                let (x, y) = (bx + i as i64, by + j as i64);
                let touches = [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)]
                    .iter()
                    .any(|&(dx, dy)| {
                        let (ii, jj) = (i as i64 + dx, j as i64 + dy);
                        ii >= 0
                            && jj >= 0
                            && (ii as usize) < nx
                            && (jj as usize) < ny
                            && l.active[l.at(ii as usize, jj as usize)] != 0.0
                    });
                if !touches {
                    continue;
                }
                boundary.push((c, x, y));
                let t = target(x, y);
                dirichlet[c] = [f32::from(t[0]), f32::from(t[1]), f32::from(t[2])];
            }
        }
        if let Some(sm) = self.smoothing {
            if self.offset.len() != n {
                self.offset = vec![[f32::NAN; 3]; n];
            }
            for &(c, x, y) in &boundary {
                let Some(s) = src(x, y) else { continue };
                for ch in 0..3 {
                    let g = dirichlet[c][ch] - f32::from(s[ch]);
                    let prev = self.offset[c][ch];
                    let mut sm_g = if prev.is_nan() {
                        g
                    } else {
                        sm.previous_weight * prev + (1.0 - sm.previous_weight) * g
                    };
                    sm_g = sm_g.clamp(g - sm.max_deviation, g + sm.max_deviation);
                    self.offset[c][ch] = sm_g;
                    dirichlet[c][ch] = f32::from(s[ch]) + sm_g;
                }
            }
        }
        // Mean boundary offset for the cold start.
        let mut mean = [0f64; 3];
        let mut count = 0usize;
        for &(c, x, y) in &boundary {
            if let Some(s) = src(x, y) {
                for ch in 0..3 {
                    mean[ch] += f64::from(dirichlet[c][ch]) - f64::from(s[ch]);
                }
                count += 1;
            }
        }
        if count > 0 {
            mean.iter_mut().for_each(|m| *m /= count as f64);
        }
        let warm = self.correction.len() == n;
        let mixed = self.opts.mixed_gradients;
        let mut problems: Vec<ChannelProblem> = (0..3)
            .map(|_| ChannelProblem {
                b: vec![0.0; n],
                x0: vec![0.0; n],
            })
            .collect();
        for j in 0..ny {
            for i in 0..nx {
                let c = l.at(i, j);
                if l.active[c] == 0.0 {
                    continue;
                }
                let (x, y) = (bx + i as i64, by + j as i64);
                let sp = src(x, y).expect("region pixels lie under the mask, inside the source");
                let tp = target(x, y);
                let mut b = [0f32; 3];
                for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (qx, qy) = (x + dx, y + dy);
                    if qx < 0 || qy < 0 || qx >= fw || qy >= fh {
                        continue;
                    }
                    let qc = l.at((qx - bx) as usize, (qy - by) as usize);
                    let tq = target(qx, qy);
                    let sq = src(qx, qy);
                    for ch in 0..3 {
                        let dt = f32::from(tp[ch]) - f32::from(tq[ch]);
                        let v = match sq {
                            Some(sq) => {
                                let ds = f32::from(sp[ch]) - f32::from(sq[ch]);
                                if mixed && dt.abs() > ds.abs() {
                                    dt
                                } else {
                                    ds
                                }
                            }
                            None => dt,
                        };
                        b[ch] += v;
                        if l.active[qc] == 0.0 {
                            b[ch] += dirichlet[qc][ch];
                        }
                    }
                }
                for ch in 0..3 {
                    problems[ch].b[c] = b[ch];
                    let start = if warm {
                        self.correction[c][ch]
                    } else {
                        mean[ch] as f32
                    };
                    problems[ch].x0[c] = f32::from(sp[ch]) + start;
                }
            }
        }
        let (tol, max_it) = (self.opts.tolerance, self.opts.max_iterations);
        let hier = &region.hier;
        let solved: Vec<(Vec<f32>, usize, f64)> = {
            use rayon::prelude::*;
            problems
                .par_iter()
                .map(|p| pcg(hier, p, tol, max_it))
                .collect()
        };
        let mut stats = BlendStats {
            pixels: region.pixels,
            ..BlendStats::default()
        };
        for (ch, (_, it, rel)) in solved.iter().enumerate() {
            stats.iterations[ch] = *it;
            stats.residual[ch] = *rel;
            if *rel > tol {
                return Err(Error::Invalid {
                    what: "Poisson solve",
                    value: format!(
                        "relative residual {rel:.3e} after {it} iterations (channel {ch})"
                    ),
                    expected: format!("<= {tol:e}; raise max_iterations"),
                });
            }
        }
        if self.correction.len() != n {
            self.correction = vec![[0.0; 3]; n];
        }
        for j in 0..ny {
            for i in 0..nx {
                let c = l.at(i, j);
                if l.active[c] == 0.0 {
                    continue;
                }
                let (x, y) = (bx + i as i64, by + j as i64);
                let sp = src(x, y).expect("inside the source");
                let mut px = [0u8; 3];
                for ch in 0..3 {
                    let f = solved[ch].0[c];
                    self.correction[c][ch] = f - f32::from(sp[ch]);
                    px[ch] = f.round().clamp(0.0, 255.0) as u8;
                }
                frame.put_pixel(x as u32, y as u32, image::Rgb(px));
            }
        }
        Ok(stats)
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
