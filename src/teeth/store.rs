//! Saving and opening a [`TeethDb`]: an interim single-file format.
//!
//! All storage goes through [`TeethDb::save`] and [`TeethDb::open`], so the
//! crate's shared database format can replace this one in this file alone.
//!
//! # Layout (version 1, little-endian)
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `IMTEETH1` |
//! | 4 | format version, `u32` = 1 |
//! | 8 | JSON length `n`, `u64` |
//! | n | [`TeethDbMeta`] as UTF-8 JSON |
//! | w*h*3 | the source mouth crop, RGB |
//! | w*h | the class map ([`super::segment::MouthClass`] codes) |
//! | per image, w*h*4 twice | upper then lower layer, straight-alpha RGBA |
//!
//! The per-image edge points are derived from the metadata (the upper edge
//! is fixed, the lower edge sits `openings[i]` below it), so they are not
//! stored twice. The file is written atomically ([`AtomicOutput`]).

use std::io::{Read, Write};
use std::path::Path;

use crate::error::{Error, Result};
use crate::output::AtomicOutput;
use crate::raster::{GrayImage, Point, RgbImage, RgbaImage};

use super::db::{TeethDb, TeethDbMeta, TeethImage};

/// The file's first 8 bytes.
pub const MAGIC: &[u8; 8] = b"IMTEETH1";
/// The format version this code writes and reads.
pub const VERSION: u32 = 1;
/// Largest crop side accepted when reading (px), against damaged headers.
const MAX_SIDE: u32 = 8192;

fn bad(path: &Path, what: impl Into<String>) -> Error {
    Error::TeethDb {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

impl TeethDb {
    /// Writes the database to `path` (atomically).
    ///
    /// # Errors
    /// I/O errors, naming `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let out = AtomicOutput::new(path)?;
        let file = out.create_file()?;
        let mut w = std::io::BufWriter::new(file);
        let json = serde_json::to_vec(&self.meta).map_err(|source| Error::Json {
            path: path.to_path_buf(),
            source,
        })?;
        let io = |e| Error::io("writing", path, e);
        w.write_all(MAGIC).map_err(io)?;
        w.write_all(&VERSION.to_le_bytes()).map_err(io)?;
        w.write_all(&(json.len() as u64).to_le_bytes())
            .map_err(io)?;
        w.write_all(&json).map_err(io)?;
        w.write_all(self.source_crop.as_raw()).map_err(io)?;
        w.write_all(self.classes.as_raw()).map_err(io)?;
        for im in &self.images {
            w.write_all(im.upper.as_raw()).map_err(io)?;
            w.write_all(im.lower.as_raw()).map_err(io)?;
        }
        let f = w
            .into_inner()
            .map_err(|e| Error::io("writing", path, e.into_error()))?;
        f.sync_all().map_err(io)?;
        drop(f);
        out.commit()
    }

    /// Reads a database written by [`TeethDb::save`].
    ///
    /// # Errors
    /// [`Error::TeethDb`] for a file of another format, another version, or
    /// damaged or truncated content; I/O errors naming `path`.
    pub fn open(path: impl AsRef<Path>) -> Result<TeethDb> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Error::io("reading", path, e))?;
        Self::from_bytes(path, &bytes)
    }

    fn from_bytes(path: &Path, bytes: &[u8]) -> Result<TeethDb> {
        let mut r = bytes;
        let mut magic = [0u8; 8];
        r.read_exact(&mut magic).map_err(|_| {
            bad(
                path,
                format!("{} bytes: too short for a header", bytes.len()),
            )
        })?;
        if &magic != MAGIC {
            return Err(bad(
                path,
                format!(
                    "starts with {magic:02x?}, expected the magic {:?}",
                    "IMTEETH1"
                ),
            ));
        }
        let mut v = [0u8; 4];
        r.read_exact(&mut v)
            .map_err(|_| bad(path, "truncated header (version)"))?;
        let version = u32::from_le_bytes(v);
        if version != VERSION {
            return Err(bad(
                path,
                format!("format version {version}, expected {VERSION}"),
            ));
        }
        let mut n = [0u8; 8];
        r.read_exact(&mut n)
            .map_err(|_| bad(path, "truncated header (metadata length)"))?;
        let n = u64::from_le_bytes(n);
        if n > r.len() as u64 {
            return Err(bad(
                path,
                format!("metadata length {n} exceeds the {} bytes left", r.len()),
            ));
        }
        let (json, rest) = r.split_at(n as usize);
        let meta: TeethDbMeta = serde_json::from_slice(json).map_err(|source| Error::Json {
            path: path.to_path_buf(),
            source,
        })?;
        let (w, h) = (meta.width, meta.height);
        if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
            return Err(bad(
                path,
                format!("crop size {w}x{h}, expected 1..={MAX_SIDE} px per side"),
            ));
        }
        let px = w as usize * h as usize;
        let need = px * 4 + px * 8 * meta.openings.len();
        if rest.len() != need {
            return Err(bad(
                path,
                format!(
                    "{} bytes of pixels, expected {need} for {} images of {w}x{h}",
                    rest.len(),
                    meta.openings.len()
                ),
            ));
        }
        let (crop, rest) = rest.split_at(px * 3);
        let (classes, mut rest) = rest.split_at(px);
        let source_crop =
            RgbImage::from_raw(w, h, crop.to_vec()).ok_or_else(|| bad(path, "source crop size"))?;
        let classes = GrayImage::from_raw(w, h, classes.to_vec())
            .ok_or_else(|| bad(path, "class map size"))?;
        let mut images = Vec::with_capacity(meta.openings.len());
        for &d in &meta.openings {
            let (u, r2) = rest.split_at(px * 4);
            let (l, r3) = r2.split_at(px * 4);
            rest = r3;
            images.push(TeethImage {
                opening: d,
                upper_edge: meta.upper_edge,
                lower_edge: Point::new(meta.upper_edge.x, meta.upper_edge.y + d),
                upper: RgbaImage::from_raw(w, h, u.to_vec())
                    .ok_or_else(|| bad(path, "upper layer size"))?,
                lower: RgbaImage::from_raw(w, h, l.to_vec())
                    .ok_or_else(|| bad(path, "lower layer size"))?,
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
