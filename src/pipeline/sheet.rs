//! Mouth contact sheets: every n-th frame of a video, zoomed on the mouth,
//! one row per frame, so a result can be judged at a glance (a number can
//! hide a green smear; a sheet cannot).
//!
//! A frame may hold several panels side by side (e.g. input | output |
//! original from `apply --side-by-side` or an `hstack`): the face is found
//! in the first panel and the same box is cut from every panel, so the rows
//! compare like with like.

use std::path::Path;

use super::Progress;
use crate::error::{Error, Result};
use crate::face::{DlibLandmarks, FaceTracker, TrackerConfig};
use crate::output::ensure_not_input;
use crate::raster::{write_png, Rgb, RgbImage};
use crate::video::{self, FrameRate};

/// What to put on the sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetOptions {
    /// Take every `every`-th frame (from the first).
    pub every: u64,
    /// Panels side by side in each frame.
    pub panels: u32,
    /// Width of the box cut around the mouth, in multiples of a mouth's
    /// width at rest (0.9 x the distance between the eyes).
    pub box_scale: f32,
    /// Height of each row in px (the cuts are scaled to it).
    pub row_height: u32,
    /// At most this many rows.
    pub max_rows: usize,
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions {
            every: 10,
            panels: 1,
            box_scale: 2.0,
            row_height: 160,
            max_rows: 12,
        }
    }
}

/// Writes the sheet of `video` to `out` (PNG); returns the rows written.
pub fn run(
    video_path: &Path,
    out: &Path,
    opts: &SheetOptions,
    model: Option<&Path>,
    progress: &mut dyn FnMut(Progress),
) -> Result<usize> {
    ensure_not_input(out, &[video_path])?;
    if opts.every == 0 || opts.panels == 0 || opts.row_height < 8 || opts.box_scale <= 0.0 {
        return Err(Error::Invalid {
            what: "sheet options",
            value: format!("{opts:?}"),
            expected: "every >= 1, panels >= 1, row height >= 8, box scale > 0".into(),
        });
    }
    let mut src = video::open(video_path, FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let pw = info.width / opts.panels;
    let mut tracker = FaceTracker::new(
        DlibLandmarks::new(model)?,
        TrackerConfig {
            fps: info.rate.fps(),
            ..TrackerConfig::default()
        },
    );
    let mut frame = RgbImage::new(info.width, info.height);
    let mut rows: Vec<RgbImage> = Vec::new();
    let mut index = 0u64;
    // Every row is as wide as the first, so the panels line up down the sheet.
    let mut row_width: Option<u32> = None;
    while rows.len() < opts.max_rows && src.read_frame(&mut frame)? {
        let first = image::imageops::crop_imm(&frame, 0, 0, pw, info.height).to_image();
        let tracked = tracker.next_frame(&first);
        if index % opts.every == 0 {
            if let Some(t) = tracked {
                let lm = t.face.landmarks;
                let c = lm.get(48).midpoint(lm.get(54));
                // Sized by the eyes, which do not move with speech, so the
                // zoom stays the same from row to row.
                let half = (lm.inter_eye_distance() * 0.9 * opts.box_scale / 2.0).max(8.0);
                let (bw, bh) = ((2.0 * half) as u32, (1.4 * half) as u32);
                let x0 = (c.x - half)
                    .round()
                    .clamp(0.0, (pw.saturating_sub(bw)) as f32) as u32;
                let y0 = (c.y - 0.7 * half)
                    .round()
                    .clamp(0.0, (info.height.saturating_sub(bh)) as f32)
                    as u32;
                let (bw, bh) = (bw.min(pw), bh.min(info.height));
                let rw = *row_width
                    .get_or_insert((bw as f32 * opts.row_height as f32 / bh as f32).round() as u32);
                let mut row = RgbImage::from_pixel(
                    rw * opts.panels + 4 * (opts.panels - 1),
                    opts.row_height,
                    Rgb([255, 255, 255]),
                );
                for p in 0..opts.panels {
                    let cut = image::imageops::crop_imm(&frame, p * pw + x0, y0, bw, bh).to_image();
                    let z = image::imageops::resize(
                        &cut,
                        rw,
                        opts.row_height,
                        image::imageops::FilterType::CatmullRom,
                    );
                    image::imageops::replace(&mut row, &z, i64::from(p * (rw + 4)), 0);
                }
                rows.push(row);
            }
        }
        index += 1;
        progress(Progress {
            done: index,
            total: info.frames,
        });
    }
    if rows.is_empty() {
        return Err(Error::NoFace {
            path: video_path.to_path_buf(),
        });
    }
    let w = rows.iter().map(RgbImage::width).max().unwrap_or(1);
    let mut sheet = RgbImage::from_pixel(
        w,
        rows.len() as u32 * (opts.row_height + 4) - 4,
        Rgb([255, 255, 255]),
    );
    for (i, r) in rows.iter().enumerate() {
        image::imageops::replace(&mut sheet, r, 0, i as i64 * i64::from(opts.row_height + 4));
    }
    write_png(out, &sheet)?;
    Ok(rows.len())
}
