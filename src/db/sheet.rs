//! Contact sheets: a grid of database images in one PNG, for looking at a
//! database.
//!
//! RGBA layers are composited over a checkerboard so that transparency is
//! visible; each cell is scaled by a factor (bilinear) and cells are
//! separated by a dark grey gutter.

use image::imageops::{self, FilterType};

use crate::error::{Error, Result};
use crate::raster::{Rgba, RgbaImage};

use super::Database;

/// Which entries a sheet shows and how.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetOptions {
    /// Show only entries of this syllable group. Default: all.
    pub group: Option<String>,
    /// Show only entries of this person. Default: all.
    pub person: Option<String>,
    /// At most this many cells, spread evenly over the selected entries.
    /// Default: 48.
    pub max: usize,
    /// Cells per row. Default: 8.
    pub columns: u32,
    /// Scale of each cell relative to the stored image. Default: 0.5.
    pub scale: f32,
    /// Colour under transparent pixels; `None` draws a checkerboard.
    /// Default: `None`.
    pub background: Option<[u8; 3]>,
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions {
            group: None,
            person: None,
            max: 48,
            columns: 8,
            scale: 0.5,
            background: None,
        }
    }
}

const GUTTER: u32 = 4;

/// The indices of the entries `opts` selects, evenly spread.
#[must_use]
pub fn select(db: &Database, opts: &SheetOptions) -> Vec<usize> {
    let chosen: Vec<usize> = db
        .entries()
        .iter()
        .enumerate()
        .filter(|(_, e)| {
            opts.group
                .as_ref()
                .map_or(true, |g| e.group.as_ref() == Some(g))
        })
        .filter(|(_, e)| opts.person.as_ref().map_or(true, |p| &e.person == p))
        .map(|(i, _)| i)
        .collect();
    if chosen.len() <= opts.max {
        return chosen;
    }
    (0..opts.max)
        .map(|k| chosen[k * chosen.len() / opts.max])
        .collect()
}

/// Renders a contact sheet of the entries `opts` selects.
pub fn contact_sheet(db: &Database, opts: &SheetOptions) -> Result<RgbaImage> {
    if !(opts.scale > 0.0 && opts.scale <= 4.0) || opts.columns == 0 || opts.max == 0 {
        return Err(Error::Invalid {
            what: "contact sheet options",
            value: format!(
                "scale {}, {} columns, max {}",
                opts.scale, opts.columns, opts.max
            ),
            expected: "scale in (0, 4], at least one column and one cell".into(),
        });
    }
    let idx = select(db, opts);
    if idx.is_empty() {
        return Err(Error::Invalid {
            what: "contact sheet selection",
            value: format!("group {:?}, person {:?}", opts.group, opts.person),
            expected: format!("a selection matching some of the {} entries", db.len()),
        });
    }
    let cell_w = idx
        .iter()
        .map(|&i| db.entries()[i].width)
        .max()
        .unwrap_or(1);
    let cell_h = idx
        .iter()
        .map(|&i| db.entries()[i].height)
        .max()
        .unwrap_or(1);
    let cw = ((cell_w as f32 * opts.scale).round() as u32).max(1);
    let ch = ((cell_h as f32 * opts.scale).round() as u32).max(1);
    let cols = opts.columns.min(idx.len() as u32);
    let rows = (idx.len() as u32).div_ceil(cols);
    let mut sheet = RgbaImage::from_pixel(
        cols * (cw + GUTTER) + GUTTER,
        rows * (ch + GUTTER) + GUTTER,
        Rgba([40, 40, 40, 255]),
    );
    for (k, &i) in idx.iter().enumerate() {
        let img = db.to_rgba(i)?;
        let e = &db.entries()[i];
        let w = ((e.width as f32 * opts.scale).round() as u32).max(1);
        let h = ((e.height as f32 * opts.scale).round() as u32).max(1);
        let small = imageops::resize(&img, w, h, FilterType::Triangle);
        let x0 = GUTTER + (k as u32 % cols) * (cw + GUTTER);
        let y0 = GUTTER + (k as u32 / cols) * (ch + GUTTER);
        for (x, y, p) in small.enumerate_pixels() {
            let checker: u8 = if ((x / 8) + (y / 8)) % 2 == 0 {
                200
            } else {
                150
            };
            let bg = opts.background.unwrap_or([checker; 3]);
            let a = f32::from(p[3]) / 255.0;
            let mix = |c: u8, b: u8| (f32::from(c) * a + f32::from(b) * (1.0 - a)).round() as u8;
            sheet.put_pixel(
                x0 + x,
                y0 + y,
                Rgba([mix(p[0], bg[0]), mix(p[1], bg[1]), mix(p[2], bg[2]), 255]),
            );
        }
    }
    Ok(sheet)
}
