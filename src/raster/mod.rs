//! Image buffers, points and the small raster operations every stage shares.
//!
//! Frames are [`RgbImage`] (8-bit sRGB, row-major, no padding), layers
//! [`RgbaImage`] (straight alpha), masks [`GrayImage`] (0 = outside,
//! 255 = inside, values between are soft edges). They are the `image`
//! crate's buffers, re-exported, so that decoding and encoding stills costs no
//! conversion; this module is called `raster` so as not to clash with that
//! crate's name.

pub mod draw;
pub mod filter;
pub mod mask;
pub mod warp;

use std::path::Path;

pub use image::{GrayImage, Rgb, RgbImage, Rgba, RgbaImage};

use crate::error::{Error, Result};
use crate::output::AtomicOutput;

/// A point in image coordinates (pixels, x to the right, y down; the centre
/// of the top-left pixel is (0, 0)).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Point {
    /// Horizontal coordinate in px.
    pub x: f32,
    /// Vertical coordinate in px.
    pub y: f32,
}

impl Point {
    /// A point at (x, y).
    #[must_use]
    pub const fn new(x: f32, y: f32) -> Self {
        Point { x, y }
    }

    /// Euclidean distance to `other`.
    #[must_use]
    pub fn distance(self, other: Point) -> f32 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// The midpoint of `self` and `other`.
    #[must_use]
    pub fn midpoint(self, other: Point) -> Point {
        Point::new((self.x + other.x) * 0.5, (self.y + other.y) * 0.5)
    }
}

/// `y` of the polyline `pts` (sorted by x) at `x`, the end values beyond
/// its ends (0 for no points).
#[must_use]
pub fn polyline_y(pts: &[Point], x: f32) -> f32 {
    let Some(first) = pts.first() else {
        return 0.0;
    };
    if x <= first.x {
        return first.y;
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if x <= b.x {
            let t = if b.x > a.x {
                (x - a.x) / (b.x - a.x)
            } else {
                0.0
            };
            return a.y + t * (b.y - a.y);
        }
    }
    pts[pts.len() - 1].y
}

/// Reads a PNG or JPEG file as 8-bit RGB (alpha is dropped, grey expanded).
pub fn read_rgb(path: impl AsRef<Path>) -> Result<RgbImage> {
    let path = path.as_ref();
    let reader = image::ImageReader::open(path)
        .map_err(|e| Error::io("opening", path, e))?
        .with_guessed_format()
        .map_err(|e| Error::io("reading", path, e))?;
    let img = reader.decode().map_err(|source| Error::Image {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(img.into_rgb8())
}

/// Writes any `image` buffer as PNG, atomically.
pub fn write_png<P, C>(path: impl AsRef<Path>, img: &image::ImageBuffer<P, C>) -> Result<()>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let path = path.as_ref();
    let out = AtomicOutput::new(path)?;
    img.save_with_format(out.temp_path(), image::ImageFormat::Png)
        .map_err(|source| Error::Image {
            path: path.to_path_buf(),
            source,
        })?;
    out.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_polyline_is_interpolated_inside_and_held_beyond_its_ends() {
        let pts = [
            Point::new(0.0, 10.0),
            Point::new(10.0, 20.0),
            Point::new(20.0, 0.0),
        ];
        assert_eq!(polyline_y(&pts, -5.0), 10.0);
        assert_eq!(polyline_y(&pts, 5.0), 15.0);
        assert_eq!(polyline_y(&pts, 15.0), 10.0);
        assert_eq!(polyline_y(&pts, 30.0), 0.0);
        assert_eq!(polyline_y(&[], 3.0), 0.0);
    }
}
