//! [`CropSet`]: the crops of a lip database in memory, as the patch
//! searches read them.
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

use std::sync::Arc;

use super::patch::PATCH_SIZE;
use crate::error::{Error, Result};
use crate::raster::RgbImage;

/// Side of the coarse cells in px (the patch step, so patch corners fall on
/// cell corners).
pub const COARSE_CELL: usize = 3;

type Storage = Arc<dyn AsRef<[u8]> + Send + Sync>;

/// `len()` RGB crops of `width() x height()` and their coarse images (see
/// the module docs): what every patch search reads. A `LipCrops` holds
/// one.
#[derive(Clone)]
pub struct CropSet {
    width: usize,
    height: usize,
    count: usize,
    pixels: Storage,
    coarse: Vec<u8>,
    coarse_w: usize,
    coarse_h: usize,
}

impl std::fmt::Debug for CropSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CropSet")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("count", &self.count)
            .finish_non_exhaustive()
    }
}

impl CropSet {
    /// Wraps `count` crops of `width x height` RGB bytes laid out back to back
    /// (e.g. a memory-mapped file).
    pub(crate) fn from_bytes(
        width: usize,
        height: usize,
        count: usize,
        bytes: impl AsRef<[u8]> + Send + Sync + 'static,
    ) -> Result<Self> {
        if width < PATCH_SIZE || height < PATCH_SIZE || count == 0 {
            return Err(Error::Invalid {
                what: "lip database shape",
                value: format!("{count} crops of {width}x{height}"),
                expected: format!("at least one crop of at least {0}x{0} px", PATCH_SIZE),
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
        Ok(CropSet {
            width,
            height,
            count,
            pixels,
            coarse,
            coarse_w,
            coarse_h,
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
