//! [`LipCrops`]: a lip database opened for the patch search: its crops
//! ([`CropSet`]) and what the searches build from them on first use.
//!
//! The propagation search's graph of similar crops and the patch index are
//! made once per database, lazily, and kept with it, so every
//! `Resynthesizer` over the same `Arc<LipCrops>` (one per face, one per
//! evaluated method) shares them. The crops themselves and their layout are
//! [`CropSet`]'s, which the searches take; `LipCrops` dereferences to it.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use super::crops::CropSet;
use super::index::PatchIndex;
use super::propagation::CropGraph;
use crate::db::{Database, LayerKind};
use crate::error::{Error, Result};
use crate::raster::{read_rgb, RgbImage};

/// A lip database in memory: `len()` RGB crops of `width() x height()`
/// (a [`CropSet`], which it dereferences to), with the searches' caches.
#[derive(Clone)]
pub struct LipCrops {
    crops: CropSet,
    similar: OnceLock<CropGraph>,
    index: OnceLock<Arc<PatchIndex>>,
}

impl std::fmt::Debug for LipCrops {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LipCrops")
            .field("width", &self.width())
            .field("height", &self.height())
            .field("count", &self.len())
            .finish_non_exhaustive()
    }
}

impl std::ops::Deref for LipCrops {
    type Target = CropSet;

    fn deref(&self) -> &CropSet {
        &self.crops
    }
}

impl From<CropSet> for LipCrops {
    fn from(crops: CropSet) -> Self {
        LipCrops {
            crops,
            similar: OnceLock::new(),
            index: OnceLock::new(),
        }
    }
}

impl LipCrops {
    /// Builds a database from crops that must all have the same size.
    pub fn from_images(images: Vec<RgbImage>) -> Result<Self> {
        let first = images.first().ok_or_else(|| Error::Invalid {
            what: "lip database",
            value: "0 crops".into(),
            expected: "at least one crop".into(),
        })?;
        let (w, h) = first.dimensions();
        let mut data = Vec::with_capacity(images.len() * w as usize * h as usize * 3);
        for (i, img) in images.iter().enumerate() {
            if img.dimensions() != (w, h) {
                return Err(Error::Invalid {
                    what: "lip database crop size",
                    value: format!("crop {i} is {}x{}", img.width(), img.height()),
                    expected: format!("{w}x{h} like crop 0"),
                });
            }
            data.extend_from_slice(img.as_raw());
        }
        Self::from_bytes(w as usize, h as usize, images.len(), data)
    }

    /// Reads every `*.png` in `dir` (sorted by file name) as one crop.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let mut paths: Vec<_> = std::fs::read_dir(dir)
            .map_err(|e| Error::io("listing", dir, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        paths.sort();
        if paths.is_empty() {
            return Err(Error::Invalid {
                what: "lip database folder",
                value: format!("{} has no .png files", dir.display()),
                expected: "a folder of PNG mouth crops".into(),
            });
        }
        let mut images = Vec::with_capacity(paths.len());
        let mut size = None;
        for p in &paths {
            let img = read_rgb(p)?;
            match size {
                None => size = Some(img.dimensions()),
                Some(s) if s != img.dimensions() => {
                    return Err(Error::Invalid {
                        what: "lip database crop size",
                        value: format!("{} is {}x{}", p.display(), img.width(), img.height()),
                        expected: format!("{}x{} like {}", s.0, s.1, paths[0].display()),
                    })
                }
                Some(_) => {}
            }
            images.push(img);
        }
        Self::from_images(images)
    }

    /// The RGB crops of a lip database, leaving out the entries of
    /// `exclude_person`. Stops with [`Error::Cancelled`] between entries
    /// once `cancel` is set (a database of the paper's size takes a second
    /// or more to check and copy).
    pub fn from_database(
        db: &Database,
        exclude_person: Option<&str>,
        cancel: Option<&AtomicBool>,
    ) -> Result<Self> {
        let mut bytes = Vec::new();
        let mut n = 0;
        let (mut w, mut h) = (0, 0);
        for (i, e) in db.entries().iter().enumerate() {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(Error::Cancelled);
            }
            if e.kind != LayerKind::LipRgb || Some(e.person.as_str()) == exclude_person {
                continue;
            }
            if n == 0 {
                (w, h) = (e.width, e.height);
            } else if (e.width, e.height) != (w, h) {
                return Err(Error::DbFormat {
                    path: db.path().to_path_buf(),
                    what: format!(
                        "entry {i} is {}x{}, the first lip crop {w}x{h}",
                        e.width, e.height
                    ),
                });
            }
            bytes.extend_from_slice(db.pixels(i)?);
            n += 1;
        }
        if n == 0 {
            return Err(Error::DbFormat {
                path: db.path().to_path_buf(),
                what: "holds no lip crops (of other people)".into(),
            });
        }
        Self::from_bytes(w as usize, h as usize, n, bytes)
    }

    /// Wraps `count` crops of `width x height` RGB bytes laid out back to back
    /// (e.g. a memory-mapped file).
    pub fn from_bytes(
        width: usize,
        height: usize,
        count: usize,
        bytes: impl AsRef<[u8]> + Send + Sync + 'static,
    ) -> Result<Self> {
        CropSet::from_bytes(width, height, count, bytes).map(LipCrops::from)
    }

    /// A new database holding the crops at `indices` (in that order).
    ///
    /// # Panics
    /// If an index is out of range.
    #[must_use]
    pub fn subset(&self, indices: &[usize]) -> LipCrops {
        let mut data = Vec::with_capacity(indices.len() * self.width() * self.height() * 3);
        for &i in indices {
            data.extend_from_slice(self.crop(i));
        }
        LipCrops::from_bytes(self.width(), self.height(), indices.len(), data)
            .expect("a subset of a valid database is valid")
    }

    /// For every crop, the crops most similar to it overall (built on first
    /// use, in parallel, and kept: about a second for 2213 crops).
    pub fn similar_crops(&self) -> &CropGraph {
        self.similar.get_or_init(|| CropGraph::build(self))
    }

    /// The content index over every patch of the database (made on first
    /// use and kept; each position cell is built when a search first needs
    /// it; see [`super::index`] for the cost of a full one).
    pub fn patch_index(&self) -> &Arc<PatchIndex> {
        self.index.get_or_init(|| Arc::new(PatchIndex::lazy(self)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::db::{DbWriter, Entry};

    /// A lip database of three crops, two people.
    fn small_lip_db(dir: &Path) -> Database {
        let path = dir.join("lips.imdb");
        let mut w = DbWriter::create(&path, "test lips").unwrap();
        for (k, person) in ["a", "b", "a"].into_iter().enumerate() {
            let img = RgbImage::from_pixel(
                crate::db::CROP_WIDTH,
                crate::db::CROP_HEIGHT,
                image::Rgb([k as u8 * 40, 90, 200]),
            );
            w.push_rgb(Entry::new(LayerKind::LipRgb, person), &img)
                .unwrap();
        }
        w.finish().unwrap();
        Database::open(&path).unwrap()
    }

    #[test]
    fn database_crops_leave_out_a_person_and_stop_when_cancelled() {
        let dir = tempfile::tempdir().unwrap();
        let db = small_lip_db(dir.path());
        assert_eq!(LipCrops::from_database(&db, None, None).unwrap().len(), 3);
        let others = LipCrops::from_database(&db, Some("a"), None).unwrap();
        assert_eq!(others.len(), 1);
        assert_eq!(others.crop(0)[0], 40, "the crop of person b");
        assert!(matches!(
            LipCrops::from_database(&db, Some("a"), Some(&AtomicBool::new(true))),
            Err(Error::Cancelled)
        ));
    }
}
