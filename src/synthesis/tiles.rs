//! Tiles of patches, the unit of the tile searches, and the coarse
//! shortlist of crops per tile that the approximate searches start from.

use super::crops::{CropSet, COARSE_CELL};
use super::patch::{PatchGrid, PATCH_SIZE};

/// Patches per tile side (tiles of 8x8 patches: 27x27 px footprints).
pub(crate) const TILE_PATCHES: usize = 8;

/// A rectangle of patches: columns `k0..k1`, rows `m0..m1` of the grid.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tile {
    pub(crate) k0: usize,
    pub(crate) k1: usize,
    pub(crate) m0: usize,
    pub(crate) m1: usize,
}

/// The tiles of `grid`, row by row.
pub(crate) fn tiles(grid: &PatchGrid) -> Vec<Tile> {
    let mut v = Vec::new();
    for m0 in (0..grid.ys.len()).step_by(TILE_PATCHES) {
        for k0 in (0..grid.xs.len()).step_by(TILE_PATCHES) {
            v.push(Tile {
                k0,
                k1: (k0 + TILE_PATCHES).min(grid.xs.len()),
                m0,
                m1: (m0 + TILE_PATCHES).min(grid.ys.len()),
            });
        }
    }
    v
}

/// Ranks crops for a tile by the SSD of their coarse images against the
/// input's coarse image over the tile's cells, at zero offset; returns the
/// `k` best (ascending index order).
#[inline(always)]
pub(crate) fn shortlist_tile(
    db: &CropSet,
    input_coarse: &[u8],
    grid: &PatchGrid,
    tile: Tile,
    k: usize,
    out: &mut Vec<u32>,
) {
    let (cw, ch) = db.coarse_dims();
    let cx0 = grid.xs[tile.k0] / COARSE_CELL;
    let cx1 = ((grid.xs[tile.k1 - 1] + PATCH_SIZE) / COARSE_CELL).min(cw);
    let cy0 = grid.ys[tile.m0] / COARSE_CELL;
    let cy1 = ((grid.ys[tile.m1 - 1] + PATCH_SIZE) / COARSE_CELL).min(ch);
    let mut scored: Vec<(u32, u32)> = Vec::with_capacity(db.len());
    for i in 0..db.len() {
        let c = db.coarse(i);
        let mut s = 0u32;
        for cy in cy0..cy1 {
            let a = &input_coarse[(cy * cw + cx0) * 3..(cy * cw + cx1) * 3];
            let b = &c[(cy * cw + cx0) * 3..(cy * cw + cx1) * 3];
            s += super::kernel::sq_diff_sum(a, b);
        }
        scored.push((s, i as u32));
    }
    let k = k.min(scored.len());
    if k < scored.len() {
        scored.select_nth_unstable(k);
    }
    out.clear();
    out.extend(scored[..k].iter().map(|&(_, i)| i));
}
