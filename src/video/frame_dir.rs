//! Still images as video: a folder of PNG/JPEG frames (or one image) in, a
//! folder of numbered PNG frames out.
//!
//! Frames of a folder are taken in natural order of their names
//! (`f2.png` before `f10.png`). The output folder is filled under a
//! temporary name and renamed when complete, like every other output.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::{FrameRate, FrameSink, FrameSource, VideoInfo};
use crate::error::{Error, Result};
use crate::raster::{read_rgb, RgbImage};

/// Whether `path` names a PNG or JPEG file (by extension).
#[must_use]
pub fn is_still_image(path: &Path) -> bool {
    matches!(
        path.extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .as_deref(),
        Some("png" | "jpg" | "jpeg")
    )
}

/// Splits a name into text and number runs so that `f2` sorts before `f10`.
fn natural_key(name: &str) -> Vec<(String, u128)> {
    let mut key = Vec::new();
    let mut text = String::new();
    let mut chars = name.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() {
            let mut n = c.to_digit(10).unwrap_or(0) as u128;
            while let Some(d) = chars.peek().and_then(|d| d.to_digit(10)) {
                n = n.saturating_mul(10).saturating_add(d as u128);
                chars.next();
            }
            key.push((std::mem::take(&mut text), n));
        } else {
            text.push(c);
        }
    }
    key.push((text, 0));
    key
}

/// The image files of a folder in natural name order.
pub fn list_frames(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io("listing", dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && is_still_image(p))
        .collect();
    files.sort_by_cached_key(|p| natural_key(&p.file_name().unwrap_or_default().to_string_lossy()));
    Ok(files)
}

/// Frames from a folder of images, or a single image as a one-frame video.
#[derive(Debug)]
pub struct ImageSequenceSource {
    info: VideoInfo,
    files: Vec<PathBuf>,
    next: usize,
    first: Option<RgbImage>,
}

impl ImageSequenceSource {
    /// Opens a folder of PNG/JPEG frames or one image; `rate` is the frame
    /// rate to report (images have none).
    pub fn open(path: &Path, rate: FrameRate) -> Result<Self> {
        let files = if path.is_dir() {
            list_frames(path)?
        } else {
            vec![path.to_path_buf()]
        };
        let Some(first_path) = files.first() else {
            return Err(Error::Video {
                path: path.to_path_buf(),
                what: "folder holds no .png/.jpg frames".into(),
                message: String::new(),
            });
        };
        let first = read_rgb(first_path)?;
        Ok(ImageSequenceSource {
            info: VideoInfo {
                path: path.to_path_buf(),
                width: first.width(),
                height: first.height(),
                rate,
                frames: Some(files.len() as u64),
                audio_codec: None,
            },
            files,
            next: 0,
            first: Some(first),
        })
    }
}

impl FrameSource for ImageSequenceSource {
    fn info(&self) -> &VideoInfo {
        &self.info
    }

    fn read_frame(&mut self, frame: &mut RgbImage) -> Result<bool> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(false);
        };
        let img = match self.first.take() {
            Some(img) => img,
            None => read_rgb(path)?,
        };
        if img.dimensions() != (self.info.width, self.info.height) {
            return Err(Error::Invalid {
                what: "frame size",
                value: format!("{}x{} in {}", img.width(), img.height(), path.display()),
                expected: format!(
                    "{}x{} like the first frame",
                    self.info.width, self.info.height
                ),
            });
        }
        *frame = img;
        self.next += 1;
        Ok(true)
    }
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes frames as `frame_000000.png`, `frame_000001.png`, ... into a
/// folder that appears under its final name only when complete.
#[derive(Debug)]
pub struct PngSequenceSink {
    final_dir: PathBuf,
    temp_dir: PathBuf,
    written: u64,
    finished: bool,
}

impl PngSequenceSink {
    /// Prepares the folder. An existing non-empty folder under the final
    /// name is an error (nothing is overwritten).
    pub fn create(dir: &Path) -> Result<Self> {
        if dir.exists() {
            let empty = std::fs::read_dir(dir)
                .map(|mut d| d.next().is_none())
                .unwrap_or(false);
            if !empty {
                return Err(Error::Invalid {
                    what: "output folder",
                    value: dir.display().to_string(),
                    expected: "a new or empty folder (frames are never overwritten)".into(),
                });
            }
        }
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "frames".into());
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_dir = dir.with_file_name(format!(".{name}.innermouth-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&temp_dir).map_err(|e| Error::io("creating", &temp_dir, e))?;
        Ok(PngSequenceSink {
            final_dir: dir.to_path_buf(),
            temp_dir,
            written: 0,
            finished: false,
        })
    }
}

impl FrameSink for PngSequenceSink {
    fn write_frame(&mut self, frame: &RgbImage) -> Result<()> {
        let p = self.temp_dir.join(format!("frame_{:06}.png", self.written));
        frame
            .save_with_format(&p, image::ImageFormat::Png)
            .map_err(|source| Error::Image { path: p, source })?;
        self.written += 1;
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<()> {
        if self.final_dir.exists() {
            std::fs::remove_dir(&self.final_dir)
                .map_err(|e| Error::io("replacing the empty folder", &self.final_dir, e))?;
        }
        std::fs::rename(&self.temp_dir, &self.final_dir)
            .map_err(|e| Error::io("renaming into place", &self.final_dir, e))?;
        self.finished = true;
        Ok(())
    }
}

impl Drop for PngSequenceSink {
    fn drop(&mut self) {
        if !self.finished {
            let _ = std::fs::remove_dir_all(&self.temp_dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order() {
        let mut v = vec!["f10.png", "f2.png", "f1.png", "a.png"];
        v.sort_by_key(|s| natural_key(s));
        assert_eq!(v, ["a.png", "f1.png", "f2.png", "f10.png"]);
    }
}
