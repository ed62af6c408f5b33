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
use crate::raster::warp::{warp_cubic_into, Similarity};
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

    /// Resamples the crop out of `frame` into `out` (resized if needed),
    /// with the cubic kernel (see [`crate::raster::warp`]: bilinear
    /// sampling would blur every crop the method works in).
    pub fn extract_into(&self, frame: &RgbImage, out: &mut RgbImage) {
        if out.dimensions() != (self.geometry.width, self.geometry.height) {
            *out = RgbImage::new(self.geometry.width, self.geometry.height);
        }
        warp_cubic_into(frame, out, &self.to_frame());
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

/// Nearest and farthest distance from the outer lip at which
/// [`skin_around_mouth`] samples, relative to the inter-eye distance: past
/// the lip's soft edge, short of the nostrils, the jaw line and the cheek's
/// shadow.
pub const SKIN_RING: (f32, f32) = (0.07, 0.17);

/// The skin colour around the mouth of the face `lm` in `img` (same
/// coordinates): the per-channel median of samples taken outward from each
/// outer-lip landmark (away from the mouth's centre) between [`SKIN_RING`]
/// times the inter-eye distance. The median keeps a mole, a beard's dark
/// hairs or a highlight from steering it. `None` when no sample lies in the
/// image.
///
/// It is what the inserted teeth are lit from ([`crate::pipeline::lighting`]):
/// measured the same way in the teeth photo and in a frame, the two
/// medians give the light of the footage against the photo's.
#[must_use]
pub fn skin_around_mouth(img: &RgbImage, lm: &Landmarks) -> Option<[f32; 3]> {
    let lip = lm.outer_lip();
    let n = lip.len() as f32;
    let c = Point::new(
        lip.iter().map(|p| p.x).sum::<f32>() / n,
        lip.iter().map(|p| p.y).sum::<f32>() / n,
    );
    let eye = lm.inter_eye_distance().max(1.0);
    let (w, h) = img.dimensions();
    let mut ch: [Vec<u8>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    const STEPS: usize = 6;
    for p in &lip {
        let (dx, dy) = (p.x - c.x, p.y - c.y);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1e-3 {
            continue;
        }
        let (ux, uy) = (dx / len, dy / len);
        for k in 0..STEPS {
            let t = SKIN_RING.0 + (SKIN_RING.1 - SKIN_RING.0) * k as f32 / (STEPS - 1) as f32;
            let (x, y) = (p.x + ux * t * eye, p.y + uy * t * eye);
            if x < 0.0 || y < 0.0 || x > (w - 1) as f32 || y > (h - 1) as f32 {
                continue;
            }
            let q = img.get_pixel(x.round() as u32, y.round() as u32).0;
            for i in 0..3 {
                ch[i].push(q[i]);
            }
        }
    }
    if ch[0].is_empty() {
        return None;
    }
    let mut out = [0f32; 3];
    for (o, v) in out.iter_mut().zip(ch.iter_mut()) {
        v.sort_unstable();
        *o = f32::from(v[v.len() / 2]);
    }
    Some(out)
}

/// The colour of the whites of the eyes of the face `lm` in `img`: the
/// median of the brightest quarter of the pixels inside the two eye
/// contours (landmarks 36-41 and 42-47), which leaves out the iris, the
/// pupil and the lashes. `None` when the eyes are too small or closed to
/// hold [`MIN_SCLERA_PIXELS`] such pixels.
///
/// The sclera is near-white on everyone, so unlike the skin its colour in
/// a frame against a photo's is the light's, whoever the photo shows
/// ([`crate::pipeline::lighting`] takes the colour cast from it).
#[must_use]
pub fn sclera_colour(img: &RgbImage, lm: &Landmarks) -> Option<[f32; 3]> {
    let (w, h) = img.dimensions();
    let mut px: Vec<[u8; 3]> = Vec::new();
    for eye in [36usize, 42] {
        let pts: Vec<Point> = (eye..eye + 6).map(|i| lm.get(i)).collect();
        let (x0, x1) = pts
            .iter()
            .fold((f32::MAX, f32::MIN), |a, p| (a.0.min(p.x), a.1.max(p.x)));
        let (y0, y1) = pts
            .iter()
            .fold((f32::MAX, f32::MIN), |a, p| (a.0.min(p.y), a.1.max(p.y)));
        if x1 < 0.0 || y1 < 0.0 || x0 > (w - 1) as f32 || y0 > (h - 1) as f32 {
            continue;
        }
        let (bx0, by0) = (x0.floor().max(0.0) as u32, y0.floor().max(0.0) as u32);
        let (bx1, by1) = ((x1.ceil() as u32).min(w - 1), (y1.ceil() as u32).min(h - 1));
        // The contour in the box's coordinates, filled with full coverage.
        let local: Vec<Point> = pts
            .iter()
            .map(|p| Point::new(p.x - bx0 as f32, p.y - by0 as f32))
            .collect();
        let m = mask::polygon(bx1 - bx0 + 1, by1 - by0 + 1, &local);
        for (x, y, v) in m.enumerate_pixels() {
            if v.0[0] == 255 {
                px.push(img.get_pixel(bx0 + x, by0 + y).0);
            }
        }
    }
    let luma = |p: &[u8; 3]| 299 * u32::from(p[0]) + 587 * u32::from(p[1]) + 114 * u32::from(p[2]);
    px.sort_by_key(luma);
    let bright = &px[px.len() * 3 / 4..];
    if bright.len() < MIN_SCLERA_PIXELS {
        return None;
    }
    let mut out = [0f32; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut v: Vec<u8> = bright.iter().map(|p| p[k]).collect();
        v.sort_unstable();
        *o = f32::from(v[v.len() / 2]);
    }
    // Narrowed eyes (a smile, a squint) show lids, not whites: what is
    // measured must be nearly grey.
    let (hi, lo) = (
        out.iter().copied().fold(0.0, f32::max),
        out.iter().copied().fold(255.0, f32::min),
    );
    ((hi - lo) <= MAX_SCLERA_SPREAD * hi).then_some(out)
}

/// Fewest bright eye pixels [`sclera_colour`] measures from.
pub const MIN_SCLERA_PIXELS: usize = 6;

/// Largest spread between the channels of a measured eye white, relative
/// to its brightest channel: whites are near-grey under any light short of
/// a strong cast, eyelid skin is far redder (0.35 and more).
pub const MAX_SCLERA_SPREAD: f32 = 0.25;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::LANDMARK_COUNT;

    #[test]
    fn the_whites_of_the_eyes_leave_out_iris_and_lashes() {
        let mut lm = synthetic_face();
        // Two eyes 40 x 16 px about (150, 150) and (260, 150).
        for (e, cx) in [(36usize, 150.0f32), (42, 260.0)] {
            for i in 0..6 {
                let a = i as f32 / 6.0 * std::f32::consts::TAU;
                lm.0[e + i] = Point::new(cx - 20.0 * a.cos(), 150.0 - 8.0 * a.sin());
            }
        }
        let mut img = RgbImage::from_pixel(400, 400, Rgb([180, 140, 120]));
        for (x, y, p) in img.enumerate_pixels_mut() {
            let (fx, fy) = (x as f32, y as f32);
            for cx in [150.0f32, 260.0] {
                let (u, v) = ((fx - cx) / 20.0, (fy - 150.0) / 8.0);
                if u * u + v * v < 1.0 {
                    // Bluish white, a dark iris in the middle third.
                    *p = if (fx - cx).abs() < 7.0 {
                        Rgb([60, 40, 30])
                    } else {
                        Rgb([200, 210, 235])
                    };
                }
            }
        }
        assert_eq!(sclera_colour(&img, &lm), Some([200.0, 210.0, 235.0]));
        // Closed eyes have no whites to measure.
        for i in 36..48 {
            lm.0[i] = Point::new(lm.0[i].x, 150.0);
        }
        assert_eq!(sclera_colour(&img, &lm), None);
    }

    #[test]
    fn the_skin_around_the_mouth_ignores_the_lips_and_a_mole() {
        // Eyes 110 px apart, an elliptic outer lip about (205, 280).
        let mut lm = synthetic_face();
        for i in 0..12 {
            let a = i as f32 / 12.0 * std::f32::consts::TAU;
            lm.0[48 + i] = Point::new(205.0 - 45.0 * a.cos(), 280.0 - 20.0 * a.sin());
        }
        // Skin (180, 140, 120) everywhere, red lips inside the outer lip,
        // one dark mole in the ring.
        let mut img = RgbImage::from_pixel(400, 400, Rgb([180, 140, 120]));
        let lips = mask::polygon(400, 400, &lm.outer_lip());
        for (p, m) in img.pixels_mut().zip(lips.pixels()) {
            if m.0[0] > 0 {
                *p = Rgb([200, 60, 70]);
            }
        }
        let p = lm.get(48);
        for y in 0..6 {
            for x in 0..8 {
                img.put_pixel(p.x as u32 - 16 + x, p.y as u32 - 3 + y, Rgb([30, 20, 20]));
            }
        }
        assert_eq!(skin_around_mouth(&img, &lm), Some([180.0, 140.0, 120.0]));
        // A face outside the image has no skin to measure.
        let mut far = lm;
        for q in far.0.iter_mut() {
            *q = Point::new(q.x + 5000.0, q.y);
        }
        assert_eq!(skin_around_mouth(&img, &far), None);
    }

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

/// The vertical thickness of both lips at their three centre points, px at
/// the working scale: the upper lip from outer points 50, 51, 52 down to
/// inner 61, 62, 63, the lower from inner 67, 66, 65 down to outer 58, 57,
/// 56 (left to right as the points are numbered).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LipThickness {
    /// Upper lip, px at the working scale.
    pub upper: [f32; 3],
    /// Lower lip, px at the working scale.
    pub lower: [f32; 3],
}

impl LipThickness {
    /// The thickness of the lips of `lmc`, landmarks in a roll-free crop
    /// with `inter_eye` px between the eyes, at the working scale (never
    /// negative).
    #[must_use]
    pub fn of_crop_landmarks(lmc: &Landmarks, inter_eye: f32) -> Self {
        let k = WORKING_INTER_EYE / inter_eye.max(1e-3);
        let d = |top: usize, bottom: usize| ((lmc.get(bottom).y - lmc.get(top).y) * k).max(0.0);
        LipThickness {
            upper: [d(50, 61), d(51, 62), d(52, 63)],
            lower: [d(67, 58), d(66, 57), d(65, 56)],
        }
    }
}
