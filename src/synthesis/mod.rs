//! Re-generating the mouth crop from the lip database: the paper's extended
//! Visio-lization (METHOD.md 4.4), with an exact search, a fast approximate
//! one, a better seam and a temporal-coherence term.
//!
//! The input crop (241x201 px) is cut into 6x6 patches every 3 px
//! ([`PATCH_SIZE`], [`PATCH_STEP`]: 50 % overlap). Each patch is replaced by
//! the database patch of least RGB sum of squared differences (eq. 3) among
//! every database crop ([`LipCrops`]) and every displacement within
//! +-[`SynthesisParams::radius`] px of the same position (the paper's
//! "widened" search window), and the winners are composited
//! ([`Seam::Average`] as in the paper, or [`Seam::MinErrorCut`]).
//!
//! ## Files, in reading order
//! Each uses only the ones before it:
//! 1. [`kernel`]: the distance loops, and the run-time choice of AVX2 for
//!    the searches;
//! 2. [`patch`]: patches (size, step, where they lie in a crop), the winner
//!    of a patch's search with the tie rule every search keeps, eq. (3);
//! 3. [`crops`]: the crops every search reads, with their coarse images;
//! 4. `tiles`: tiles of patches and the coarse shortlist of crops per tile;
//! 5. [`search`]: the brute-force oracle and the exact and shortlist tile
//!    searches;
//! 6. [`propagation`]: the generalised PatchMatch and its graph of similar
//!    crops;
//! 7. [`index`]: the content index of every patch and its best-bin-first
//!    search (`index/codes.rs`: the patch codes and their bound);
//! 8. [`compose`]: the winners joined into the output crop;
//! 9. [`lipcrops`]: a lip database opened for the search, its crops and
//!    what the searches build from them on first use;
//! 10. this file: the search modes, the parameters and the
//!     [`Resynthesizer`] that re-generates a frame.
//!
//! ## Design
//! * The search ([`search`]) has an obviously-right [`brute_force`] oracle, an
//!   exact tile-blocked search ([`SearchMode::Exact`]) and an approximate
//!   tile search over per-tile shortlists of crops ([`SearchMode::Shortlist`]),
//!   the fast path at the paper's scale (2213 crops, R = 8: 3.3e9 candidate
//!   distances per frame exactly). Its error is measured, not assumed:
//!   `examples/synth_eval.rs` reports its mean patch SSD against the exact
//!   search on held-out real frames, and `benches/synthesis.rs` the times.
//!   At that scale it is still far from exact (the shortlist misses most of
//!   the crops that hold a patch's best match). [`SearchMode::Propagation`]
//!   ([`propagation`]) is a generalised PatchMatch
//!   over the whole database: about 18 ms per frame under the mouth keep
//!   mask and 100 ms over the full crop, with a mean SSD 58-62 % (mouth)
//!   and 34-40 % (full crop) above exact, against 75-113 % and 78-96 % for
//!   the shortlist at comparable or greater cost (measured numbers and why
//!   neither reaches a few percent: [`propagation`]'s docs).
//! * The default search of [`SynthesisParams`] is [`SearchMode::Indexed`]
//!   ([`index`]; the filter's own default is the propagation search, which
//!   gives the same output there, see
//!   [`crate::pipeline::render::default_search`]): a content
//!   index over every patch of the database (PCA codes of 2x2-block means,
//!   an exact lower bound of the SSD, in k-d trees per position cell),
//!   searched best-bin-first and re-ranked exactly, then one propagation
//!   iteration. Under the mouth mask its mean SSD is 1.9 % above exact at
//!   1.5-2.6x the propagation search's time (39-41 ms per frame measured on
//!   the idle 2-core machine; 4.7 % at 23-24 ms with 48 leaves); with no
//!   limits it is exact (the brute force's matches, ties included) at
//!   3-14 s per frame.
//! * [`Resynthesizer`] keeps the previous frame's matches. They seed the next
//!   frame's shortlists (a patch's crop rarely changes between frames) and feed
//!   the optional temporal term ([`TemporalCoherence`]): a patch keeps the
//!   previous frame's source (crop and offset) when that costs at most a
//!   little more than the new winner, which removes most patch flicker, the
//!   paper's admitted weakness.
//! * A keep mask (pixels that must stay the input, e.g. outside the lips) is a
//!   parameter of the call; patches entirely inside it are not searched.
//! * Everything per frame writes into buffers owned by the caller or the
//!   [`Resynthesizer`].

pub mod compose;
pub mod crops;
pub mod index;
pub mod kernel;
pub mod lipcrops;
pub mod patch;
pub mod propagation;
pub mod search;
mod tiles;

use std::sync::Arc;

pub use compose::Seam;
pub use crops::CropSet;
pub use index::{IndexParams, PatchIndex};
pub use lipcrops::LipCrops;
pub use patch::{PatchGrid, PatchMatch, PATCH_SIZE, PATCH_STEP};
pub use propagation::PropagationParams;
pub use search::brute_force;

use crate::error::{Error, Result};
use crate::raster::{GrayImage, RgbImage};

/// The mouth crops the synthesis works on (METHOD.md 3.1, 3.2).
pub use crate::face::mouth::{CROP_HEIGHT, CROP_WIDTH};

/// Default search radius R in px (METHOD.md 4.4: the window widened around
/// the same position).
///
/// Measured on held-out real crops against the 2213-crop database
/// (`examples/synth_eval.rs`, shortlist of 4): the mean patch SSD falls
/// steadily with R (R = 0: 41.6e3, 2: 32.9e3, 4: 28.6e3, 6: 25.8e3,
/// 8: 24.0e3, 12: 21.1e3) while the search cost grows as (2R + 1)^2. From 6
/// to 8 the SSD still drops 7 % for 1.7x the offsets; from 8 to 12 it drops
/// 12 % for 2.1x. R = 8 is kept: it is the scale the speed target is set at
/// and the last step where the SSD gain per unit of cost is above that of
/// the next one; a caller with time to spare gains by raising it.
pub const DEFAULT_RADIUS: usize = 8;

/// Default shortlist length per tile for [`SearchMode::Shortlist`].
pub const DEFAULT_SHORTLIST: usize = 4;

/// How the patch search is done.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SearchMode {
    /// The slow obvious loop ([`brute_force`]); exact.
    BruteForce,
    /// Tile search over every database crop; exact (the same matches as
    /// [`SearchMode::BruteForce`]).
    Exact,
    /// Tile search over the `k` crops that are closest to the input over each
    /// tile at the coarse level (plus the previous frame's crops); approximate.
    Shortlist {
        /// Crops searched per tile.
        k: usize,
    },
    /// Generalised PatchMatch over the whole database (see
    /// [`propagation`]); approximate, with a cost independent of the
    /// database size beyond its initial shortlist.
    Propagation(PropagationParams),
    /// Best-bin-first search of the database's patch index (see
    /// [`index`]): exact with `max_leaves == 0`, otherwise
    /// approximate with a bounded number of leaves per patch.
    Indexed(IndexParams),
}

impl SearchMode {
    /// The named searches a user can pick: `indexed` (the library's default:
    /// within about 2 % of exact), `quick` (the index with 48 leaves: about 5 %,
    /// faster), `propagation` (PatchMatch: far from exact, no index to
    /// build) and `exact` (the exact index search; seconds per frame).
    pub const NAMES: [&'static str; 4] = ["indexed", "quick", "propagation", "exact"];

    /// The search called `name` (see [`SearchMode::NAMES`]).
    pub fn from_name(name: &str) -> crate::Result<SearchMode> {
        Ok(match name {
            "indexed" => SearchMode::Indexed(IndexParams::default()),
            "quick" => SearchMode::Indexed(IndexParams {
                max_leaves: 48,
                max_exact: 24,
                ..IndexParams::default()
            }),
            "propagation" => SearchMode::Propagation(PropagationParams::default()),
            "exact" => SearchMode::Indexed(IndexParams {
                max_leaves: 0,
                max_exact: 0,
                iterations: 0,
            }),
            _ => {
                return Err(crate::Error::Invalid {
                    what: "patch search",
                    value: name.to_string(),
                    expected: SearchMode::NAMES.join(", "),
                })
            }
        })
    }
}

/// The temporal term: keep the previous frame's source of a patch when its
/// SSD on the current frame is at most `relative` x (new best) + `absolute`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TemporalCoherence {
    /// Allowed relative excess over the new best SSD. Default: 0.25.
    pub relative: f32,
    /// Allowed absolute excess (SSD units, summed over 108 values).
    /// Default: 432 (an RMS difference of 2 levels per value).
    pub absolute: u32,
}

impl Default for TemporalCoherence {
    fn default() -> Self {
        TemporalCoherence {
            relative: 0.25,
            absolute: 432,
        }
    }
}

/// Parameters of the re-synthesis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthesisParams {
    /// Search window half-size R in px (offsets -R..=R both ways).
    /// Default: [`DEFAULT_RADIUS`].
    pub radius: usize,
    /// How the search is done. Default: [`SearchMode::Indexed`] with
    /// [`IndexParams::default`] (the database's patch index is built on the
    /// first [`Resynthesizer::new`]: about a minute and 2.2 GB at 2213
    /// crops; [`SearchMode::Propagation`] needs neither, at a 10x larger
    /// SSD gap).
    pub search: SearchMode,
    /// How overlapping patches are joined. Default: [`Seam::MinErrorCut`].
    pub seam: Seam,
    /// The temporal term, or `None` to treat every frame alone.
    /// Default: `Some(TemporalCoherence::default())`.
    pub temporal: Option<TemporalCoherence>,
}

impl Default for SynthesisParams {
    fn default() -> Self {
        SynthesisParams {
            radius: DEFAULT_RADIUS,
            search: SearchMode::Indexed(IndexParams::default()),
            seam: Seam::MinErrorCut,
            temporal: Some(TemporalCoherence::default()),
        }
    }
}

/// Figures of one re-synthesised frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameStats {
    /// Patches searched (not entirely inside the keep mask).
    pub patches: usize,
    /// Mean SSD (eq. 3) of the chosen patches.
    pub mean_ssd: f64,
    /// Patches that kept the previous frame's source through the temporal term.
    pub kept_from_previous: usize,
}

/// Re-synthesises mouth crops frame after frame, keeping the previous frame's
/// matches for the temporal term.
#[derive(Debug)]
pub struct Resynthesizer {
    db: Arc<LipCrops>,
    params: SynthesisParams,
    grid: PatchGrid,
    matches: Vec<PatchMatch>,
    previous: Option<Vec<PatchMatch>>,
    skip: Vec<bool>,
    compose: compose::ComposeScratch,
}

impl Resynthesizer {
    /// The lip database it re-synthesises from.
    #[must_use]
    pub fn database(&self) -> &Arc<LipCrops> {
        &self.db
    }

    /// A re-synthesiser over `db` with `params`.
    pub fn new(db: Arc<LipCrops>, params: SynthesisParams) -> Result<Self> {
        if params.radius > i8::MAX as usize {
            return Err(Error::Invalid {
                what: "synthesis radius",
                value: params.radius.to_string(),
                expected: "0..=127 px".into(),
            });
        }
        if let SearchMode::Shortlist { k: 0 } = params.search {
            return Err(Error::Invalid {
                what: "synthesis shortlist length",
                value: "0".into(),
                expected: "at least 1 crop per tile".into(),
            });
        }
        if let Some(t) = params.temporal {
            if !(t.relative >= 0.0 && t.relative.is_finite()) {
                return Err(Error::Invalid {
                    what: "temporal coherence relative slack",
                    value: t.relative.to_string(),
                    expected: "a finite value >= 0".into(),
                });
            }
        }
        if let SearchMode::Propagation(_) = params.search {
            // Built once per database, not inside the first frame.
            let _ = db.similar_crops();
        }
        if let SearchMode::Indexed(ip) = params.search {
            if db.len() > index::MAX_CROPS {
                return Err(Error::Invalid {
                    what: "lip database size for the patch index",
                    value: db.len().to_string(),
                    expected: format!("at most {} crops", index::MAX_CROPS),
                });
            }
            let _ = db.patch_index();
            if ip.iterations > 0 {
                let _ = db.similar_crops();
            }
        }
        let grid = PatchGrid::new(db.width(), db.height());
        Ok(Resynthesizer {
            db,
            params,
            grid,
            matches: Vec::new(),
            previous: None,
            skip: Vec::new(),
            compose: compose::ComposeScratch::default(),
        })
    }

    /// Builds the patch index's cells of the searches around `centre` (see
    /// [`PatchIndex::prebuild_around`]) until `stop` is set; nothing in the
    /// other search modes. Returns the cells built.
    pub fn prebuild_around(
        &self,
        centre: (f32, f32),
        half_axes: (f32, f32),
        stop: &std::sync::atomic::AtomicBool,
    ) -> usize {
        match self.params.search {
            SearchMode::Indexed(_) => self
                .db
                .patch_index()
                .prebuild_around(&self.db, centre, half_axes, stop),
            _ => 0,
        }
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &SynthesisParams {
        &self.params
    }

    /// The patch grid of the database's crop size.
    #[must_use]
    pub fn grid(&self) -> &PatchGrid {
        &self.grid
    }

    /// The matches of the last frame (one per patch, row-major).
    #[must_use]
    pub fn matches(&self) -> &[PatchMatch] {
        &self.matches
    }

    /// Forgets the previous frame (e.g. at a cut).
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// Re-synthesises `input` (the database's crop size) into `out`, which is
    /// reallocated only if its size differs. Pixels where `keep_mask` is 255
    /// keep the input (values between blend linearly).
    pub fn resynthesize_into(
        &mut self,
        input: &RgbImage,
        keep_mask: Option<&GrayImage>,
        out: &mut RgbImage,
    ) -> Result<FrameStats> {
        let (w, h) = (self.db.width(), self.db.height());
        if input.dimensions() != (w as u32, h as u32) {
            return Err(Error::Invalid {
                what: "synthesis input crop size",
                value: format!("{}x{}", input.width(), input.height()),
                expected: format!("{w}x{h} like the lip database"),
            });
        }
        if let Some(m) = keep_mask {
            if m.dimensions() != (w as u32, h as u32) {
                return Err(Error::Invalid {
                    what: "synthesis keep-mask size",
                    value: format!("{}x{}", m.width(), m.height()),
                    expected: format!("{w}x{h} like the input crop"),
                });
            }
        }
        if out.dimensions() != (w as u32, h as u32) {
            *out = RgbImage::new(w as u32, h as u32);
        }
        let raw = input.as_raw();
        self.skip.clear();
        self.skip.resize(self.grid.len(), false);
        if let Some(m) = keep_mask {
            for p in 0..self.grid.len() {
                let (x0, y0) = self.grid.corner(p);
                self.skip[p] = (y0..y0 + PATCH_SIZE)
                    .all(|y| (x0..x0 + PATCH_SIZE).all(|x| m.as_raw()[y * w + x] == 255));
            }
        }
        let r = self.params.radius;
        match self.params.search {
            SearchMode::BruteForce => {
                self.matches = brute_force(&self.db, raw, &self.grid, r, &self.skip);
            }
            SearchMode::Exact => {
                search::tile_search(
                    &self.db,
                    raw,
                    &self.grid,
                    r,
                    &self.skip,
                    None,
                    None,
                    &mut self.matches,
                );
            }
            SearchMode::Shortlist { k } => {
                search::tile_search(
                    &self.db,
                    raw,
                    &self.grid,
                    r,
                    &self.skip,
                    Some(k),
                    self.previous.as_deref(),
                    &mut self.matches,
                );
            }
            SearchMode::Propagation(pp) => {
                propagation::propagation_search(
                    &self.db,
                    self.db.similar_crops(),
                    raw,
                    &self.grid,
                    r,
                    &self.skip,
                    self.previous.as_deref(),
                    pp,
                    &mut self.matches,
                );
            }
            SearchMode::Indexed(ip) => {
                index::indexed_search(
                    &self.db,
                    self.db.patch_index(),
                    raw,
                    &self.grid,
                    r,
                    &self.skip,
                    self.previous.as_deref(),
                    ip,
                    &mut self.matches,
                );
                if ip.iterations > 0 {
                    let seed = std::mem::take(&mut self.matches);
                    propagation::propagation_search(
                        &self.db,
                        self.db.similar_crops(),
                        raw,
                        &self.grid,
                        r,
                        &self.skip,
                        Some(&seed),
                        PropagationParams {
                            iterations: ip.iterations,
                            random: 0,
                            ..PropagationParams::default()
                        },
                        &mut self.matches,
                    );
                }
            }
        }
        let mut kept = 0;
        if let (Some(t), Some(prev)) = (self.params.temporal, &self.previous) {
            for (p, m) in self.matches.iter_mut().enumerate() {
                let q = prev[p];
                if m.is_none() || q.is_none() || (q.image, q.dx, q.dy) == (m.image, m.dx, m.dy) {
                    continue;
                }
                let (x, y) = self.grid.corner(p);
                let ssd = patch::patch_ssd(
                    raw,
                    self.db.crop(q.image as usize),
                    w,
                    x,
                    y,
                    isize::from(q.dx),
                    isize::from(q.dy),
                );
                if f64::from(ssd)
                    <= f64::from(m.ssd) * (1.0 + f64::from(t.relative)) + f64::from(t.absolute)
                {
                    *m = PatchMatch { ssd, ..q };
                    kept += 1;
                }
            }
        }
        compose::compose(
            &self.db,
            raw,
            &self.grid,
            &self.matches,
            self.params.seam,
            &mut self.compose,
            out,
        );
        if let Some(m) = keep_mask {
            compose::apply_keep_mask(raw, m.as_raw(), out);
        }
        let searched: Vec<u32> = self
            .matches
            .iter()
            .filter(|m| !m.is_none())
            .map(|m| m.ssd)
            .collect();
        let stats = FrameStats {
            patches: searched.len(),
            mean_ssd: if searched.is_empty() {
                0.0
            } else {
                searched.iter().map(|&s| f64::from(s)).sum::<f64>() / searched.len() as f64
            },
            kept_from_previous: kept,
        };
        self.previous = Some(self.matches.clone());
        Ok(stats)
    }

    /// [`Resynthesizer::resynthesize_into`] into a new image.
    pub fn resynthesize(
        &mut self,
        input: &RgbImage,
        keep_mask: Option<&GrayImage>,
    ) -> Result<RgbImage> {
        let mut out = RgbImage::new(input.width(), input.height());
        self.resynthesize_into(input, keep_mask, &mut out)?;
        Ok(out)
    }
}
