//! A content index over every patch of the lip database
//! (`SearchMode::Indexed`): the search of eq. (3) without visiting the
//! 2213 x 289 candidates of every patch.
//!
//! ## Design
//! * **Codes with an exact lower bound** (`index/codes.rs`). Each database patch
//!   (every pixel position of every crop, about 102M at the paper's scale)
//!   is reduced to its 27 2x2-block sums (3x3 blocks x RGB, halved: the
//!   coordinates of the patch in the orthonormal basis of block indicators
//!   / 2) and rotated onto the first [`CODE_DIMS`] principal axes of that
//!   block space (PCA on a sample of the database, a Jacobi
//!   eigen-decomposition). The basis is orthonormal, so the squared distance
//!   between two codes is at most the patches' SSD: a lower bound. Codes are
//!   stored as `i16` at [`CODE_SCALE`] units per coefficient; the bound
//!   allows for the rounding (one code unit per dimension) and a small
//!   relative margin for the f32 arithmetic, so it never exceeds the true
//!   SSD.
//! * **Position cells.** The search window of a patch is +-R px around its
//!   own position, so the index is bucketed by source position: cells of
//!   [`CELL`] x [`CELL`] positions, each holding the patches of every crop
//!   at those positions. A query's window overlaps a few cells; members
//!   outside the window are skipped by position.
//! * **A k-d tree per cell** over the codes (median splits on the dimension
//!   of largest spread, leaves of [`LEAF`] members). A query searches all its
//!   cells' trees together, best-bin-first: one priority queue ordered by the
//!   box lower bound (Arya-Mount incremental distance), each leaf's members
//!   bounded by their code distance and, if the bound is at most the current
//!   best SSD, re-ranked exactly with the 108-value kernel. The search stops
//!   when the smallest bound left exceeds the best SSD (**exact**: the
//!   result is the brute-force minimum, ties included) or after
//!   [`IndexParams::max_leaves`] leaves (approximate).
//! * **Cells are built on first use** ([`PatchIndex::lazy`], what
//!   `LipCrops::patch_index` makes): the filter searches only the cells
//!   around the mouth, so it pays for a fraction of the full index (210 of
//!   the 750 cells for the 200 frames of hdtf_rd_radio2). A caller with a
//!   core to spare can build them ahead ([`PatchIndex::prebuild_around`]:
//!   `apply` does while it tracks the clip's reference frames). A cell's
//!   codes come from its 2x2 box sums (computed once per crop, not once per
//!   patch), a row of 8 positions per vector, with the next crops' pixels
//!   prefetched; the rest of a cell's cost is the tree's median selections.
//! * The previous frame's match seeds each patch's best, so that pruning
//!   starts tight; a few propagation iterations can follow (the
//!   `Resynthesizer` runs them): the index finds
//!   good sources, and a neighbour's source shifted by the step is often
//!   better than what the leaf budget reached.
//!
//! In the approximate mode the leaves are collected first (their members
//! prefetched, the bound limit being the seed's during that phase), then
//! scanned; the `max_exact` members of least bound are re-ranked in
//! increasing bound order while the bound is at most the best SSD so far.
//! The code ranking is strong; what costs is finding the candidates. The
//! query is memory-bound (the first line of each leaf and the node descent
//! miss the cache).
//!
//! ## Speed
//! At the paper's scale (2213 crops, 102.4M patches, 2.19 GB of index) the
//! default budget (120 leaves, 40 re-ranks) finds matches within about 2 %
//! of the exact search's SSD in about 30 ms per frame under the mouth mask
//! on two idle cores; the exact mode is 7-9x faster than brute force. The
//! settings tried and the variants measured, with their figures, are in
//! `docs/measurements.md` ("Patch index").

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::OnceLock;

use rayon::prelude::*;

mod codes;

use super::crops::CropSet;
use super::patch::{gather, PatchGrid, PatchMatch, PATCH_SIZE};
use codes::{block_features, bound_limit, code_bound, pca_axes, project, quantise, Axes, Code};

pub use codes::{CODE_DIMS, CODE_SCALE};

/// Side of a position cell in px (at most 16: a member stores its position
/// in the cell in 4 + 4 bits).
pub const CELL: usize = 8;

/// Crops the index can hold (a member stores its crop in 24 bits).
pub const MAX_CROPS: usize = 1 << 24;

/// Members per k-d tree leaf (at most).
pub const LEAF: usize = 32;

/// Tuning of the indexed search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IndexParams {
    /// Leaves visited per patch at most; 0 means no limit (with
    /// `max_exact == 0`: the exact search). Default: 120 (48 is about 2x
    /// faster at 2.5x the SSD gap; see `docs/measurements.md`, "Patch
    /// index").
    pub max_leaves: usize,
    /// Exact distances per patch at most (candidates in increasing order
    /// of their lower bound); 0 means no limit. Default: 40 (with 120
    /// leaves, a smaller gap than 128 leaves and 24 re-ranks at less time;
    /// `docs/measurements.md`, "Patch index").
    pub max_exact: usize,
    /// Propagation iterations after the index search (neighbours' sources,
    /// random offsets, crop jumps: the propagation search's, run by the
    /// `Resynthesizer`). Default: 1.
    pub iterations: usize,
}

impl Default for IndexParams {
    fn default() -> Self {
        IndexParams {
            max_leaves: 120,
            max_exact: 40,
            iterations: 1,
        }
    }
}

/// One k-d tree node. Inner: children `left`/`right`, members of `left`
/// have `code[dim] <= split`, those of `right` `>= split`. Leaf
/// (`dim == LEAF_MARK`): members `left..right` of the cell.
#[derive(Debug, Clone, Copy)]
struct Node {
    left: u32,
    right: u32,
    split: i16,
    dim: u8,
}

const LEAF_MARK: u8 = u8::MAX;

/// One indexed patch: its code and `crop << 8 | ly << 4 | lx` (position
/// within the cell), together so that a leaf is one contiguous run.
#[derive(Debug, Clone, Copy)]
#[repr(C)]
struct Member {
    code: Code,
    id: u32,
}

/// One position cell: its tree and members (in leaf order).
#[derive(Debug, Default)]
struct Cell {
    nodes: Vec<Node>,
    members: Vec<Member>,
}

/// The content index of one [`CropSet`] (see the module docs).
#[derive(Debug)]
pub struct PatchIndex {
    width: usize,
    height: usize,
    count: usize,
    cells_x: usize,
    axes: Axes,
    /// Built on first use: the filter only searches the cells around the
    /// mouth, a fifth to a quarter of the crop, so a lazily built index
    /// costs that fraction of the time and memory of a full one.
    cells: Vec<OnceLock<Cell>>,
}

/// Box sums one cell's patches read: the cell's side plus the patch's
/// last block offset (4 px).
const CELL_BOX: usize = CELL + 2 * 2;

/// Crops ahead whose cell pixels are prefetched while one is coded: the
/// rows of one crop's cell lie in 13 cache lines 723 bytes apart, and
/// consecutive crops 145 KB apart, a pattern the hardware prefetcher does
/// not follow (the loads of the pixels were 40 % of a cell's build).
const CELL_PREFETCH: usize = 4;

/// Prefetches the pixels [`push_cell_codes`] reads of `img`.
#[inline(always)]
fn prefetch_cell(
    img: &[u8],
    width: usize,
    (xs, ys): (&std::ops::Range<usize>, &std::ops::Range<usize>),
) {
    let bytes = (xs.len() + PATCH_SIZE - 1) * 3;
    for y in ys.start..ys.end + PATCH_SIZE - 1 {
        let start = (y * width + xs.start) * 3;
        // Both lines when the row straddles a line boundary.
        super::kernel::prefetch_bytes(img[start..].as_ptr(), bytes);
        super::kernel::prefetch_bytes(img[start + bytes - 1..].as_ptr(), 1);
    }
}

/// Appends the members of one crop's patches at positions `xs` x `ys` (one
/// cell, row by row): the codes of [`project`]`(`[`block_features`]`)`,
/// computed from the cell's 2x2 box sums once and across a row of
/// positions at a time (one 8-lane vector per code dimension). The
/// arithmetic per patch is the same, in the same order, so the codes are
/// identical; the sums are made once per crop and cell instead of 27 per
/// patch.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // a position is a lane of every code dimension
fn push_cell_codes(
    axes: &Axes,
    img: &[u8],
    width: usize,
    (xs, ys): (std::ops::Range<usize>, std::ops::Range<usize>),
    crop: u32,
    members: &mut Vec<Member>,
) {
    const _: () = assert!(CELL == 8, "a row of a cell is one 8-lane vector");
    let stride = width * 3;
    // Halved 2x2 sums per channel, [c][y][x] relative to the cell's corner;
    // columns past the cell's last patch stay 0 and are never stored.
    let mut b = [[[0f32; CELL_BOX]; CELL_BOX]; 3];
    for yy in 0..ys.len() + 4 {
        let r0 = (ys.start + yy) * stride;
        for xx in 0..xs.len() + 4 {
            let o = r0 + (xs.start + xx) * 3;
            for (c, bc) in b.iter_mut().enumerate() {
                let s = u32::from(img[o + c])
                    + u32::from(img[o + c + 3])
                    + u32::from(img[o + c + stride])
                    + u32::from(img[o + c + stride + 3]);
                bc[yy][xx] = s as f32 * 0.5;
            }
        }
    }
    for ly in 0..ys.len() {
        let mut acc = [[0f32; CELL]; CODE_DIMS];
        for by in 0..3 {
            for bx in 0..3 {
                for c in 0..3 {
                    let a = &axes[(by * 3 + bx) * 3 + c];
                    let f = &b[c][ly + 2 * by][2 * bx..2 * bx + CELL];
                    for (acc_k, &a_k) in acc.iter_mut().zip(a) {
                        for (v, &fl) in acc_k.iter_mut().zip(f) {
                            *v += a_k * fl;
                        }
                    }
                }
            }
        }
        for lx in 0..xs.len() {
            let code = std::array::from_fn(|k| quantise(acc[k][lx]));
            members.push(Member {
                code,
                id: crop << 8 | (ly as u32) << 4 | lx as u32,
            });
        }
    }
}

/// Builds the k-d tree over `members`, reordering them into leaf order.
fn build_tree(members: &mut [Member]) -> Vec<Node> {
    let mut nodes = Vec::with_capacity(2 * members.len() / LEAF + 2);
    build_node(members, 0, &mut nodes);
    nodes
}

/// Appends the subtree over `members` (at `base..` of the cell) and returns
/// its node index. The members are partitioned in place (contiguous, so
/// the median selection streams through memory).
fn build_node(members: &mut [Member], base: usize, nodes: &mut Vec<Node>) -> u32 {
    let me = nodes.len() as u32;
    nodes.push(Node {
        left: base as u32,
        right: (base + members.len()) as u32,
        split: 0,
        dim: LEAF_MARK,
    });
    if members.len() <= LEAF {
        return me;
    }
    let mut lo = [i16::MAX; CODE_DIMS];
    let mut hi = [i16::MIN; CODE_DIMS];
    for m in members.iter() {
        for j in 0..CODE_DIMS {
            lo[j] = lo[j].min(m.code[j]);
            hi[j] = hi[j].max(m.code[j]);
        }
    }
    let dim = (0..CODE_DIMS)
        .max_by_key(|&j| (i32::from(hi[j]) - i32::from(lo[j]), Reverse(j)))
        .expect("dims");
    if hi[dim] == lo[dim] {
        return me; // all codes equal: one (large) leaf
    }
    let mid = members.len() / 2;
    members.select_nth_unstable_by_key(mid, |m| m.code[dim]);
    let split = members[mid].code[dim];
    let (l, r) = members.split_at_mut(mid);
    let left = build_node(l, base, nodes);
    let right = build_node(r, base + mid, nodes);
    nodes[me as usize] = Node {
        left,
        right,
        split,
        dim: dim as u8,
    };
    me
}

impl PatchIndex {
    /// Builds the index of `db` (in parallel over cells).
    ///
    /// # Panics
    /// If `db` has more than [`MAX_CROPS`] crops (`Resynthesizer::new`
    /// returns an error instead).
    #[must_use]
    pub fn build(db: &CropSet) -> Self {
        let index = Self::lazy(db);
        (0..index.cells.len()).into_par_iter().for_each(|ci| {
            let _ = index.cell(db, ci);
        });
        index
    }

    /// The index of `db` with its PCA basis computed and every cell left to
    /// be built on first use ([`PatchIndex::build`] builds them all).
    ///
    /// # Panics
    /// If `db` has more than [`MAX_CROPS`] crops.
    #[must_use]
    pub fn lazy(db: &CropSet) -> Self {
        assert!(db.len() <= MAX_CROPS, "at most {MAX_CROPS} crops");
        let (w, h) = (db.width(), db.height());
        let axes = pca_axes(db);
        let (px, py) = (w - PATCH_SIZE + 1, h - PATCH_SIZE + 1);
        let cells_x = px.div_ceil(CELL);
        let cells_y = py.div_ceil(CELL);
        PatchIndex {
            width: w,
            height: h,
            count: db.len(),
            cells_x,
            axes,
            cells: (0..cells_x * cells_y).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Cell `ci`, built now if it was not yet. `db` must be the database
    /// the index was made for.
    fn cell(&self, db: &CropSet, ci: usize) -> &Cell {
        self.cells[ci].get_or_init(|| {
            let (w, h) = (self.width, self.height);
            let (px, py) = (w - PATCH_SIZE + 1, h - PATCH_SIZE + 1);
            let (cx, cy) = (ci % self.cells_x, ci / self.cells_x);
            let xs = cx * CELL..((cx + 1) * CELL).min(px);
            let ys = cy * CELL..((cy + 1) * CELL).min(py);
            let per = xs.len() * ys.len();
            let mut members = Vec::with_capacity(per * db.len());
            super::kernel::run_fast(
                #[inline(always)]
                || {
                    for i in 0..db.len() {
                        if i + CELL_PREFETCH < db.len() {
                            prefetch_cell(db.crop(i + CELL_PREFETCH), w, (&xs, &ys));
                        }
                        push_cell_codes(
                            &self.axes,
                            db.crop(i),
                            w,
                            (xs.clone(), ys.clone()),
                            i as u32,
                            &mut members,
                        );
                    }
                },
            );
            let nodes = build_tree(&mut members);
            Cell { nodes, members }
        })
    }

    /// Builds the cells whose positions' centre lies in the ellipse of
    /// `centre` and `half_axes` (patch-centre coordinates of the crop, px),
    /// nearest the centre first, on the calling thread, until `stop` is set.
    /// Returns the cells built. `db` must be the database the index was
    /// made for.
    ///
    /// For a caller that knows where its searches will be and has a core to
    /// spare before they start: the filter builds the cells around the
    /// mouth while it tracks the clip's reference frames.
    pub fn prebuild_around(
        &self,
        db: &CropSet,
        centre: (f32, f32),
        half_axes: (f32, f32),
        stop: &std::sync::atomic::AtomicBool,
    ) -> usize {
        let half = (PATCH_SIZE as f32 - 1.0) / 2.0;
        let mut order: Vec<(f32, usize)> = (0..self.cells.len())
            .filter_map(|ci| {
                let (cx, cy) = (ci % self.cells_x, ci / self.cells_x);
                let u = ((cx * CELL) as f32 + (CELL as f32 - 1.0) / 2.0 + half - centre.0)
                    / half_axes.0.max(1.0);
                let v = ((cy * CELL) as f32 + (CELL as f32 - 1.0) / 2.0 + half - centre.1)
                    / half_axes.1.max(1.0);
                let d = u * u + v * v;
                (d <= 1.0).then_some((d, ci))
            })
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut built = 0;
        for (_, ci) in order {
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                break;
            }
            if self.cells[ci].get().is_none() {
                let _ = self.cell(db, ci);
                built += 1;
            }
        }
        built
    }

    /// Cells built so far.
    #[must_use]
    pub fn built_cells(&self) -> usize {
        self.cells.iter().filter(|c| c.get().is_some()).count()
    }

    /// Bytes held (members and nodes of the cells built so far).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.cells
            .iter()
            .filter_map(OnceLock::get)
            .map(|c| {
                c.members.len() * std::mem::size_of::<Member>()
                    + c.nodes.len() * std::mem::size_of::<Node>()
            })
            .sum()
    }

    /// Number of indexed patches (every position of every crop, in the
    /// cells built so far).
    #[must_use]
    pub fn patches(&self) -> usize {
        self.cells
            .iter()
            .filter_map(OnceLock::get)
            .map(|c| c.members.len())
            .sum()
    }

    /// Whether the index was built for a database of this shape.
    #[must_use]
    pub fn fits(&self, db: &CropSet) -> bool {
        (self.width, self.height, self.count) == (db.width(), db.height(), db.len())
    }

    /// The code of the patch at (x, y) of `img` (interleaved RGB).
    fn code_of(&self, img: &[u8], x: usize, y: usize) -> Code {
        project(
            &self.axes,
            &block_features(img, (y * self.width + x) * 3, self.width * 3),
        )
    }
}

/// A pending subtree: its bound, cell, node and per-dimension offsets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Pending {
    bound: u32,
    cell: u32,
    node: u32,
    offs: u32,
}

/// `Pending::offs` of a member (not a subtree).
const MEMBER: u32 = u32::MAX;

/// Leaves visited by the indexed search (with the `internals` feature).
#[cfg(feature = "internals")]
#[doc(hidden)]
pub static STATS_LEAVES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// Exact SSDs computed by the indexed search (with `internals`).
#[cfg(feature = "internals")]
#[doc(hidden)]
pub static STATS_EXACT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// Queries of the indexed search (with `internals`).
#[cfg(feature = "internals")]
#[doc(hidden)]
pub static STATS_Q: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Per-thread buffers of the query.
#[derive(Default)]
struct QueryScratch {
    heap: BinaryHeap<Reverse<Pending>>,
    offs: Vec<[u16; CODE_DIMS]>,
    /// Approximate mode: the candidates of least bound so far (max-heap).
    top: BinaryHeap<Pending>,
    /// Approximate mode: the leaves to scan (cell, member range).
    leaves: Vec<(u32, u32, u32)>,
}

/// Asks for the cache lines of `members` ahead of their use.
#[inline(always)]
fn prefetch(members: &[Member]) {
    super::kernel::prefetch_bytes(
        members.as_ptr().cast::<u8>(),
        std::mem::size_of_val(members),
    );
}

/// Bounds the members `lo..hi` of `cell` (origin `o`) inside the window
/// `(x0, x1, y0, y1)` against code `qc` and hands those at most `limit` to
/// `keep`, which returns the limit from then on (it may tighten it: a full
/// candidate list only takes bounds up to its worst).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn scan_leaf(
    cell: &Cell,
    lo: u32,
    hi: u32,
    o: (usize, usize),
    win: (usize, usize, usize, usize),
    qc: &Code,
    mut limit: u64,
    ci: u32,
    mut keep: impl FnMut(Pending) -> u64,
) {
    for (m, mem) in cell.members[lo as usize..hi as usize].iter().enumerate() {
        let b = code_bound(qc, &mem.code);
        if u64::from(b) > limit {
            continue;
        }
        let sx = o.0 + (mem.id & 15) as usize;
        let sy = o.1 + ((mem.id >> 4) & 15) as usize;
        if sx < win.0 || sx > win.1 || sy < win.2 || sy > win.3 {
            continue;
        }
        limit = keep(Pending {
            bound: b,
            cell: ci,
            node: lo + m as u32,
            offs: MEMBER,
        });
    }
}

/// Re-ranks member candidate `c` exactly against the patch at (x, y).
#[inline(always)]
fn evaluate(
    db: &CropSet,
    index: &PatchIndex,
    q: &[u8; 108],
    x: usize,
    y: usize,
    c: &Pending,
    best: &mut PatchMatch,
) {
    let w = db.width();
    let cell = index.cell(db, c.cell as usize);
    let id = cell.members[c.node as usize].id;
    let (cx, cy) = (
        c.cell as usize % index.cells_x,
        c.cell as usize / index.cells_x,
    );
    let sx = cx * CELL + (id & 15) as usize;
    let sy = cy * CELL + ((id >> 4) & 15) as usize;
    let img = id >> 8;
    let s = super::kernel::patch_ssd_bounded(
        q,
        db.crop(img as usize),
        (sy * w + sx) * 3,
        w * 3,
        best.ssd,
    );
    let cand = PatchMatch {
        image: img,
        dx: (sx as isize - x as isize) as i8,
        dy: (sy as isize - y as isize) as i8,
        ssd: s,
    };
    if cand.better_than(best) {
        *best = cand;
    }
}

/// Searches the patch at (x, y) with query bytes `q` and code `qc` over the
/// index, improving `best`. Returns the leaves visited.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn query(
    db: &CropSet,
    index: &PatchIndex,
    q: &[u8; 108],
    qc: &Code,
    x: usize,
    y: usize,
    radius: usize,
    max_leaves: usize,
    max_exact: usize,
    best: &mut PatchMatch,
    scratch: &mut QueryScratch,
) -> usize {
    let (w, h) = (db.width(), db.height());
    let wx0 = x.saturating_sub(radius);
    let wx1 = (x + radius).min(w - PATCH_SIZE);
    let wy0 = y.saturating_sub(radius);
    let wy1 = (y + radius).min(h - PATCH_SIZE);
    scratch.heap.clear();
    scratch.offs.clear();
    for cy in wy0 / CELL..=wy1 / CELL {
        for cx in wx0 / CELL..=wx1 / CELL {
            let ci = cy * index.cells_x + cx;
            if index.cell(db, ci).nodes.is_empty() {
                continue;
            }
            scratch.offs.push([0; CODE_DIMS]);
            scratch.heap.push(Reverse(Pending {
                bound: 0,
                cell: ci as u32,
                node: 0,
                offs: (scratch.offs.len() - 1) as u32,
            }));
        }
    }
    let mut leaves = 0usize;
    let mut exact = 0usize;
    while let Some(Reverse(top)) = scratch.heap.pop() {
        if u64::from(top.bound) > bound_limit(best.ssd) {
            break;
        }
        let cell = index.cell(db, top.cell as usize);
        if top.offs == MEMBER {
            // A member: re-rank exactly.
            if max_exact > 0 && exact >= max_exact {
                break;
            }
            exact += 1;
            evaluate(db, index, q, x, y, &top, best);
            continue;
        }
        if max_leaves > 0 && leaves >= max_leaves {
            break;
        }
        let (cx, cy) = (
            top.cell as usize % index.cells_x,
            top.cell as usize / index.cells_x,
        );
        let (ox, oy) = (cx * CELL, cy * CELL);
        let mut node = cell.nodes[top.node as usize];
        let bound = top.bound;
        let offs = scratch.offs[top.offs as usize];
        let limit = bound_limit(best.ssd);
        // Descend to the nearer leaf, queueing the farther children.
        while node.dim != LEAF_MARK {
            let d = node.dim as usize;
            let (near, far, off) = if qc[d] <= node.split {
                let o = (i32::from(node.split) - i32::from(qc[d]) - 1).max(0) as u32;
                (node.left, node.right, o)
            } else {
                let o = (i32::from(qc[d]) - i32::from(node.split) - 1).max(0) as u32;
                (node.right, node.left, o)
            };
            let old = u32::from(offs[d]);
            let fb = bound - old * old + off * off;
            if u64::from(fb) <= limit {
                let mut o2 = offs;
                o2[d] = off.min(u32::from(u16::MAX)) as u16;
                scratch.offs.push(o2);
                scratch.heap.push(Reverse(Pending {
                    bound: fb,
                    cell: top.cell,
                    node: far,
                    offs: (scratch.offs.len() - 1) as u32,
                }));
            }
            node = cell.nodes[near as usize];
        }
        leaves += 1;
        if max_leaves > 0 {
            // Approximate mode: the bound limit stays the seed's during the
            // leaf phase, so leaves are scanned after the descent, their
            // members prefetched meanwhile.
            prefetch(&cell.members[node.left as usize..node.right as usize]);
            scratch.leaves.push((top.cell, node.left, node.right));
            continue;
        }
        scan_leaf(
            cell,
            node.left,
            node.right,
            (ox, oy),
            (wx0, wx1, wy0, wy1),
            qc,
            limit,
            top.cell,
            |cand| {
                scratch.heap.push(Reverse(cand));
                limit
            },
        );
    }
    if max_leaves > 0 {
        let limit = bound_limit(best.ssd);
        let leaves_found = std::mem::take(&mut scratch.leaves);
        for &(ci, lo, hi) in &leaves_found {
            let cell = index.cell(db, ci as usize);
            let (cx, cy) = (ci as usize % index.cells_x, ci as usize / index.cells_x);
            let top_heap = &mut scratch.top;
            // Once full, a bound above the worst kept cannot enter (an
            // equal one can: ties are ordered by position).
            let worst = |h: &BinaryHeap<Pending>| match h.peek() {
                Some(w) if max_exact > 0 && h.len() >= max_exact => limit.min(u64::from(w.bound)),
                _ => limit,
            };
            let start = worst(top_heap);
            scan_leaf(
                cell,
                lo,
                hi,
                (cx * CELL, cy * CELL),
                (wx0, wx1, wy0, wy1),
                qc,
                start,
                ci,
                |cand| {
                    if max_exact == 0 || top_heap.len() < max_exact {
                        top_heap.push(cand);
                    } else if cand < *top_heap.peek().expect("full") {
                        top_heap.pop();
                        top_heap.push(cand);
                    }
                    worst(top_heap)
                },
            );
        }
        scratch.leaves = leaves_found;
        scratch.leaves.clear();
    }
    // Approximate mode: the kept candidates in increasing bound order.
    if max_leaves > 0 {
        let mut kept = std::mem::take(&mut scratch.top).into_vec();
        kept.sort_unstable();
        for c in &kept {
            if u64::from(c.bound) > bound_limit(best.ssd) {
                break;
            }
            exact += 1;
            evaluate(db, index, q, x, y, c, best);
        }
        kept.clear();
        scratch.top = BinaryHeap::from(kept);
    }
    #[cfg(feature = "internals")]
    {
        STATS_LEAVES.fetch_add(leaves, std::sync::atomic::Ordering::Relaxed);
        STATS_EXACT.fetch_add(exact, std::sync::atomic::Ordering::Relaxed);
        STATS_Q.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
    #[cfg(not(feature = "internals"))]
    let _ = exact;
    leaves
}

/// Patches per parallel task of the indexed search.
const QUERY_RUN: usize = 8;

/// The indexed search; `seed` is the previous frame's field (or none).
/// Patches with `skip[p]` get [`PatchMatch::NONE`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn indexed_search(
    db: &CropSet,
    index: &PatchIndex,
    input: &[u8],
    grid: &PatchGrid,
    radius: usize,
    skip: &[bool],
    seed: Option<&[PatchMatch]>,
    params: IndexParams,
    out: &mut Vec<PatchMatch>,
) {
    let (w, h) = (db.width(), db.height());
    let nx = grid.xs.len();
    let r = radius as isize;
    out.clear();
    out.resize(grid.len(), PatchMatch::NONE);
    // Runs of a few patches rather than whole rows: a mouth mask's rows hold
    // from a handful of patches to sixty, and the last row taken kept one
    // core waiting.
    out.par_chunks_mut(QUERY_RUN).enumerate().for_each_init(
        QueryScratch::default,
        |scratch, (c, run)| {
            super::kernel::run_fast(
                #[inline(always)]
                || {
                    let mut q = [0u8; 108];
                    for (k, best) in run.iter_mut().enumerate() {
                        let p = c * QUERY_RUN + k;
                        if skip[p] {
                            continue;
                        }
                        let (x, y) = (grid.xs[p % nx], grid.ys[p / nx]);
                        gather(input, w, x, y, &mut q);
                        if let Some(prev) = seed {
                            let s = prev[p];
                            let (dx, dy) = (isize::from(s.dx), isize::from(s.dy));
                            let (sx, sy) = (x as isize + dx, y as isize + dy);
                            if !s.is_none()
                                && (s.image as usize) < db.len()
                                && dx.abs() <= r
                                && dy.abs() <= r
                                && sx >= 0
                                && sy >= 0
                                && sx as usize + PATCH_SIZE <= w
                                && sy as usize + PATCH_SIZE <= h
                            {
                                let ssd = super::kernel::patch_ssd_bounded(
                                    &q,
                                    db.crop(s.image as usize),
                                    (sy as usize * w + sx as usize) * 3,
                                    w * 3,
                                    u32::MAX,
                                );
                                *best = PatchMatch { ssd, ..s };
                            }
                        }
                        let qc = index.code_of(input, x, y);
                        query(
                            db,
                            index,
                            &q,
                            &qc,
                            x,
                            y,
                            radius,
                            params.max_leaves,
                            params.max_exact,
                            best,
                            scratch,
                        );
                        if best.is_none() {
                            // The leaf budget ran out before any member inside
                            // the window: the patch's own position in crop 0.
                            let ssd = super::kernel::patch_ssd_bounded(
                                &q,
                                db.crop(0),
                                (y * w + x) * 3,
                                w * 3,
                                u32::MAX,
                            );
                            *best = PatchMatch {
                                image: 0,
                                dx: 0,
                                dy: 0,
                                ssd,
                            };
                        }
                    }
                },
            )
        },
    );
}

#[cfg(test)]
mod tests {
    use super::codes::{splitmix, BLOCK_DIMS};
    use super::*;
    use proptest::prelude::*;

    /// Prebuilding builds exactly the cells whose centre lies in the
    /// ellipse, and nothing once stopped.
    #[test]
    fn prebuild_builds_the_cells_in_the_ellipse() {
        let (w, h, n) = (61, 45, 3);
        let mut state = 5;
        let bytes: Vec<u8> = (0..w * h * 3 * n)
            .map(|_| (splitmix(&mut state) >> 56) as u8)
            .collect();
        let db = CropSet::from_bytes(w, h, n, bytes).expect("crops");
        let stop = std::sync::atomic::AtomicBool::new(true);
        let index = PatchIndex::lazy(&db);
        assert_eq!(
            index.prebuild_around(&db, (30.0, 22.0), (20.0, 12.0), &stop),
            0
        );
        assert_eq!(index.built_cells(), 0);
        stop.store(false, std::sync::atomic::Ordering::Relaxed);
        let built = index.prebuild_around(&db, (30.0, 22.0), (20.0, 12.0), &stop);
        let half = (PATCH_SIZE as f32 - 1.0) / 2.0 + (CELL as f32 - 1.0) / 2.0;
        let expected: Vec<bool> = (0..index.cells.len())
            .map(|ci| {
                let u = ((ci % index.cells_x * CELL) as f32 + half - 30.0) / 20.0;
                let v = ((ci / index.cells_x * CELL) as f32 + half - 22.0) / 12.0;
                u * u + v * v <= 1.0
            })
            .collect();
        let got: Vec<bool> = index.cells.iter().map(|c| c.get().is_some()).collect();
        assert_eq!(got, expected);
        assert!(built > 2 && built < index.cells.len(), "{built} cells");
        assert_eq!(
            index.prebuild_around(&db, (30.0, 22.0), (20.0, 12.0), &stop),
            0
        );
    }

    proptest! {
        /// The cell-wise codes equal the per-patch reference (features then
        /// projection), bit for bit, in member order, on cells inside the
        /// crop and at its right and bottom edges.
        #[test]
        fn cell_codes_match_per_patch_codes(
            w in 6usize..30,
            h in 6usize..30,
            seed in any::<u64>(),
            cell in any::<(u8, u8)>(),
        ) {
            let mut state = seed;
            let img: Vec<u8> = (0..w * h * 3).map(|_| (splitmix(&mut state) >> 56) as u8).collect();
            let mut axes = [[0f32; CODE_DIMS]; BLOCK_DIMS];
            for a in axes.iter_mut().flatten() {
                *a = (splitmix(&mut state) >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
            }
            let (px, py) = (w - PATCH_SIZE + 1, h - PATCH_SIZE + 1);
            let cx = usize::from(cell.0) % px.div_ceil(CELL);
            let cy = usize::from(cell.1) % py.div_ceil(CELL);
            let xs = cx * CELL..((cx + 1) * CELL).min(px);
            let ys = cy * CELL..((cy + 1) * CELL).min(py);
            let mut members = Vec::new();
            push_cell_codes(&axes, &img, w, (xs.clone(), ys.clone()), 7, &mut members);
            let mut expected = Vec::new();
            for y in ys.clone() {
                for x in xs.clone() {
                    let code = project(&axes, &block_features(&img, (y * w + x) * 3, w * 3));
                    let id = 7 << 8 | ((y - ys.start) as u32) << 4 | (x - xs.start) as u32;
                    expected.push((code, id));
                }
            }
            let got: Vec<(Code, u32)> = members.iter().map(|m| (m.code, m.id)).collect();
            prop_assert_eq!(got, expected);
        }
    }
}
