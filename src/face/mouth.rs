//! The face-aligned mouth crop: the coordinate frame every database image
//! and every per-frame stage shares.
//!
//! The method normalises all images "so that the inter-eye distance matches
//! the input animation, then crops the mouth area to 241x201 px"
//! (METHOD 3.1). A [`MouthCrop`] is that normalisation for one face: a
//! similarity that removes the roll of the eye line, scales the inter-eye
//! distance to [`MouthGeometry::inter_eye`] and puts the midpoint of the
//! mouth corners at the crop's centre. The corners are used rather than the
//! lip centroid because they hardly move vertically when the jaw opens, so
//! the crop stays put while the mouth speaks.

use super::{idx, Landmarks};
use crate::raster::warp::{warp_into, Similarity};
use crate::raster::{mask, GrayImage, Point, Rgb, RgbImage};

/// Width of a mouth crop at the working scale (METHOD 3.1: 241x201 px).
pub const CROP_WIDTH: u32 = 241;
/// Height of a mouth crop at the working scale (METHOD 3.1).
pub const CROP_HEIGHT: u32 = 201;
/// Inter-eye distance (between eye centres) at the working scale, px.
///
/// The paper works on 512x512 frames of a face filling the frame; on the
/// HDTF 512x512 clips of `shared/data/talking` that is 104-120 px (dlib
/// landmarks, eye centres), so 110 px. A mouth is then about 90-100 px wide
/// inside the 241 px crop. (The hand-drawn teeth fixtures of the tests are
/// in crop coordinates at this scale.)
pub const WORKING_INTER_EYE: f32 = 110.0;

/// The crop size and scale (parameters: they scale with face size).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MouthGeometry {
    /// Crop width in px. Default: [`CROP_WIDTH`].
    pub width: u32,
    /// Crop height in px. Default: [`CROP_HEIGHT`].
    pub height: u32,
    /// Inter-eye distance in the crop, px. Default: [`WORKING_INTER_EYE`].
    pub inter_eye: f32,
}

impl Default for MouthGeometry {
    fn default() -> Self {
        MouthGeometry {
            width: CROP_WIDTH,
            height: CROP_HEIGHT,
            inter_eye: WORKING_INTER_EYE,
        }
    }
}

/// One face's mouth crop: where it sits in the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MouthCrop {
    /// Frame -> crop coordinates.
    pub to_crop: Similarity,
    /// Crop size.
    pub geometry: MouthGeometry,
}

impl MouthCrop {
    /// The crop of the face with landmarks `lm`.
    #[must_use]
    pub fn new(lm: &Landmarks, geometry: MouthGeometry) -> Self {
        let eye = lm.inter_eye_distance().max(1.0);
        let scale = geometry.inter_eye / eye;
        let centre = lm
            .get(idx::MOUTH_CORNER_L)
            .midpoint(lm.get(idx::MOUTH_CORNER_R));
        let to = Point::new(
            (geometry.width as f32 - 1.0) / 2.0,
            (geometry.height as f32 - 1.0) / 2.0,
        );
        MouthCrop {
            to_crop: Similarity::about(centre, -lm.eye_roll(), scale, to),
            geometry,
        }
    }

    /// Crop -> frame coordinates.
    #[must_use]
    pub fn to_frame(&self) -> Similarity {
        self.to_crop.inverse()
    }

    /// Resamples the crop out of `frame` into `out` (resized if needed).
    pub fn extract_into(&self, frame: &RgbImage, out: &mut RgbImage) {
        if out.dimensions() != (self.geometry.width, self.geometry.height) {
            *out = RgbImage::new(self.geometry.width, self.geometry.height);
        }
        warp_into(frame, out, &self.to_frame());
    }

    /// The crop of `frame`.
    #[must_use]
    pub fn extract(&self, frame: &RgbImage) -> RgbImage {
        let mut out = RgbImage::new(self.geometry.width, self.geometry.height);
        self.extract_into(frame, &mut out);
        out
    }

    /// The landmarks in crop coordinates.
    #[must_use]
    pub fn landmarks_in_crop(&self, lm: &Landmarks) -> Landmarks {
        let mut out = *lm;
        for p in out.0.iter_mut() {
            *p = self.to_crop.apply(*p);
        }
        out
    }
}

/// Dilation of the inner-lip polygon when emptying a mouth, px.
pub const EMPTY_DILATION: i32 = 3;

/// The flat dark colour of an emptied mouth (a poor animation's cavity).
pub const EMPTY_COLOUR: Rgb<u8> = Rgb([40, 20, 22]);

/// The inner-mouth region: the inner-lip polygon (landmarks 60-67) dilated
/// by `dilation` px (negative erodes), as a hard 0/255 mask.
#[must_use]
pub fn inner_mouth_mask(width: u32, height: u32, lm: &Landmarks, dilation: i32) -> GrayImage {
    let poly = mask::polygon(width, height, &lm.inner_lip());
    if dilation == 0 {
        poly
    } else {
        mask::morph(&poly, dilation)
    }
}

/// The mouth ellipse: around the outer lip (landmarks 48-59), its
/// half-axes the outer lip's half-extent plus 25 % (at least 4 px).
#[must_use]
pub fn mouth_ellipse_mask(width: u32, height: u32, lm: &Landmarks) -> GrayImage {
    let (c, rx, ry) = mouth_ellipse(lm, 1.25, 4.0);
    mask::ellipse(width, height, c, rx, ry)
}

/// An axis-aligned ellipse around the outer lip (landmarks 48-59): centre
/// of its bounding box, half-axes its half-extent times `scale`, each at
/// least `min_radius` px.
#[must_use]
pub fn mouth_ellipse(lm: &Landmarks, scale: f32, min_radius: f32) -> (Point, f32, f32) {
    let lip = lm.outer_lip();
    let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for p in &lip {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    let c = Point::new((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let rx = ((x1 - x0) / 2.0 * scale).max(min_radius);
    let ry = ((y1 - y0) / 2.0 * scale).max(min_radius);
    (c, rx, ry)
}

/// Fills the inner mouth (inner-lip polygon dilated by [`EMPTY_DILATION`])
/// with [`EMPTY_COLOUR`], as a poor animation shows it; returns the mask.
pub fn empty_inner_mouth(frame: &mut RgbImage, lm: &Landmarks) -> GrayImage {
    let m = inner_mouth_mask(frame.width(), frame.height(), lm, EMPTY_DILATION);
    for (p, v) in frame.pixels_mut().zip(m.pixels()) {
        if v.0[0] >= 128 {
            *p = EMPTY_COLOUR;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::LANDMARK_COUNT;

    fn synthetic_face() -> Landmarks {
        let mut pts = [Point::default(); LANDMARK_COUNT];
        for (i, p) in pts.iter_mut().enumerate() {
            *p = Point::new(200.0 + (i % 10) as f32 * 3.0, 200.0 + (i / 10) as f32 * 4.0);
        }
        pts[36..42].fill(Point::new(150.0, 150.0));
        pts[42..48].fill(Point::new(260.0, 150.0));
        pts[48] = Point::new(160.0, 280.0);
        pts[54] = Point::new(250.0, 280.0);
        Landmarks(pts)
    }

    #[test]
    fn rotation_and_scale_of_the_head_do_not_move_the_crop() {
        let lm = synthetic_face();
        let base = MouthCrop::new(&lm, MouthGeometry::default());
        // Rotate the whole face by 20 degrees and scale it by 1.3 about a point.
        let t = Similarity::about(
            Point::new(256.0, 256.0),
            0.35,
            1.3,
            Point::new(240.0, 270.0),
        );
        let mut moved = lm;
        for p in moved.0.iter_mut() {
            *p = t.apply(*p);
        }
        let crop = MouthCrop::new(&moved, MouthGeometry::default());
        for i in 0..LANDMARK_COUNT {
            let a = base.to_crop.apply(lm.get(i));
            let b = crop.to_crop.apply(moved.get(i));
            assert!(a.distance(b) < 1e-2, "point {i}: {a:?} vs {b:?}");
        }
        // The mouth corners' midpoint is the crop centre; eyes 110 px apart.
        let c = base.to_crop.apply(lm.get(48).midpoint(lm.get(54)));
        assert!(c.distance(Point::new(120.0, 100.0)) < 1e-3);
        let cl = base.landmarks_in_crop(&lm);
        assert!((cl.inter_eye_distance() - WORKING_INTER_EYE).abs() < 1e-3);
    }
}
