//! dlib's HOG frontal face detector.
//!
//! The detector and its weights are dlib's (`get_frontal_face_detector`),
//! through the pure-Rust `dlib-rs-image` port, which gives dlib C++'s boxes.
//! It scans an image pyramid for faces of at least 80x80 px, which costs tens
//! of milliseconds on a 512x512 frame; the tracker therefore calls it once
//! and then rarely. (Detecting in a cropped, down-scaled region around the
//! last face was tried: dlib's box depends on where the face falls in its
//! 5/6 pyramid, and re-scaled regions gave boxes of IoU 0.73-0.86 with the
//! full-frame box, not dlib's box; a full-frame detection every four seconds
//! costs about as much per frame and stays exact.)

use dlib_rs_image::array2d::{Array2D, GenericImage};
use dlib_rs_image::image_processing::frontal_face_detector::{
    frontal_face_detector, FrontalFaceDetector,
};
use dlib_rs_image::pixel::RgbPixel;

use super::FaceBox;
use crate::raster::RgbImage;

/// dlib's frontal face detector with a reusable pixel buffer.
pub struct FaceDetector {
    inner: FrontalFaceDetector,
    buf: Array2D<RgbPixel>,
}

impl std::fmt::Debug for FaceDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaceDetector").finish_non_exhaustive()
    }
}

impl Default for FaceDetector {
    fn default() -> Self {
        Self::new()
    }
}

/// The smallest face (box side, px) dlib's detector window finds.
pub const MIN_DETECTABLE_FACE: u32 = 80;

impl FaceDetector {
    /// Builds the detector from the weights embedded in `dlib-rs-image`.
    ///
    /// # Panics
    /// Only if the embedded weight blob is corrupt, which is a build defect.
    #[must_use]
    pub fn new() -> Self {
        FaceDetector {
            inner: frontal_face_detector().expect("embedded dlib frontal face model"),
            buf: Array2D::new(),
        }
    }

    /// All faces in `img`, in dlib's order (most confident first).
    pub fn detect(&mut self, img: &RgbImage) -> Vec<FaceBox> {
        let (w, h) = (img.width() as usize, img.height() as usize);
        self.buf.set_size(h, w);
        for (x, y, p) in img.enumerate_pixels() {
            *self.buf.pixel_mut(y as usize, x as usize) = RgbPixel {
                r: p[0],
                g: p[1],
                b: p[2],
            };
        }
        self.inner
            .run(&self.buf, 0.0)
            .into_iter()
            .map(|r| FaceBox {
                left: r.left(),
                top: r.top(),
                right: r.right(),
                bottom: r.bottom(),
            })
            .collect()
    }
}
