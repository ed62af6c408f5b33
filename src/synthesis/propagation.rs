//! Generalised PatchMatch over the whole lip database
//! (`SearchMode::Propagation`): an approximate search of eq. (3) whose cost
//! does not grow with the number of crops times the window, only with the
//! number of candidates tried per patch.
//!
//! State per patch: its best source so far (crop, dx, dy, SSD). Each frame
//! starts from
//! * the previous frame's field (a patch's source rarely changes between
//!   frames),
//! * `random` uniformly random (crop, offset) candidates per patch (the
//!   default, see below),
//! * optionally a band sweep (`sweep` random crops per band of 8 patch rows,
//!   every patch of the band at an offset lattice in each, cache friendly)
//!   and the per-tile coarse shortlist of `SearchMode::Shortlist`,
//!
//! and then runs a few iterations; each visits the patches row by row
//! (rows in parallel, rayon), alternating left-to-right and right-to-left,
//! and tries for every patch
//! * propagation: the neighbours' sources at the same displacement (a source
//!   that fits one patch often fits the one 3 px further, shifted by the step),
//! * a random search over offsets in the same crop, radius halving from R,
//! * crop jumps: the same displacement in the crops most similar to the
//!   current crop overall (a graph over the database built once per
//!   database, [`CropGraph`], kept by `LipCrops::similar_crops`),
//!   each refined over its 3x3 offset neighbourhood.
//!
//! Candidates are scored by the AVX2 108-value kernel
//! ([`super::kernel`]: u8 -> i16, `madd`, early exit after three rows):
//! 9.5 ns per distance against 15.7 ns portable (criterion
//! `kernel/patch108_x256_*`, one candidate per call). A variant with
//! 32-byte masked row loads and no scalar tail measured the same and was
//! dropped; reaching about 2 ns needs several candidates per call sharing
//! the query's loads and the horizontal sums.
//!
//! ## Standing
//! At the paper's scale the default (64 random candidates, 4 iterations,
//! 16 crop jumps) takes about 18 ms per frame under the mouth mask, its
//! matches 34-62 % above the exact search's SSD: the exact winners have no
//! spatial or crop-level structure for propagation to follow, which is
//! what the content index (`synthesis::index`) is for. The default preset
//! uses this search all the same: its output looks alike at half the
//! time. The figures are in `docs/measurements.md` ("Propagation search").
//!
//! Every candidate's SSD is exact (early-terminated row by row once it
//! exceeds the current best, which cannot change the winner), so the result
//! is never better than exact and each patch's SSD is the true SSD of its
//! source; ties follow [`PatchMatch::better_than`] among the candidates tried.

use rayon::prelude::*;

use super::crops::CropSet;
use super::patch::{gather, PatchGrid, PatchMatch, PATCH_SIZE};
use super::tiles::{shortlist_tile, tiles, Tile};

/// Patch rows per band of the initial sweep (8 rows: a 43-px-high band of a
/// crop, about 31 KB, stays in L2 while the band's patches use it).
const BAND_ROWS: usize = 8;

/// Tuning of the propagation search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PropagationParams {
    /// Propagation / random-search iterations per frame. Default: 4.
    pub iterations: usize,
    /// Crops per tile taken from the coarse shortlist at initialisation
    /// (each tried at the offset lattice). Default: 0 (measured: the
    /// ranking costs more than random candidates of the same benefit).
    pub shortlist: usize,
    /// Step of the offset lattice (shortlisted and swept crops). Default: 4.
    pub init_step: usize,
    /// Similar crops tried per patch and iteration (crop jumps, at most
    /// [`CROP_GRAPH_DEGREE`]). Default: 16.
    pub jumps: usize,
    /// Uniformly random (crop, offset) candidates tried per patch at
    /// initialisation. Default: 64.
    pub random: usize,
    /// Crops swept per band of patch rows at initialisation: each band draws
    /// its own random crops and tries every patch of the band at the offset
    /// lattice of step `init_step` in each (the crop's band stays in cache
    /// while all the band's patches use it). Default: 0.
    pub sweep: usize,
}

impl Default for PropagationParams {
    fn default() -> Self {
        PropagationParams {
            iterations: 4,
            shortlist: 0,
            init_step: 4,
            jumps: 16,
            random: 64,
            sweep: 0,
        }
    }
}

/// Per-patch search context.
struct Ctx<'a> {
    db: &'a CropSet,
    w: usize,
    h: usize,
    r: isize,
}

impl Ctx<'_> {
    /// Tries source (img, dx, dy) for the patch at (x, y) with query `q`,
    /// replacing `best` if better under the tie rule.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn try_candidate(
        &self,
        q: &[u8; 108],
        x: usize,
        y: usize,
        img: u32,
        dx: isize,
        dy: isize,
        best: &mut PatchMatch,
    ) {
        if dx.abs() > self.r || dy.abs() > self.r {
            return;
        }
        let (sx, sy) = (x as isize + dx, y as isize + dy);
        if sx < 0
            || sy < 0
            || sx as usize + PATCH_SIZE > self.w
            || sy as usize + PATCH_SIZE > self.h
        {
            return;
        }
        if img == best.image && dx as i8 == best.dx && dy as i8 == best.dy {
            return;
        }
        let crop = self.db.crop(img as usize);
        let start = (sy as usize * self.w + sx as usize) * 3;
        let s = super::kernel::patch_ssd_bounded(q, crop, start, self.w * 3, best.ssd);
        let cand = PatchMatch {
            image: img,
            dx: dx as i8,
            dy: dy as i8,
            ssd: s,
        };
        if cand.better_than(best) {
            *best = cand;
        }
    }
}

/// A small deterministic generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    #[inline(always)]
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in -r..=r.
    #[inline(always)]
    fn offset(&mut self, r: isize) -> isize {
        (self.next() % (2 * r as u64 + 1)) as isize - r
    }
}

/// The propagation search; `seed` is the previous frame's field (or none).
/// Patches with `skip[p]` get [`PatchMatch::NONE`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn propagation_search(
    db: &CropSet,
    graph: &CropGraph,
    input: &[u8],
    grid: &PatchGrid,
    radius: usize,
    skip: &[bool],
    seed: Option<&[PatchMatch]>,
    params: PropagationParams,
    out: &mut Vec<PatchMatch>,
) {
    let (w, h) = (db.width(), db.height());
    let nx = grid.xs.len();
    let ny = grid.ys.len();
    let ctx = Ctx {
        db,
        w,
        h,
        r: radius as isize,
    };
    // Initialisation: previous field, then per-tile coarse shortlists on a
    // sparse offset lattice.
    let tiles = tiles(grid);
    let lists: Vec<(Tile, Vec<u32>)> = if params.shortlist > 0 {
        let (cw, ch) = db.coarse_dims();
        let mut c = vec![0u8; cw * ch * 3];
        super::crops::coarse_means(input, w, cw, ch, &mut c);
        tiles
            .par_iter()
            .map(|&tile| {
                let mut list = Vec::new();
                super::kernel::run_fast(
                    #[inline(always)]
                    || shortlist_tile(db, &c, grid, tile, params.shortlist, &mut list),
                );
                (tile, list)
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut tile_of = vec![usize::MAX; grid.len()];
    for (t, (tile, _)) in lists.iter().enumerate() {
        for m in tile.m0..tile.m1 {
            for k in tile.k0..tile.k1 {
                tile_of[m * nx + k] = t;
            }
        }
    }
    let step = params.init_step.max(1) as isize;
    let r = radius as isize;
    out.clear();
    out.resize(grid.len(), PatchMatch::NONE);
    out.par_chunks_mut(nx).enumerate().for_each(|(m, row)| {
        super::kernel::run_fast(
            #[inline(always)]
            || {
                let mut q = [0u8; 108];
                for (k, best) in row.iter_mut().enumerate() {
                    let p = m * nx + k;
                    if skip[p] {
                        continue;
                    }
                    let (x, y) = (grid.xs[k], grid.ys[m]);
                    gather(input, w, x, y, &mut q);
                    if let Some(prev) = seed {
                        let s = prev[p];
                        if !s.is_none() && (s.image as usize) < db.len() {
                            ctx.try_candidate(&q, x, y, s.image, s.dx.into(), s.dy.into(), best);
                        }
                    }
                    if let Some((_, list)) = lists.get(tile_of[p]) {
                        // Lattice offsets centred on zero.
                        let lo = -(r / step) * step;
                        for &img in list {
                            let mut dy = lo;
                            while dy <= r {
                                let mut dx = lo;
                                while dx <= r {
                                    ctx.try_candidate(&q, x, y, img, dx, dy, best);
                                    dx += step;
                                }
                                dy += step;
                            }
                        }
                    }
                    let mut rng = Rng::new(p as u64 ^ 0x5EED);
                    for _ in 0..params.random {
                        let img = (rng.next() % db.len() as u64) as u32;
                        let (dx, dy) = (rng.offset(r), rng.offset(r));
                        ctx.try_candidate(&q, x, y, img, dx, dy, best);
                    }
                    if best.is_none() {
                        ctx.try_candidate(&q, x, y, 0, 0, 0, best);
                    }
                }
            },
        )
    });
    // Band sweep: random crops per band of patch rows, every patch of the
    // band at a lattice of offsets in each.
    if params.sweep > 0 {
        let band_rows = BAND_ROWS;
        let lo = -(r / step) * step;
        out.par_chunks_mut(nx * band_rows)
            .enumerate()
            .for_each(|(b, band)| {
                super::kernel::run_fast(
                    #[inline(always)]
                    || {
                        let m0 = b * band_rows;
                        let mut qs: Vec<(usize, usize, usize, [u8; 108])> = Vec::new();
                        for j in 0..band.len() {
                            let p = m0 * nx + j;
                            if skip[p] {
                                continue;
                            }
                            let (x, y) = (grid.xs[j % nx], grid.ys[m0 + j / nx]);
                            let mut q = [0u8; 108];
                            gather(input, w, x, y, &mut q);
                            qs.push((j, x, y, q));
                        }
                        if qs.is_empty() {
                            return;
                        }
                        let mut rng = Rng::new((b as u64) << 8 | 0xB5);
                        for _ in 0..params.sweep {
                            let img = (rng.next() % db.len() as u64) as u32;
                            for (j, x, y, q) in &qs {
                                let best = &mut band[*j];
                                let mut dy = lo;
                                while dy <= r {
                                    let mut dx = lo;
                                    while dx <= r {
                                        ctx.try_candidate(q, *x, *y, img, dx, dy, best);
                                        dx += step;
                                    }
                                    dy += step;
                                }
                            }
                        }
                    },
                )
            });
    }
    // Iterations: rows in parallel; within a row, sequential in the scan
    // direction so that a patch sees its predecessor's fresh result.
    let mut cur = out.clone();
    for it in 0..params.iterations {
        let forward = it % 2 == 0;
        let prev: &[PatchMatch] = &cur;
        out.par_chunks_mut(nx).enumerate().for_each(|(m, row)| {
            super::kernel::run_fast(
                #[inline(always)]
                || {
                    let mut q = [0u8; 108];
                    let mut rng = Rng::new(((it * ny + m) as u64) << 1 | 1);
                    let order: Box<dyn Iterator<Item = usize>> = if forward {
                        Box::new(0..nx)
                    } else {
                        Box::new((0..nx).rev())
                    };
                    for k in order {
                        let p = m * nx + k;
                        if skip[p] {
                            continue;
                        }
                        let (x, y) = (grid.xs[k], grid.ys[m]);
                        gather(input, w, x, y, &mut q);
                        let mut best = prev[p];
                        // Propagation from the four neighbours (the row's
                        // predecessor in this scan from this iteration).
                        let mut neigh = [PatchMatch::NONE; 4];
                        if k > 0 {
                            neigh[0] = if forward { row[k - 1] } else { prev[p - 1] };
                        }
                        if k + 1 < nx {
                            neigh[1] = if forward { prev[p + 1] } else { row[k + 1] };
                        }
                        if m > 0 {
                            neigh[2] = prev[p - nx];
                        }
                        if m + 1 < ny {
                            neigh[3] = prev[p + nx];
                        }
                        for n in neigh {
                            if !n.is_none() {
                                ctx.try_candidate(
                                    &q,
                                    x,
                                    y,
                                    n.image,
                                    n.dx.into(),
                                    n.dy.into(),
                                    &mut best,
                                );
                            }
                        }
                        // Random search over offsets in the current crop.
                        let mut rad = r;
                        while rad >= 1 {
                            let dx = isize::from(best.dx) + rng.offset(rad);
                            let dy = isize::from(best.dy) + rng.offset(rad);
                            ctx.try_candidate(&q, x, y, best.image, dx, dy, &mut best);
                            rad /= 2;
                        }
                        // Crop jumps through the similarity graph.
                        let cur_img = best.image as usize;
                        let (bdx, bdy) = (isize::from(best.dx), isize::from(best.dy));
                        for &j in graph.neighbours(cur_img).iter().take(params.jumps) {
                            for ddy in -1..=1 {
                                for ddx in -1..=1 {
                                    ctx.try_candidate(&q, x, y, j, bdx + ddx, bdy + ddy, &mut best);
                                }
                            }
                        }
                        row[k] = best;
                    }
                },
            )
        });
        cur.copy_from_slice(out);
    }
}

/// For every crop, the crops most similar to it overall: nearest by SSD of
/// 12x12-px mean images (4x4 coarse cells), ascending distance.
#[derive(Debug, Clone, Default)]
pub struct CropGraph {
    degree: usize,
    edges: Vec<u32>,
}

/// Neighbours kept per crop in the [`CropGraph`].
pub const CROP_GRAPH_DEGREE: usize = 16;

impl CropGraph {
    /// Builds the graph of `db` (all pairs of small mean images, in parallel).
    #[must_use]
    pub fn build(db: &CropSet) -> Self {
        let (cw, ch) = db.coarse_dims();
        const POOL: usize = 4;
        let (pw, ph) = (cw / POOL, ch / POOL);
        let dlen = pw * ph * 3;
        let desc: Vec<u8> = (0..db.len())
            .into_par_iter()
            .flat_map_iter(|i| {
                let c = db.coarse(i);
                let mut d = vec![0u8; dlen];
                for py in 0..ph {
                    for px in 0..pw {
                        for ch_ in 0..3 {
                            let mut s = 0u32;
                            for y in py * POOL..(py + 1) * POOL {
                                for x in px * POOL..(px + 1) * POOL {
                                    s += u32::from(c[(y * cw + x) * 3 + ch_]);
                                }
                            }
                            d[(py * pw + px) * 3 + ch_] = (s / (POOL * POOL) as u32) as u8;
                        }
                    }
                }
                d
            })
            .collect();
        let n = db.len();
        let degree = CROP_GRAPH_DEGREE.min(n.saturating_sub(1));
        let edges: Vec<u32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let a = &desc[i * dlen..(i + 1) * dlen];
                // A plain loop: an iterator's `collect` is not inlined into
                // the AVX2 build, and ran at a quarter of the speed.
                let mut d: Vec<(u32, u32)> = Vec::with_capacity(n);
                super::kernel::run_fast(
                    #[inline(always)]
                    || {
                        for j in (0..n).filter(|&j| j != i) {
                            let b = &desc[j * dlen..(j + 1) * dlen];
                            d.push((super::kernel::sq_diff_sum(a, b), j as u32));
                        }
                    },
                );
                if degree < d.len() {
                    d.select_nth_unstable(degree);
                    d.truncate(degree);
                }
                d.sort_unstable();
                d.into_iter().map(|(_, j)| j)
            })
            .collect();
        CropGraph { degree, edges }
    }

    /// The neighbours of crop `i`, most similar first.
    #[must_use]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.edges[i * self.degree..(i + 1) * self.degree]
    }
}
