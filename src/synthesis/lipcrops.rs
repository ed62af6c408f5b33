//! [`LipCrops`]: the in-memory view of a lip database that the patch search
//! runs on.
//!
//! N mouth crops of the same W x H, 8-bit RGB, stored back to back in one
//! contiguous byte buffer (crop-major, then row-major, channels interleaved:
//! the layout of [`RgbImage`]). The search reads rows of many crops in tight
//! loops, so one flat buffer beats a `Vec<RgbImage>` (one bounds-checked
//! allocation per crop). The buffer is any `AsRef<[u8]>`, so a memory-mapped
//! on-disk database can be handed over without a copy.
//!
//! Beside the pixels it keeps a 3x3-cell mean image per crop (the "coarse"
//! image, one u8 RGB value per 3x3 block), which the approximate search uses
//! to shortlist crops per region.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::db::{Database, LayerKind};

use crate::error::{Error, Result};
use crate::raster::{read_rgb, RgbImage};

/// Side of the coarse cells in px (the patch step, so patch corners fall on
/// cell corners).
pub const COARSE_CELL: usize = 3;

type Storage = Arc<dyn AsRef<[u8]> + Send + Sync>;

/// A lip database in memory: `len()` RGB crops of `width() x height()`.
#[derive(Clone)]
pub struct LipCrops {
    width: usize,
    height: usize,
    count: usize,
    pixels: Storage,
    coarse: Vec<u8>,
    coarse_w: usize,
    coarse_h: usize,
    similar: std::sync::OnceLock<super::propagation::CropGraph>,
    index: std::sync::OnceLock<Arc<super::index::PatchIndex>>,
}

impl std::fmt::Debug for LipCrops {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LipCrops")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("count", &self.count)
            .finish_non_exhaustive()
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
        if width < super::PATCH_SIZE || height < super::PATCH_SIZE || count == 0 {
            return Err(Error::Invalid {
                what: "lip database shape",
                value: format!("{count} crops of {width}x{height}"),
                expected: format!(
                    "at least one crop of at least {0}x{0} px",
                    super::PATCH_SIZE
                ),
            });
        }
        let need = width * height * 3 * count;
        let got = bytes.as_ref().len();
        if got != need {
            return Err(Error::Invalid {
                what: "lip database byte length",
                value: got.to_string(),
                expected: format!("{need} = {count} crops x {width} x {height} x 3"),
            });
        }
        let pixels: Storage = Arc::new(bytes);
        let coarse_w = width / COARSE_CELL;
        let coarse_h = height / COARSE_CELL;
        let mut coarse = vec![0u8; count * coarse_w * coarse_h * 3];
        let raw: &[u8] = (*pixels).as_ref();
        for i in 0..count {
            let img = &raw[i * width * height * 3..(i + 1) * width * height * 3];
            let dst = &mut coarse[i * coarse_w * coarse_h * 3..(i + 1) * coarse_w * coarse_h * 3];
            coarse_means(img, width, coarse_w, coarse_h, dst);
        }
        Ok(LipCrops {
            width,
            height,
            count,
            pixels,
            coarse,
            coarse_w,
            coarse_h,
            similar: std::sync::OnceLock::new(),
            index: std::sync::OnceLock::new(),
        })
    }

    /// Crop width in px.
    #[must_use]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Crop height in px.
    #[must_use]
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of crops.
    #[must_use]
    pub fn len(&self) -> usize {
        self.count
    }

    /// Never true (a database has at least one crop); for clippy's sake.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The RGB bytes of crop `i` (row-major, interleaved).
    ///
    /// # Panics
    /// If `i >= len()`.
    #[must_use]
    pub fn crop(&self, i: usize) -> &[u8] {
        let n = self.width * self.height * 3;
        &(*self.pixels).as_ref()[i * n..(i + 1) * n]
    }

    /// Crop `i` as an image (a copy).
    ///
    /// # Panics
    /// If `i >= len()`.
    #[must_use]
    pub fn crop_image(&self, i: usize) -> RgbImage {
        RgbImage::from_raw(self.width as u32, self.height as u32, self.crop(i).to_vec())
            .expect("crop length matches its dimensions")
    }

    /// A new database holding the crops at `indices` (in that order).
    ///
    /// # Panics
    /// If an index is out of range.
    #[must_use]
    pub fn subset(&self, indices: &[usize]) -> LipCrops {
        let mut data = Vec::with_capacity(indices.len() * self.width * self.height * 3);
        for &i in indices {
            data.extend_from_slice(self.crop(i));
        }
        LipCrops::from_bytes(self.width, self.height, indices.len(), data)
            .expect("a subset of a valid database is valid")
    }

    /// For every crop, the crops most similar to it overall (built on first
    /// use, in parallel, and kept: about a second for 2213 crops).
    pub fn similar_crops(&self) -> &super::propagation::CropGraph {
        self.similar
            .get_or_init(|| super::propagation::CropGraph::build(self))
    }

    /// The content index over every patch of the database (made on first
    /// use and kept; each position cell is built when a search first needs
    /// it; see [`super::index`] for the cost of a full one).
    pub fn patch_index(&self) -> &Arc<super::index::PatchIndex> {
        self.index
            .get_or_init(|| Arc::new(super::index::PatchIndex::lazy(self)))
    }

    /// Width and height of the coarse (3x3-cell mean) images.
    pub(crate) fn coarse_dims(&self) -> (usize, usize) {
        (self.coarse_w, self.coarse_h)
    }

    /// The coarse image of crop `i`.
    pub(crate) fn coarse(&self, i: usize) -> &[u8] {
        let n = self.coarse_w * self.coarse_h * 3;
        &self.coarse[i * n..(i + 1) * n]
    }
}

/// Rounded means of the 3x3 cells of an interleaved RGB image of `width` px
/// rows, written as a `cw x ch` RGB image.
pub(crate) fn coarse_means(img: &[u8], width: usize, cw: usize, ch: usize, dst: &mut [u8]) {
    let n = (COARSE_CELL * COARSE_CELL) as u32;
    for cy in 0..ch {
        for cx in 0..cw {
            let mut sum = [0u32; 3];
            for y in cy * COARSE_CELL..(cy + 1) * COARSE_CELL {
                for x in cx * COARSE_CELL..(cx + 1) * COARSE_CELL {
                    let p = (y * width + x) * 3;
                    for c in 0..3 {
                        sum[c] += u32::from(img[p + c]);
                    }
                }
            }
            for c in 0..3 {
                dst[(cy * cw + cx) * 3 + c] = ((sum[c] + n / 2) / n) as u8;
            }
        }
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
