//! The patch search of eq. (3): for every 6x6 patch of the input crop, the
//! database crop and the offset within +-R px whose patch has the least RGB
//! sum of squared differences.
//!
//! Three ways to compute it, all returning [`PatchMatch`]es with the same tie
//! rule (least SSD, then lowest crop index, then lowest dy, then lowest dx):
//!
//! * [`brute_force`]: the obvious triple loop, one 108-value distance per
//!   candidate. The oracle for the others; about 3.3e9 distances per frame at
//!   the paper's scale, so only for tests and for a subset in the benches.
//! * tile search over all crops (`SearchMode::Exact`): the same minimum,
//!   computed per tile of patches and per (crop, offset): the per-pixel
//!   squared differences of the tile's footprint are computed once and summed
//!   into every patch of the tile, so a pixel shared by four overlapping
//!   patches is differenced once instead of four times, and the footprint of
//!   the input and the crop's window stay in L1. Exact, but still
//!   proportional to crops x offsets.
//! * tile search over a shortlist (`SearchMode::Shortlist`): per tile,
//!   only the `k` crops whose coarse (3x3-mean) image is closest to the
//!   input's over the tile at zero offset, plus the crops the previous frame
//!   used there, are searched, exactly, over the full window. Approximate: the
//!   error is measured as the mean-SSD gap to the exact search.
//!
//! Tiles are independent, so they run in parallel (rayon).

use rayon::prelude::*;

use super::crops::{CropSet, COARSE_CELL};
use super::patch::{patch_ssd, PatchGrid, PatchMatch, PATCH_SIZE};
use super::tiles::{shortlist_tile, tiles, Tile, TILE_PATCHES};

/// Whether offset (dx, dy) keeps the patch at (x, y) inside a W x H crop.
#[inline]
fn inside(x: usize, y: usize, dx: isize, dy: isize, w: usize, h: usize) -> bool {
    let (sx, sy) = (x as isize + dx, y as isize + dy);
    sx >= 0 && sy >= 0 && sx as usize + PATCH_SIZE <= w && sy as usize + PATCH_SIZE <= h
}

/// The exact matches of eq. (3) by the obvious loop: every crop, every
/// offset within +-`radius`, in the order (crop, dy, dx), a candidate
/// replacing the best only when strictly better. Patches with
/// `skip[p] == true` get [`PatchMatch::NONE`].
///
/// `input` is interleaved RGB of the database's crop size.
#[must_use]
pub fn brute_force(
    db: &CropSet,
    input: &[u8],
    grid: &PatchGrid,
    radius: usize,
    skip: &[bool],
) -> Vec<PatchMatch> {
    let (w, h) = (db.width(), db.height());
    let r = radius as isize;
    (0..grid.len())
        .into_par_iter()
        .map(|p| {
            if skip[p] {
                return PatchMatch::NONE;
            }
            let (x, y) = grid.corner(p);
            let mut best = PatchMatch::NONE;
            for i in 0..db.len() {
                let crop = db.crop(i);
                for dy in -r..=r {
                    for dx in -r..=r {
                        if !inside(x, y, dx, dy, w, h) {
                            continue;
                        }
                        let ssd = patch_ssd(input, crop, w, x, y, dx, dy);
                        if ssd < best.ssd {
                            best = PatchMatch {
                                image: i as u32,
                                dx: dx as i8,
                                dy: dy as i8,
                                ssd,
                            };
                        }
                    }
                }
            }
            best
        })
        .collect()
}

/// Reusable per-thread buffers of the tile search.
#[derive(Default)]
struct TileScratch {
    /// Per-byte squared differences summed over the 3 rows of a cell band.
    band: Vec<u32>,
    /// 3x3-cell SSDs over the tile's footprint.
    cells: Vec<u32>,
}

/// Searches `images` (ascending) over all offsets within +-`radius` for the
/// patches of `tile`, updating `best` (indexed like the grid) where strictly
/// better, so that the tie rule matches [`brute_force`].
///
/// Per (crop, offset) the footprint is cut into 3x3 cells aligned with the
/// tile's first patch; the squared differences are summed down each 3-row
/// band (contiguous, vectorised), then across each 9-byte cell, and a patch
/// on the 3-px lattice is the sum of its 2x2 cells. The few patches off the
/// lattice (the last column or row when W - 6 or H - 6 is not a multiple of
/// 3) are computed directly.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn search_tile(
    db: &CropSet,
    input: &[u8],
    grid: &PatchGrid,
    tile: Tile,
    images: &[u32],
    radius: usize,
    skip: &[bool],
    best: &mut [PatchMatch],
    scratch: &mut TileScratch,
) {
    let (w, h) = (db.width(), db.height());
    let nx = grid.xs.len();
    let any_active = (tile.m0..tile.m1).any(|m| (tile.k0..tile.k1).any(|k| !skip[m * nx + k]));
    if !any_active {
        return;
    }
    let cell = COARSE_CELL;
    let fx0 = grid.xs[tile.k0];
    let fy0 = grid.ys[tile.m0];
    let on_lattice_x = |k: usize| (grid.xs[k] - fx0) % cell == 0;
    let on_lattice_y = |m: usize| (grid.ys[m] - fy0) % cell == 0;
    // Cells covering the lattice patches of the tile.
    let ncx = (tile.k0..tile.k1)
        .filter(|&k| on_lattice_x(k))
        .map(|k| (grid.xs[k] - fx0) / cell + 2)
        .max()
        .unwrap_or(0);
    let ncy = (tile.m0..tile.m1)
        .filter(|&m| on_lattice_y(m))
        .map(|m| (grid.ys[m] - fy0) / cell + 2)
        .max()
        .unwrap_or(0);
    // The tile's searched patches: (index, x, y, cell index or NONE).
    let patches: Vec<(usize, usize, usize, usize)> = (tile.m0..tile.m1)
        .flat_map(|m| (tile.k0..tile.k1).map(move |k| (m, k)))
        .filter(|&(m, k)| !skip[m * nx + k])
        .map(|(m, k)| {
            let (px, py) = (grid.xs[k], grid.ys[m]);
            let ci = if on_lattice_x(k) && on_lattice_y(m) {
                ((py - fy0) / cell) * ncx + (px - fx0) / cell
            } else {
                usize::MAX
            };
            (m * nx + k, px, py, ci)
        })
        .collect();
    let row_bytes = ncx * cell * 3;
    scratch.band.resize(row_bytes, 0);
    scratch.cells.resize(ncx * ncy, 0);
    let r = radius as isize;
    for &img in images {
        let crop = db.crop(img as usize);
        for dy in -r..=r {
            for dx in -r..=r {
                // Valid input pixels: displaced position inside the crop.
                let x0 = fx0.max((-dx).max(0) as usize);
                let x1 = (fx0 + ncx * cell).min((w as isize - dx.max(0)) as usize);
                let y0 = fy0.max((-dy).max(0) as usize);
                let y1 = (fy0 + ncy * cell).min((h as isize - dy.max(0)) as usize);
                if x0 < x1 && y0 < y1 {
                    let j0 = (x0 - fx0) * 3;
                    let j1 = (x1 - fx0) * 3;
                    for cy in 0..ncy {
                        let band = &mut scratch.band[..row_bytes];
                        band.iter_mut().for_each(|v| *v = 0);
                        for y in fy0 + cy * cell..fy0 + (cy + 1) * cell {
                            if y < y0 || y >= y1 {
                                continue;
                            }
                            let ia = (y * w + fx0) * 3;
                            let ib = ((y as isize + dy) as usize * w) as isize * 3
                                + (fx0 as isize + dx) * 3;
                            let a = &input[ia + j0..ia + j1];
                            let b = &crop[(ib + j0 as isize) as usize..(ib + j1 as isize) as usize];
                            super::kernel::accumulate_portable(&mut band[j0..j1], a, b);
                        }
                        let cells = &mut scratch.cells[cy * ncx..(cy + 1) * ncx];
                        for (c, chunk) in cells.iter_mut().zip(band.chunks_exact(cell * 3)) {
                            *c = chunk.iter().sum();
                        }
                    }
                }
                let c = &scratch.cells;
                for &(p, px, py, ci) in &patches {
                    if !inside(px, py, dx, dy, w, h) {
                        continue;
                    }
                    let s = if ci != usize::MAX {
                        c[ci] + c[ci + 1] + c[ci + ncx] + c[ci + ncx + 1]
                    } else {
                        patch_ssd(input, crop, w, px, py, dx, dy)
                    };
                    if s < best[p].ssd {
                        best[p] = PatchMatch {
                            image: img,
                            dx: dx as i8,
                            dy: dy as i8,
                            ssd: s,
                        };
                    }
                }
            }
        }
    }
}

/// The tile search (exact over all crops, or over per-tile shortlists).
/// `seed` holds extra crops per patch (e.g. the previous frame's matches)
/// that join their tile's shortlist. With a shortlist of `k`, a second pass
/// searches, per tile, up to `k` further crops: those that won most often in
/// the tile and its eight neighbours in the first pass (spatial propagation:
/// a crop that fits one region often fits the next).
#[allow(clippy::too_many_arguments)]
pub(crate) fn tile_search(
    db: &CropSet,
    input: &[u8],
    grid: &PatchGrid,
    radius: usize,
    skip: &[bool],
    shortlist: Option<usize>,
    seed: Option<&[PatchMatch]>,
    out: &mut Vec<PatchMatch>,
) {
    let nx = grid.xs.len();
    let tiles = tiles(grid);
    let tiles_x = nx.div_ceil(TILE_PATCHES);
    // First-pass lists.
    let lists: Vec<Vec<u32>> = match shortlist {
        Some(k) => {
            let (cw, ch) = db.coarse_dims();
            let mut c = vec![0u8; cw * ch * 3];
            super::crops::coarse_means(input, db.width(), cw, ch, &mut c);
            tiles
                .par_iter()
                .map(|&tile| {
                    let mut list = Vec::new();
                    super::kernel::run_fast(
                        #[inline(always)]
                        || shortlist_tile(db, &c, grid, tile, k, &mut list),
                    );
                    if let Some(seed) = seed {
                        for m in tile.m0..tile.m1 {
                            for kk in tile.k0..tile.k1 {
                                let s = seed[m * nx + kk];
                                if !s.is_none() && (s.image as usize) < db.len() {
                                    list.push(s.image);
                                }
                            }
                        }
                    }
                    list.sort_unstable();
                    list.dedup();
                    list
                })
                .collect()
        }
        None => vec![(0..db.len() as u32).collect(); tiles.len()],
    };
    out.clear();
    out.resize(grid.len(), PatchMatch::NONE);
    run_pass(db, input, grid, radius, skip, &tiles, &lists, out);
    let Some(k) = shortlist else { return };
    let passes = PROPAGATION_PASSES;
    let mut lists = lists;
    for _ in 0..passes {
        // Next pass: the neighbourhood's most frequent winners not yet searched.
        let second: Vec<Vec<u32>> = tiles
            .par_iter()
            .enumerate()
            .map(|(t, _)| {
                let (tx, ty) = ((t % tiles_x) as isize, (t / tiles_x) as isize);
                let mut counts: Vec<(u32, u32)> = Vec::new();
                for ny_ in ty - 1..=ty + 1 {
                    for nx_ in tx - 1..=tx + 1 {
                        if nx_ < 0
                            || ny_ < 0
                            || nx_ as usize >= tiles_x
                            || ny_ as usize * tiles_x >= tiles.len()
                        {
                            continue;
                        }
                        let nt = tiles[ny_ as usize * tiles_x + nx_ as usize];
                        for m in nt.m0..nt.m1 {
                            for kk in nt.k0..nt.k1 {
                                let w = out[m * nx + kk];
                                if !w.is_none() {
                                    counts.push((w.image, 0));
                                }
                            }
                        }
                    }
                }
                counts.sort_unstable();
                let mut freq: Vec<(u32, u32)> = Vec::new();
                for (img, _) in counts {
                    match freq.last_mut() {
                        Some((i, n)) if *i == img => *n += 1,
                        _ => freq.push((img, 1)),
                    }
                }
                let searched = &lists[t];
                freq.retain(|(img, _)| searched.binary_search(img).is_err());
                freq.sort_unstable_by_key(|&(img, n)| (std::cmp::Reverse(n), img));
                let mut l: Vec<u32> = freq.iter().take(k).map(|&(img, _)| img).collect();
                l.sort_unstable();
                l
            })
            .collect();
        run_pass(db, input, grid, radius, skip, &tiles, &second, out);
        for (l, extra) in lists.iter_mut().zip(second) {
            l.extend(extra);
            l.sort_unstable();
        }
    }
}

/// Propagation passes after the first shortlist pass. Measured at the
/// paper's scale (3 held-out frames, k = 4): mean SSD 94 % above exact with
/// one pass, 81 % with two, 73 % with three, each pass costing about as much
/// as the first; one is kept.
pub(crate) const PROPAGATION_PASSES: usize = 1;

/// Searches each tile's list, improving `out` in place.
#[allow(clippy::too_many_arguments)]
fn run_pass(
    db: &CropSet,
    input: &[u8],
    grid: &PatchGrid,
    radius: usize,
    skip: &[bool],
    tiles: &[Tile],
    lists: &[Vec<u32>],
    out: &mut [PatchMatch],
) {
    let nx = grid.xs.len();
    let prev: &[PatchMatch] = out;
    let results: Vec<Vec<PatchMatch>> = tiles
        .par_iter()
        .zip(lists)
        .map_init(TileScratch::default, |scratch, (&tile, list)| {
            let mut best = prev.to_vec();
            if !list.is_empty() {
                super::kernel::run_fast(
                    #[inline(always)]
                    || {
                        search_tile(
                            db, input, grid, tile, list, radius, skip, &mut best, scratch,
                        )
                    },
                );
            }
            let mut local = Vec::with_capacity((tile.k1 - tile.k0) * (tile.m1 - tile.m0));
            for m in tile.m0..tile.m1 {
                for k in tile.k0..tile.k1 {
                    local.push(best[m * nx + k]);
                }
            }
            local
        })
        .collect();
    for (tile, local) in tiles.iter().zip(results) {
        let mut it = local.into_iter();
        for m in tile.m0..tile.m1 {
            for k in tile.k0..tile.k1 {
                out[m * nx + k] = it.next().expect("one match per tile patch");
            }
        }
    }
}
