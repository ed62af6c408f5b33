//! Saving and opening a [`TeethDb`] in the crate's shared database format
//! (`.imdb`, [`crate::db`]).
//!
//! # Layout
//!
//! * the database description is `teeth database: ` followed by the
//!   [`TeethDbMeta`] as JSON (crop size, openings, edges, source photo);
//! * entry 0: the photo's mouth crop (RGB, group `teeth-source-crop`);
//! * entry 1: its segmentation, the [`super::segment::MouthClass`] code in
//!   every channel (RGB, group `teeth-classes`);
//! * then per image `i` of the 51: its upper layer (`TeethUpperRgba`) and
//!   its lower layer (`TeethLowerRgba`), both with `group_index = i`,
//!   `opening_px` = the image's opening and the landmarks `[upper edge,
//!   lower edge]`.
//!
//! The shared format brings the versioned header, checksums of header,
//! metadata and every image, and atomic writing; this file only maps the
//! teeth database onto entries.

use std::path::Path;

use crate::db::{Database, DbWriter, Entry, LayerKind};
use crate::error::{Error, Result};
use crate::raster::{GrayImage, Point, RgbImage, RgbaImage};

use super::db::{TeethDb, TeethDbMeta, TeethImage};

/// The start of a teeth database's description.
pub const DESCRIPTION_PREFIX: &str = "teeth database: ";
/// Group name of the source crop entry.
pub const SOURCE_GROUP: &str = "teeth-source-crop";
/// Group name of the class-map entry.
pub const CLASSES_GROUP: &str = "teeth-classes";

fn bad(path: &Path, what: impl Into<String>) -> Error {
    Error::TeethDb {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

impl TeethDb {
    /// Writes the database to `path` (atomically, `.imdb` format).
    ///
    /// # Errors
    /// I/O errors, naming `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let json = serde_json::to_string(&self.meta).map_err(|source| Error::Json {
            path: path.to_path_buf(),
            source,
        })?;
        let mut w = DbWriter::create(path, &format!("{DESCRIPTION_PREFIX}{json}"))?;
        let (wd, ht) = (self.meta.width, self.meta.height);
        let entry = |kind: LayerKind| {
            let mut e = Entry::new(kind, self.meta.source.clone());
            e.width = wd;
            e.height = ht;
            e
        };
        let mut src = entry(LayerKind::LipRgb);
        src.group = Some(SOURCE_GROUP.into());
        w.push_rgb(src, &self.source_crop)?;
        let classes = RgbImage::from_fn(wd, ht, |x, y| {
            let c = self.classes.get_pixel(x, y).0[0];
            image::Rgb([c, c, c])
        });
        let mut cls = entry(LayerKind::LipRgb);
        cls.group = Some(CLASSES_GROUP.into());
        w.push_rgb(cls, &classes)?;
        for (i, im) in self.images.iter().enumerate() {
            for (kind, layer) in [
                (LayerKind::TeethUpperRgba, &im.upper),
                (LayerKind::TeethLowerRgba, &im.lower),
            ] {
                let mut e = entry(kind);
                e.group_index = Some(i as u32);
                e.opening_px = Some(im.opening);
                e.landmarks = vec![im.upper_edge, im.lower_edge];
                w.push_rgba(e, layer)?;
            }
        }
        w.finish()?;
        Ok(())
    }

    /// Reads a database written by [`TeethDb::save`].
    ///
    /// # Errors
    /// The shared format's errors for a foreign, truncated or damaged file;
    /// [`Error::TeethDb`] for an `.imdb` file that is not a teeth database.
    pub fn open(path: impl AsRef<Path>) -> Result<TeethDb> {
        let path = path.as_ref();
        let db = Database::open(path)?;
        let json = db
            .description()
            .strip_prefix(DESCRIPTION_PREFIX)
            .ok_or_else(|| {
                bad(
                    path,
                    format!(
                        "an image database but not a teeth database (description {:?}, \
                     expected one starting with {DESCRIPTION_PREFIX:?})",
                        db.description().chars().take(60).collect::<String>()
                    ),
                )
            })?;
        let meta: TeethDbMeta = serde_json::from_str(json).map_err(|source| Error::Json {
            path: path.to_path_buf(),
            source,
        })?;
        let n = meta.openings.len();
        if db.len() != 2 + 2 * n {
            return Err(bad(
                path,
                format!(
                    "{} entries, expected {} for {n} images",
                    db.len(),
                    2 + 2 * n
                ),
            ));
        }
        let (w, h) = (meta.width, meta.height);
        let check = |i: usize, kind: LayerKind| -> Result<()> {
            let e = db.entry(i)?;
            if e.kind != kind || (e.width, e.height) != (w, h) {
                return Err(bad(
                    path,
                    format!(
                        "entry {i} is {} {}x{}, expected {} {w}x{h}",
                        e.kind.name(),
                        e.width,
                        e.height,
                        kind.name()
                    ),
                ));
            }
            Ok(())
        };
        check(0, LayerKind::LipRgb)?;
        check(1, LayerKind::LipRgb)?;
        let rgb = |i: usize| {
            RgbImage::from_raw(w, h, db.pixels(i)?.to_vec()).ok_or_else(|| bad(path, "crop size"))
        };
        let rgba = |i: usize| {
            RgbaImage::from_raw(w, h, db.pixels(i)?.to_vec()).ok_or_else(|| bad(path, "layer size"))
        };
        let source_crop = rgb(0)?;
        let classes_rgb = rgb(1)?;
        let classes =
            GrayImage::from_fn(w, h, |x, y| image::Luma([classes_rgb.get_pixel(x, y).0[0]]));
        let mut images = Vec::with_capacity(n);
        for (k, &d) in meta.openings.iter().enumerate() {
            let (iu, il) = (2 + 2 * k, 3 + 2 * k);
            check(iu, LayerKind::TeethUpperRgba)?;
            check(il, LayerKind::TeethLowerRgba)?;
            let e = db.entry(iu)?;
            let edge = |j: usize, fallback: Point| e.landmarks.get(j).copied().unwrap_or(fallback);
            let upper_edge = edge(0, meta.upper_edge);
            let lower_edge = edge(1, Point::new(meta.upper_edge.x, meta.upper_edge.y + d));
            let upper = rgba(iu)?;
            let lower = rgba(il)?;
            images.push(TeethImage {
                opening: d,
                upper_edge,
                lower_edge,
                upper,
                lower,
            });
        }
        Ok(TeethDb {
            meta,
            images,
            source_crop,
            classes,
        })
    }
}
