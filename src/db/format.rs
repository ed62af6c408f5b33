//! The byte layout of an `.imdb` file: header and metadata encoding.
//!
//! All integers are little-endian.
//!
//! ```text
//! offset 0     header (64 bytes)
//!                0  magic  89 'I' 'M' 'D' 'B' 0d 0a 1a
//!                8  u32 format version (1)
//!               12  u32 header length (64)
//!               16  u32 entry count
//!               20  u32 image alignment (64)
//!               24  u64 offset of the first image (4096)
//!               32  u64 metadata offset
//!               40  u64 metadata length
//!               48  u64 total file length
//!               56  u32 CRC-32 of the metadata
//!               60  u32 CRC-32 of header bytes 0..60
//! offset 4096  images, each at a multiple of 64, rows top to bottom,
//!              pixels packed (RGB or RGBA, 8 bits per channel), no padding
//!              inside an image
//! then         metadata:
//!                u32 len + UTF-8    description of the database
//!                u32 n, n x (u32 len + UTF-8)   string table
//!                entry count x entry record:
//!                  u8 layer kind, 3 reserved zero bytes
//!                  u32 width, u32 height
//!                  u32 person (string index)
//!                  u32 source video (string index or NONE)
//!                  u32 source frame (or NONE)
//!                  u32 syllable group (string index or NONE)
//!                  u32 index of the image within its group (or NONE)
//!                  f32 teeth opening distance in px (NaN = none)
//!                  u64 image offset
//!                  u32 CRC-32 of the image bytes
//!                  u32 landmark count, then count x (f32 x, f32 y)
//! ```
//!
//! The metadata sits after the images so that a writer can stream images to
//! disk without knowing them all in advance; the header, written last, says
//! where it is. The magic's bytes follow PNG's idea: a high byte, CR LF and
//! ^Z catch files mangled by text-mode transfers.

use std::path::Path;

use crate::error::{Error, Result};
use crate::raster::Point;

use super::{Entry, LayerKind, SourceFrame};

/// The file's first eight bytes.
pub const MAGIC: [u8; 8] = [0x89, b'I', b'M', b'D', b'B', 0x0d, 0x0a, 0x1a];
/// The format version this crate writes and reads.
pub const VERSION: u32 = 1;
/// Length of the fixed header.
pub const HEADER_LEN: usize = 64;
/// Every image starts at a multiple of this many bytes (a cache line).
pub const IMAGE_ALIGN: u64 = 64;
/// Offset of the first image: one page, so images are page-aligned in the map.
pub const DATA_OFFSET: u64 = 4096;
/// "No value" for optional u32 fields.
pub const NONE: u32 = u32::MAX;
/// Largest width or height accepted for one image.
pub const MAX_SIDE: u32 = 16_384;
/// Largest number of landmarks accepted for one entry.
pub const MAX_LANDMARKS: u32 = 1024;

/// The decoded fixed header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// Number of entries.
    pub entry_count: u32,
    /// Offset of the metadata block.
    pub meta_offset: u64,
    /// Length of the metadata block.
    pub meta_len: u64,
    /// Total file length.
    pub file_len: u64,
    /// CRC-32 of the metadata block.
    pub meta_crc: u32,
}

impl Header {
    /// Encodes the header, including its own checksum.
    #[must_use]
    pub fn encode(&self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        b[0..8].copy_from_slice(&MAGIC);
        b[8..12].copy_from_slice(&VERSION.to_le_bytes());
        b[12..16].copy_from_slice(&(HEADER_LEN as u32).to_le_bytes());
        b[16..20].copy_from_slice(&self.entry_count.to_le_bytes());
        b[20..24].copy_from_slice(&(IMAGE_ALIGN as u32).to_le_bytes());
        b[24..32].copy_from_slice(&DATA_OFFSET.to_le_bytes());
        b[32..40].copy_from_slice(&self.meta_offset.to_le_bytes());
        b[40..48].copy_from_slice(&self.meta_len.to_le_bytes());
        b[48..56].copy_from_slice(&self.file_len.to_le_bytes());
        b[56..60].copy_from_slice(&self.meta_crc.to_le_bytes());
        let crc = crc32fast::hash(&b[0..60]);
        b[60..64].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Decodes and checks the header at the start of `bytes` (the whole file).
    pub fn decode(path: &Path, bytes: &[u8]) -> Result<Header> {
        let fmt = |what: String| Error::DbFormat {
            path: path.to_path_buf(),
            what,
        };
        if bytes.len() < MAGIC.len() || bytes[0..8] != MAGIC {
            return Err(fmt(format!(
                "not an innermouth database (the file does not start with the \
                 .imdb magic bytes; {} bytes long)",
                bytes.len()
            )));
        }
        if bytes.len() < HEADER_LEN {
            return Err(fmt(format!(
                "truncated: {} bytes, shorter than the {HEADER_LEN}-byte header",
                bytes.len()
            )));
        }
        let h = &bytes[..HEADER_LEN];
        let version = u32_at(h, 8);
        if version != VERSION {
            return Err(fmt(format!(
                "format version {version} (this build reads version {VERSION})"
            )));
        }
        let stored = u32_at(h, 60);
        let computed = crc32fast::hash(&h[0..60]);
        if stored != computed {
            return Err(Error::DbChecksum {
                path: path.to_path_buf(),
                part: "header".into(),
                stored,
                computed,
            });
        }
        let header_len = u32_at(h, 12);
        let align = u32_at(h, 20);
        let data_offset = u64_at(h, 24);
        if header_len as usize != HEADER_LEN
            || u64::from(align) != IMAGE_ALIGN
            || data_offset != DATA_OFFSET
        {
            return Err(fmt(format!(
                "header length {header_len}, alignment {align}, data offset {data_offset} \
                 (expected {HEADER_LEN}, {IMAGE_ALIGN}, {DATA_OFFSET})"
            )));
        }
        let header = Header {
            entry_count: u32_at(h, 16),
            meta_offset: u64_at(h, 32),
            meta_len: u64_at(h, 40),
            file_len: u64_at(h, 48),
            meta_crc: u32_at(h, 56),
        };
        let actual = bytes.len() as u64;
        if header.file_len != actual {
            let what = if actual < header.file_len {
                "truncated"
            } else {
                "has trailing bytes"
            };
            return Err(fmt(format!(
                "{what}: {actual} bytes on disk, the header says {}",
                header.file_len
            )));
        }
        if header.meta_offset < DATA_OFFSET
            || header.meta_offset.checked_add(header.meta_len) != Some(header.file_len)
        {
            return Err(fmt(format!(
                "metadata at {}..+{} does not end the {}-byte file",
                header.meta_offset, header.meta_len, header.file_len
            )));
        }
        Ok(header)
    }
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

/// Where an entry's pixels are and their checksum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Placement {
    /// Byte offset of the image in the file.
    pub offset: u64,
    /// CRC-32 of the image bytes.
    pub crc: u32,
}

/// Number of pixel bytes of an entry.
#[must_use]
pub fn image_len(kind: LayerKind, width: u32, height: u32) -> u64 {
    u64::from(width) * u64::from(height) * kind.channels() as u64
}

/// Rounds `pos` up to the image alignment.
#[must_use]
pub fn align_up(pos: u64) -> u64 {
    pos.div_ceil(IMAGE_ALIGN) * IMAGE_ALIGN
}

/// Deduplicating string table for the metadata block.
#[derive(Debug, Default)]
pub struct StringTable {
    strings: Vec<String>,
    index: std::collections::HashMap<String, u32>,
}

impl StringTable {
    /// The index of `s`, adding it if new.
    pub fn intern(&mut self, s: &str) -> u32 {
        if let Some(&i) = self.index.get(s) {
            return i;
        }
        let i = self.strings.len() as u32;
        self.strings.push(s.to_owned());
        self.index.insert(s.to_owned(), i);
        i
    }
}

/// Encodes the metadata block.
#[must_use]
pub fn encode_meta(description: &str, entries: &[(Entry, Placement)]) -> Vec<u8> {
    let mut table = StringTable::default();
    let mut recs = Vec::with_capacity(entries.len() * 64);
    for (e, p) in entries {
        recs.push(e.kind.code());
        recs.extend_from_slice(&[0, 0, 0]);
        put_u32(&mut recs, e.width);
        put_u32(&mut recs, e.height);
        put_u32(&mut recs, table.intern(&e.person));
        match &e.source {
            Some(s) => {
                put_u32(&mut recs, table.intern(&s.video));
                put_u32(&mut recs, s.frame);
            }
            None => {
                put_u32(&mut recs, NONE);
                put_u32(&mut recs, NONE);
            }
        }
        put_u32(
            &mut recs,
            e.group.as_deref().map_or(NONE, |g| table.intern(g)),
        );
        put_u32(&mut recs, e.group_index.unwrap_or(NONE));
        recs.extend_from_slice(&e.opening_px.unwrap_or(f32::NAN).to_le_bytes());
        recs.extend_from_slice(&p.offset.to_le_bytes());
        put_u32(&mut recs, p.crc);
        put_u32(&mut recs, e.landmarks.len() as u32);
        for l in &e.landmarks {
            recs.extend_from_slice(&l.x.to_le_bytes());
            recs.extend_from_slice(&l.y.to_le_bytes());
        }
    }
    let mut out = Vec::with_capacity(recs.len() + 4096);
    put_str(&mut out, description);
    put_u32(&mut out, table.strings.len() as u32);
    for s in &table.strings {
        put_str(&mut out, s);
    }
    out.extend_from_slice(&recs);
    out
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    put_u32(out, s.len() as u32);
    out.extend_from_slice(s.as_bytes());
}

/// A bounds-checked little-endian reader over the metadata block.
struct Cursor<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn err(&self, what: impl std::fmt::Display) -> Error {
        Error::DbFormat {
            path: self.path.to_path_buf(),
            what: format!("metadata byte {}: {what}", self.pos),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        if self.bytes.len() - self.pos < n {
            return Err(self.err(format!(
                "needs {n} more bytes, {} left",
                self.bytes.len() - self.pos
            )));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }

    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }

    fn f32(&mut self) -> Result<f32> {
        Ok(f32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }

    fn string(&mut self) -> Result<String> {
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        std::str::from_utf8(b)
            .map(str::to_owned)
            .map_err(|e| self.err(format!("string is not UTF-8 ({e})")))
    }
}

/// The decoded metadata block.
#[derive(Debug)]
pub struct Meta {
    /// Free text describing the database.
    pub description: String,
    /// The entries with their placements, in file order.
    pub entries: Vec<(Entry, Placement)>,
}

/// Decodes and checks the metadata block against the header.
pub fn decode_meta(path: &Path, header: &Header, bytes: &[u8]) -> Result<Meta> {
    let mut c = Cursor {
        path,
        bytes,
        pos: 0,
    };
    let description = c.string()?;
    let n_strings = c.u32()? as usize;
    if n_strings > bytes.len() / 4 {
        return Err(c.err(format!("{n_strings} strings cannot fit")));
    }
    let mut strings = Vec::with_capacity(n_strings);
    for _ in 0..n_strings {
        strings.push(c.string()?);
    }
    let string = |c: &Cursor, i: u32| -> Result<String> {
        strings
            .get(i as usize)
            .cloned()
            .ok_or_else(|| c.err(format!("string index {i} (table has {n_strings})")))
    };
    let n = header.entry_count as usize;
    if n > bytes.len() / 48 {
        return Err(c.err(format!("{n} entries cannot fit")));
    }
    let mut entries = Vec::with_capacity(n);
    let mut next_free = DATA_OFFSET;
    for i in 0..n {
        let code = c.u8()?;
        let kind = LayerKind::from_code(code)
            .ok_or_else(|| c.err(format!("entry {i}: unknown layer kind {code}")))?;
        c.take(3)?;
        let width = c.u32()?;
        let height = c.u32()?;
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(c.err(format!(
                "entry {i}: image size {width}x{height} (expected 1..={MAX_SIDE} per side)"
            )));
        }
        let person = c.u32()?;
        let person = string(&c, person)?;
        let video = c.u32()?;
        let frame = c.u32()?;
        let source = if video == NONE {
            None
        } else {
            Some(SourceFrame {
                video: string(&c, video)?,
                frame,
            })
        };
        let group = match c.u32()? {
            NONE => None,
            g => Some(string(&c, g)?),
        };
        let group_index = match c.u32()? {
            NONE => None,
            g => Some(g),
        };
        let opening = c.f32()?;
        let opening_px = (!opening.is_nan()).then_some(opening);
        let offset = c.u64()?;
        let crc = c.u32()?;
        let n_lm = c.u32()?;
        if n_lm > MAX_LANDMARKS {
            return Err(c.err(format!(
                "entry {i}: {n_lm} landmarks (expected at most {MAX_LANDMARKS})"
            )));
        }
        let mut landmarks = Vec::with_capacity(n_lm as usize);
        for _ in 0..n_lm {
            let x = c.f32()?;
            let y = c.f32()?;
            landmarks.push(Point::new(x, y));
        }
        let len = image_len(kind, width, height);
        if offset % IMAGE_ALIGN != 0
            || offset < next_free
            || offset
                .checked_add(len)
                .map_or(true, |end| end > header.meta_offset)
        {
            return Err(Error::DbFormat {
                path: path.to_path_buf(),
                what: format!(
                    "entry {i}: image at {offset}..+{len} is misaligned, overlaps the \
                     previous image (ends {next_free}) or runs past the image area (ends {})",
                    header.meta_offset
                ),
            });
        }
        next_free = offset + len;
        entries.push((
            Entry {
                kind,
                width,
                height,
                person,
                source,
                group,
                group_index,
                opening_px,
                landmarks,
            },
            Placement { offset, crc },
        ));
    }
    if c.pos != bytes.len() {
        return Err(c.err(format!(
            "{} unexplained bytes after the last entry",
            bytes.len() - c.pos
        )));
    }
    Ok(Meta {
        description,
        entries,
    })
}
