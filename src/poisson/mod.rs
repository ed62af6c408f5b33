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
//! ## Why this design
//! The unknown is the correction `h = f - s`. Without mixed gradients it is
//! harmonic in Omega, and the right-hand side is only the boundary offset
//! `t_q - s_q` summed into the pixels next to the boundary; mixed gradients
//! add their guidance difference. It is solved by conjugate gradients on
//! exactly the fine masked system, preconditioned by one geometric multigrid
//! V-cycle on the region's bounding box, until the true relative residual
//! `||b - A f|| / max(||b||, 1)` of the fine system, recomputed in f64 from
//! the final iterate, is below [`PoissonOptions::tolerance`] (default 1e-5):
//! 5 iterations from a cold start. A direct DST solve was not chosen because
//! it is exact only on rectangles, and the mouth region is an ellipse.
//!
//! The three channels run through one solve (each channel with its own CG
//! scalars), and the passes split their rows in fixed chunks over the rayon
//! pool with their sums added in a fixed order, so a blend gives the same
//! result bit for bit on one core or many. What a video repeats is kept
//! between blends: the work vectors (a [`PoissonBlender`]'s, and per thread
//! for [`blend_into`]), the hierarchy while the region's domain repeats
//! wherever it lies in the frame, and (by a [`PoissonBlender`]) the previous
//! frame's correction, the start where the two regions overlap.
//!
//! Blending frame by frame makes the region's colour follow the noise of its
//! boundary; a [`PoissonBlender`] can smooth the boundary offset over time
//! ([`BoundarySmoothing`]).
//!
//! ## Reading order
//! Each file uses only the ones before it:
//! 1. `grid`: one grid of the region's box: its storage, domain and spans;
//! 2. `passes`: the row passes over a grid (residual, Jacobi sweeps, the
//!    conjugate gradients' steps, restriction and prolongation), AVX2 when
//!    the processor has it;
//! 3. `multigrid`: the hierarchy and the V-cycle, the preconditioner;
//! 4. `solve`: the conjugate gradients and what a solve keeps between blends;
//! 5. `smoothing`: the boundary offset smoothed over time;
//! 6. `reference`: the dense solve the tests compare with;
//! 7. this file: the blend itself, from the mask to the frame's pixels.
//!
//! ## Speed
//! About 5 ms per 241x201 mouth ellipse on two cores, 5 iterations per
//! channel from a cold start; what paid and what did not, with the figures,
//! is in `docs/measurements.md` ("Poisson blend").

#![allow(clippy::needless_range_loop)] // index-heavy stencil code reads best with indices

mod grid;
mod multigrid;
mod passes;
mod reference;
mod smoothing;
mod solve;

use crate::error::{Error, Result};
use crate::raster::{GrayImage, RgbImage};

use grid::{zero_margins_of, zeroed, Grid, Sides, MASK_INSIDE};
use passes::row_dot;
use smoothing::smooth_offsets;
use solve::{pcg, Region, SolveWork};

pub use reference::dense_reference;
pub use smoothing::{BoundarySmoothing, MAX_ANGLE_BINS};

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
            smooth_offsets(
                &mut self.sectors,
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
}
