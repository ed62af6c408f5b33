//! The solve: preconditioned conjugate gradients on the fine grid, and what
//! a solve keeps from one blend to the next.
//!
//! The three channels are solved together, each with its own CG scalars: a
//! channel that has converged is frozen and the passes skip it. Convergence
//! is checked on the true residual, recomputed in f64 from the iterate.
//!
//! The work vectors are kept between blends: their fresh allocation cost
//! more in page faults than the first iterations. What depends only on the
//! domain (the hierarchy, its bands and spans, the boundary cells) is kept
//! too ([`Region`]) and reused while the domain repeats: the same box size,
//! the same sides on the frame's edge and the same cells, wherever the box
//! lies in the frame, as for a mouth ellipse followed through a video
//! (checked by comparing the fine grid's cells, a few microseconds).

#![allow(clippy::needless_range_loop)]
// per-channel loops over the three CG scalars
// One `unsafe` call: the AVX2 build of the conjugate gradients, after checking the
// processor has AVX2 (measured: about twice the baseline's speed).
#![allow(unsafe_code)]

use super::grid::{Grid, PerChannel, Sides, CH};
use super::multigrid::{Multigrid, VWork};

/// The vectors of a solve, channel-interleaved in the fine grid's storage.
#[derive(Debug, Clone, Default)]
pub(super) struct SolveWork {
    /// Right-hand side of the correction's system.
    pub(super) b: Vec<f32>,
    /// The correction h = f - s.
    pub(super) h: Vec<f32>,
    pub(super) r: Vec<f32>,
    pub(super) z: Vec<f32>,
    pub(super) d: Vec<f32>,
    /// The previous search direction (d and d_old swap every iteration).
    pub(super) d_old: Vec<f32>,
    pub(super) q: Vec<f32>,
    pub(super) v: VWork,
    /// The frame and the source per channel on the box (operator layout),
    /// and which box cells lie inside the source: kept only for their
    /// allocations.
    pub(super) frame_t: [Vec<f32>; 3],
    pub(super) source_s: [Vec<f32>; 3],
    pub(super) in_src: Vec<bool>,
    /// See [`VWork::cleared`].
    pub(super) cleared: (usize, Vec<(usize, usize)>),
    /// The last region's hierarchy, reused while the domain repeats.
    pub(super) region: Option<Region>,
    /// The domain of the fine grid being set up (operator layout), kept for
    /// its allocation.
    pub(super) act: Vec<f32>,
    /// How many times a hierarchy was built (not reused).
    pub(super) builds: usize,
}

/// What depends only on the region's domain (its cells in the box, the box
/// size and which sides are the frame's edge), not on the images or where
/// the box lies in the frame: the multigrid hierarchy and the boundary.
/// Kept between blends, so a region that only moves (a mouth followed
/// through a video) skips its setup.
#[derive(Debug, Clone)]
pub(super) struct Region {
    pub(super) mg: Multigrid,
    /// Fine-grid cells off the domain next to it (operator indices).
    pub(super) ring: Vec<usize>,
}

impl Region {
    /// The hierarchy of the fine grid whose domain is `act` (1 on it, 0
    /// elsewhere, operator layout of an `nx x ny` grid).
    pub(super) fn new(nx: usize, ny: usize, act: &[f32], natural: Sides) -> Region {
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
    pub(super) fn matches(&self, nx: usize, ny: usize, act: &[f32], natural: Sides) -> bool {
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
pub(super) fn pcg(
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
