//! The on-disk image database shared by the teeth, tongue and lip databases
//! (METHOD 3.1, 3.2, 4.1).
//!
//! One database is one `.imdb` file: a checksummed header, the raw pixels of
//! every image (uncompressed, each image aligned to 64 bytes, the first on a
//! page boundary) and a metadata block describing every entry: its
//! [`LayerKind`], the person, the source video and frame, the syllable group
//! and the image's position in it, the teeth opening distance and landmarks in
//! crop coordinates. The byte layout is documented in [`format`](mod@format).
//!
//! ## Design
//!
//! * **Open is a memory map, never a decode.** [`Database::open`] maps the
//!   file (memmap2), checks the header checksum and the file length, and
//!   decodes only the small metadata block (checked against its own CRC).
//!   Pixels stay in the page cache and are returned as borrowed slices, so a
//!   2213-image 241x201 lip database opens in a few milliseconds and costs no
//!   process memory beyond the pages actually touched (the raw pixels at
//!   most; `benches/db_open.rs` measures it).
//! * **Per-image checksums are verified lazily**, on an image's first access
//!   (then remembered), or all at once by [`Database::verify`]. The
//!   trade-off against the 100 ms open budget: hashing all 320 MB of a
//!   2213-image lip database takes 40-90 ms even with the file in the page
//!   cache (`benches/db_open.rs` on a noisy 2-core machine: open 3-5 ms,
//!   open + verify 42-92 ms) and, on a cold cache, as long as reading 320 MB
//!   from disk, which alone can exceed the budget; and it would make every
//!   open touch every page. Verifying on first access costs 20-40 µs per
//!   241x201 RGB image, is paid only for
//!   images actually used, and still guarantees that no damaged image is
//!   ever returned. `innermouth db info --verify` runs the full check.
//! * **Streaming, atomic writing.** [`DbWriter`] writes each image as it is
//!   pushed (a builder never holds all images in RAM) under a temporary name
//!   through [`AtomicOutput`]; the metadata and the header are written by
//!   [`DbWriter::finish`], which syncs and renames.
//!   Any error (a full disk included) drops the writer, which removes the
//!   temporary file: a partial database never appears under the final name.
//!
//! Alternatives rejected: PNG per entry (decode at open or on access, costs
//! ~1 ms per image), a directory of files (not atomic, slow to open), JSON
//! metadata (3 MB of landmarks for a lip database, slower to parse than the
//! fixed binary records).

#![allow(unsafe_code)] // one memory map in `Database::open`, see the SAFETY note there

pub mod capture;
pub mod format;
pub mod lips;
pub mod sheet;

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU8, Ordering};

use image::{ImageBuffer, Rgb, Rgba};

use crate::error::{Error, Result};
use crate::output::AtomicOutput;
use crate::raster::{Point, RgbImage, RgbaImage};

use format::{Header, Placement};

/// Every database crop is a mouth crop of the working scale (METHOD 3.1:
/// "cropped to 241x201 px").
pub use crate::face::mouth::{CROP_HEIGHT, CROP_WIDTH};

/// What one database image is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum LayerKind {
    /// An RGB mouth crop of the lip database (METHOD 3.2).
    LipRgb,
    /// An RGBA upper-teeth layer of the teeth database (METHOD 4.1).
    TeethUpperRgba,
    /// An RGBA lower-teeth layer of the teeth database (METHOD 4.1).
    TeethLowerRgba,
    /// An RGBA tongue layer of the tongue database, teeth removed (METHOD 3.1).
    TongueRgba,
}

impl LayerKind {
    /// All kinds, in code order.
    pub const ALL: [LayerKind; 4] = [
        LayerKind::LipRgb,
        LayerKind::TeethUpperRgba,
        LayerKind::TeethLowerRgba,
        LayerKind::TongueRgba,
    ];

    /// Bytes per pixel: 3 for RGB, 4 for RGBA.
    #[must_use]
    pub const fn channels(self) -> usize {
        match self {
            LayerKind::LipRgb => 3,
            _ => 4,
        }
    }

    /// A short human name ("lip-rgb", "teeth-upper-rgba", ...).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            LayerKind::LipRgb => "lip-rgb",
            LayerKind::TeethUpperRgba => "teeth-upper-rgba",
            LayerKind::TeethLowerRgba => "teeth-lower-rgba",
            LayerKind::TongueRgba => "tongue-rgba",
        }
    }

    fn code(self) -> u8 {
        match self {
            LayerKind::LipRgb => 1,
            LayerKind::TeethUpperRgba => 2,
            LayerKind::TeethLowerRgba => 3,
            LayerKind::TongueRgba => 4,
        }
    }

    fn from_code(code: u8) -> Option<Self> {
        LayerKind::ALL.into_iter().find(|k| k.code() == code)
    }
}

/// The video frame a database image was cut from.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SourceFrame {
    /// The video (file name or other identifier).
    pub video: String,
    /// 0-based frame index in that video.
    pub frame: u32,
}

/// The metadata of one database image.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Entry {
    /// What the image is; fixes its channel count.
    pub kind: LayerKind,
    /// Image width in px.
    pub width: u32,
    /// Image height in px.
    pub height: u32,
    /// Whose mouth it is ("builtin" for the procedural tongue).
    pub person: String,
    /// Where it was cut from, if from a video.
    pub source: Option<SourceFrame>,
    /// Syllable group, e.g. `D,A(te),B(ta)` (tongue databases).
    pub group: Option<String>,
    /// Position of the image within its group's sequence, from 0.
    pub group_index: Option<u32>,
    /// Teeth opening distance in px (teeth databases, METHOD 4.1).
    pub opening_px: Option<f32>,
    /// Facial landmarks in crop coordinates (may be empty).
    pub landmarks: Vec<Point>,
}

impl Entry {
    /// An entry of `kind` with the standard 241x201 crop size and no
    /// optional fields set.
    #[must_use]
    pub fn new(kind: LayerKind, person: impl Into<String>) -> Self {
        Entry {
            kind,
            width: CROP_WIDTH,
            height: CROP_HEIGHT,
            person: person.into(),
            source: None,
            group: None,
            group_index: None,
            opening_px: None,
            landmarks: Vec::new(),
        }
    }

    /// Number of pixel bytes of this entry's image.
    #[must_use]
    pub fn image_len(&self) -> u64 {
        format::image_len(self.kind, self.width, self.height)
    }
}

/// What a finished write produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DbSummary {
    /// Number of entries written.
    pub entries: usize,
    /// Total file size in bytes.
    pub file_len: u64,
}

/// Streams a database to disk, one image at a time.
///
/// `DbWriter::create` writes to a file atomically; [`DbWriter::from_writer`]
/// writes to any seekable sink (used to test failing disks).
#[derive(Debug)]
pub struct DbWriter<W: Write + Seek = BufWriter<File>> {
    sink: W,
    output: Option<AtomicOutput>,
    name: PathBuf,
    pos: u64,
    description: String,
    entries: Vec<(Entry, Placement)>,
}

impl DbWriter<BufWriter<File>> {
    /// Starts writing the database `path` (under a temporary name until
    /// [`finish`](Self::finish)). `description` is free text stored in the
    /// file (what built it, with which parameters).
    pub fn create(path: impl AsRef<Path>, description: &str) -> Result<Self> {
        let output = AtomicOutput::new(path.as_ref())?;
        let file = output.create_file()?;
        // errors name the file the user asked for, not the temporary name
        let name = output.final_path().to_path_buf();
        let mut w =
            DbWriter::from_writer(BufWriter::with_capacity(1 << 20, file), name, description)?;
        w.output = Some(output);
        Ok(w)
    }

    /// Writes the metadata and header, syncs and renames the file into
    /// place.
    pub fn finish(mut self) -> Result<DbSummary> {
        // Owned here, so that any error below drops it and removes the
        // temporary file.
        let output = self.output.take();
        let name = self.name.clone();
        let (sink, summary) = self.finish_into_inner()?;
        let file = sink
            .into_inner()
            .map_err(|e| Error::io("writing", &name, e.into_error()))?;
        file.sync_all()
            .map_err(|e| Error::io("syncing", &name, e))?;
        drop(file);
        output.expect("create() always sets the output").commit()?;
        Ok(summary)
    }
}

impl<W: Write + Seek> DbWriter<W> {
    /// Starts writing a database into `sink`; `name` is used in error
    /// messages.
    pub fn from_writer(mut sink: W, name: impl Into<PathBuf>, description: &str) -> Result<Self> {
        let name = name.into();
        // Placeholder header and padding up to the first image; the real
        // header is written by `finish`.
        let zeros = vec![0u8; format::DATA_OFFSET as usize];
        sink.write_all(&zeros)
            .map_err(|e| Error::io("writing", &name, e))?;
        Ok(DbWriter {
            sink,
            output: None,
            name,
            pos: format::DATA_OFFSET,
            description: description.to_owned(),
            entries: Vec::new(),
        })
    }

    /// Number of entries pushed so far.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no entry was pushed yet.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Appends one image: `pixels` are rows top to bottom, packed RGB or
    /// RGBA as `entry.kind` says.
    pub fn push(&mut self, entry: Entry, pixels: &[u8]) -> Result<()> {
        if entry.width == 0
            || entry.height == 0
            || entry.width > format::MAX_SIDE
            || entry.height > format::MAX_SIDE
        {
            return Err(Error::Invalid {
                what: "database image size",
                value: format!("{}x{}", entry.width, entry.height),
                expected: format!("1..={} px per side", format::MAX_SIDE),
            });
        }
        if pixels.len() as u64 != entry.image_len() {
            return Err(Error::Invalid {
                what: "database image byte length",
                value: pixels.len().to_string(),
                expected: format!(
                    "{} ({}x{} {})",
                    entry.image_len(),
                    entry.width,
                    entry.height,
                    entry.kind.name()
                ),
            });
        }
        if entry.landmarks.len() > format::MAX_LANDMARKS as usize {
            return Err(Error::Invalid {
                what: "landmark count",
                value: entry.landmarks.len().to_string(),
                expected: format!("at most {}", format::MAX_LANDMARKS),
            });
        }
        if self.entries.len() == u32::MAX as usize {
            return Err(Error::Invalid {
                what: "database entry count",
                value: self.entries.len().to_string(),
                expected: "fewer than 2^32 entries".into(),
            });
        }
        let offset = format::align_up(self.pos);
        let pad = (offset - self.pos) as usize;
        self.write(&[0u8; format::IMAGE_ALIGN as usize][..pad])?;
        self.write(pixels)?;
        let crc = crc32fast::hash(pixels);
        self.entries.push((entry, Placement { offset, crc }));
        Ok(())
    }

    /// Appends an RGB image as a [`LayerKind::LipRgb`]-style entry; the
    /// entry's size is taken from the image.
    pub fn push_rgb(&mut self, mut entry: Entry, img: &RgbImage) -> Result<()> {
        entry.width = img.width();
        entry.height = img.height();
        self.push(entry, img.as_raw())
    }

    /// Appends an RGBA image; the entry's size is taken from the image.
    pub fn push_rgba(&mut self, mut entry: Entry, img: &RgbaImage) -> Result<()> {
        entry.width = img.width();
        entry.height = img.height();
        self.push(entry, img.as_raw())
    }

    fn write(&mut self, bytes: &[u8]) -> Result<()> {
        self.sink
            .write_all(bytes)
            .map_err(|e| Error::io("writing", &self.name, e))?;
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Writes the metadata and the header and returns the sink, flushed.
    pub fn finish_into_inner(mut self) -> Result<(W, DbSummary)> {
        let meta = format::encode_meta(&self.description, &self.entries);
        let meta_offset = self.pos;
        self.write(&meta)?;
        let header = Header {
            entry_count: self.entries.len() as u32,
            meta_offset,
            meta_len: meta.len() as u64,
            file_len: self.pos,
            meta_crc: crc32fast::hash(&meta),
        };
        let name = self.name.clone();
        let io = |e| Error::io("writing", &name, e);
        self.sink.seek(SeekFrom::Start(0)).map_err(io)?;
        self.sink.write_all(&header.encode()).map_err(io)?;
        self.sink.flush().map_err(io)?;
        let summary = DbSummary {
            entries: self.entries.len(),
            file_len: header.file_len,
        };
        Ok((self.sink, summary))
    }
}

/// An open, memory-mapped database.
#[derive(Debug)]
pub struct Database {
    path: PathBuf,
    map: Bytes,
    description: String,
    entries: Vec<Entry>,
    placements: Vec<Placement>,
    /// Per image: 0 = not checked yet, 1 = checksum good, 2 = bad.
    checked: Vec<AtomicU8>,
}

/// A database's bytes: the file mapped, or bytes held in memory
/// ([`Database::from_bytes`]).
#[derive(Debug)]
enum Bytes {
    Mapped(memmap2::Mmap),
    Held(Vec<u8>),
}

impl std::ops::Deref for Bytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Bytes::Mapped(m) => m,
            Bytes::Held(v) => v,
        }
    }
}

const UNCHECKED: u8 = 0;
const GOOD: u8 = 1;
const BAD: u8 = 2;

impl Database {
    /// Opens and checks a database: header checksum, file length, metadata
    /// checksum and structure. Pixels are neither read nor decoded; each
    /// image's checksum is verified on its first access (see the module
    /// docs).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = File::open(&path).map_err(|e| Error::io("opening", &path, e))?;
        let len = file
            .metadata()
            .map_err(|e| Error::io("reading metadata of", &path, e))?
            .len();
        if len < format::HEADER_LEN as u64 {
            // Too short to map usefully; read it to give the precise error.
            let bytes = std::fs::read(&path).map_err(|e| Error::io("reading", &path, e))?;
            Header::decode(&path, &bytes)?;
            return Err(Error::DbFormat {
                path,
                what: format!("truncated: {} bytes", bytes.len()),
            });
        }
        // SAFETY: the map is read-only and private to this process. Another
        // process truncating or rewriting the file while it is mapped could
        // change the bytes under us (or raise SIGBUS); the crate never
        // modifies a database in place (writers go to a new file and rename
        // it), which is the documented contract for .imdb files. All bytes
        // read through the map are bounds-checked and checksummed before use.
        let map =
            unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io("mapping", &path, e))?;
        Self::parse(path, Bytes::Mapped(map))
    }

    /// A database from bytes held in memory, checked as [`Database::open`]
    /// checks a file; `path` names it in errors. For databases that are not
    /// files (received over a network, embedded) and for the fuzz target.
    pub fn from_bytes(path: impl AsRef<Path>, bytes: Vec<u8>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        if bytes.len() < format::HEADER_LEN {
            Header::decode(&path, &bytes)?;
            return Err(Error::DbFormat {
                path,
                what: format!("truncated: {} bytes", bytes.len()),
            });
        }
        Self::parse(path, Bytes::Held(bytes))
    }

    fn parse(path: PathBuf, map: Bytes) -> Result<Self> {
        let header = Header::decode(&path, &map)?;
        let meta_bytes =
            &map[header.meta_offset as usize..(header.meta_offset + header.meta_len) as usize];
        let computed = crc32fast::hash(meta_bytes);
        if computed != header.meta_crc {
            return Err(Error::DbChecksum {
                path,
                part: "metadata".into(),
                stored: header.meta_crc,
                computed,
            });
        }
        let meta = format::decode_meta(&path, &header, meta_bytes)?;
        let (entries, placements): (Vec<_>, Vec<_>) = meta.entries.into_iter().unzip();
        let checked = entries.iter().map(|_| AtomicU8::new(UNCHECKED)).collect();
        Ok(Database {
            path,
            map,
            description: meta.description,
            entries,
            placements,
            checked,
        })
    }

    /// The file this database was opened from.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The free-text description stored by the builder.
    #[must_use]
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Number of entries.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the database has no entries.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// File size in bytes.
    #[must_use]
    pub fn file_len(&self) -> u64 {
        self.map.len() as u64
    }

    /// All entries' metadata, in file order.
    #[must_use]
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The metadata of entry `i`.
    pub fn entry(&self, i: usize) -> Result<&Entry> {
        self.entries.get(i).ok_or_else(|| self.out_of_range(i))
    }

    fn out_of_range(&self, i: usize) -> Error {
        Error::Invalid {
            what: "database entry index",
            value: i.to_string(),
            expected: format!("0..{} in {}", self.len(), self.path.display()),
        }
    }

    /// The raw pixels of entry `i` (packed RGB or RGBA as its kind says),
    /// borrowed from the map. The image's checksum is verified on first
    /// access; a damaged image is an error, never returned.
    pub fn pixels(&self, i: usize) -> Result<&[u8]> {
        let entry = self.entry(i)?;
        let p = self.placements[i];
        let start = p.offset as usize;
        let bytes = &self.map[start..start + entry.image_len() as usize];
        match self.checked[i].load(Ordering::Acquire) {
            GOOD => Ok(bytes),
            state => {
                let computed = crc32fast::hash(bytes);
                if state == UNCHECKED {
                    let new = if computed == p.crc { GOOD } else { BAD };
                    self.checked[i].store(new, Ordering::Release);
                }
                if computed == p.crc {
                    Ok(bytes)
                } else {
                    Err(Error::DbChecksum {
                        path: self.path.clone(),
                        part: format!("image {i}"),
                        stored: p.crc,
                        computed,
                    })
                }
            }
        }
    }

    /// Entry `i` as a borrowed RGB image; an error if it is not RGB.
    pub fn rgb(&self, i: usize) -> Result<ImageBuffer<Rgb<u8>, &[u8]>> {
        let e = self.entry(i)?;
        self.expect_channels(i, e, 3)?;
        let px = self.pixels(i)?;
        Ok(ImageBuffer::from_raw(e.width, e.height, px).expect("length checked at open"))
    }

    /// Entry `i` as a borrowed RGBA image; an error if it is not RGBA.
    pub fn rgba(&self, i: usize) -> Result<ImageBuffer<Rgba<u8>, &[u8]>> {
        let e = self.entry(i)?;
        self.expect_channels(i, e, 4)?;
        let px = self.pixels(i)?;
        Ok(ImageBuffer::from_raw(e.width, e.height, px).expect("length checked at open"))
    }

    /// Entry `i` copied into an owned RGBA image (RGB entries become opaque).
    pub fn to_rgba(&self, i: usize) -> Result<RgbaImage> {
        let e = self.entry(i)?;
        let px = self.pixels(i)?;
        Ok(match e.kind.channels() {
            4 => RgbaImage::from_raw(e.width, e.height, px.to_vec()).expect("length checked"),
            _ => {
                let mut out = Vec::with_capacity(px.len() / 3 * 4);
                for c in px.chunks_exact(3) {
                    out.extend_from_slice(&[c[0], c[1], c[2], 255]);
                }
                RgbaImage::from_raw(e.width, e.height, out).expect("length checked")
            }
        })
    }

    fn expect_channels(&self, i: usize, e: &Entry, channels: usize) -> Result<()> {
        if e.kind.channels() == channels {
            Ok(())
        } else {
            Err(Error::Invalid {
                what: "database entry kind",
                value: format!("entry {i} of {} is {}", self.path.display(), e.kind.name()),
                expected: format!("an image with {channels} channels"),
            })
        }
    }

    /// Verifies every image's checksum now (reads the whole file); the first
    /// damaged image is the error.
    pub fn verify(&self) -> Result<()> {
        for i in 0..self.len() {
            self.pixels(i)?;
        }
        Ok(())
    }

    /// Counts and sizes for `innermouth db info`.
    #[must_use]
    pub fn stats(&self) -> DbStats {
        let mut persons: Vec<(String, usize)> = Vec::new();
        let mut kinds: Vec<(LayerKind, usize)> = Vec::new();
        let mut groups: Vec<String> = Vec::new();
        let mut pixel_bytes = 0;
        for e in &self.entries {
            match persons.iter_mut().find(|(p, _)| *p == e.person) {
                Some((_, n)) => *n += 1,
                None => persons.push((e.person.clone(), 1)),
            }
            match kinds.iter_mut().find(|(k, _)| *k == e.kind) {
                Some((_, n)) => *n += 1,
                None => kinds.push((e.kind, 1)),
            }
            if let Some(g) = &e.group {
                if groups.last() != Some(g) && !groups.contains(g) {
                    groups.push(g.clone());
                }
            }
            pixel_bytes += e.image_len();
        }
        let mut sizes: Vec<(u32, u32)> = self.entries.iter().map(|e| (e.width, e.height)).collect();
        sizes.sort_unstable();
        sizes.dedup();
        DbStats {
            entries: self.len(),
            file_len: self.file_len(),
            pixel_bytes,
            persons,
            kinds,
            groups,
            sizes,
        }
    }
}

/// Counts and sizes of a database.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DbStats {
    /// Number of entries.
    pub entries: usize,
    /// File size in bytes.
    pub file_len: u64,
    /// Bytes of raw pixels.
    pub pixel_bytes: u64,
    /// Persons with their entry counts, in first-seen order.
    pub persons: Vec<(String, usize)>,
    /// Layer kinds with their entry counts.
    pub kinds: Vec<(LayerKind, usize)>,
    /// Distinct syllable groups, in first-seen order.
    pub groups: Vec<String>,
    /// Distinct image sizes (width, height).
    pub sizes: Vec<(u32, u32)>,
}
