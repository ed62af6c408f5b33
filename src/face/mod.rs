//! Faces: detection, the 68 dlib landmarks, tracking through a video, and
//! the mouth geometry later stages read from them.
//!
//! The landmark convention is dlib's (iBUG 300-W, 68 points): jaw 0-16, brows
//! 17-26, nose 27-35 (tip 30), eyes 36-41 and 42-47, outer lip 48-59, inner
//! lip 60-67. Points are in frame pixels.
//!
//! * [`detector`]: dlib's HOG frontal face detector (through the pure-Rust
//!   `dlib-rs-image` port, which returns dlib C++'s boxes);
//! * [`predictor`]: dlib's regression-tree landmark model, re-laid out for
//!   speed and held to dlib C++'s points by a golden test;
//! * [`track`]: detect once, then follow the face from its own landmarks,
//!   re-detecting when the fit is lost and periodically;
//! * [`multi`]: follow every face that way, each with a name kept across
//!   frames (faces that cross, leave and come back keep theirs);
//! * [`choice`]: which of them are processed (`--face`);
//! * [`smooth`]: optional One-Euro smoothing that does not lag fast motion.
//!
//! [`LandmarkDetector`] is the seam the pipeline uses; [`DlibLandmarks`] is
//! its one real implementation.

pub mod choice;
pub mod detector;
pub mod mouth;
pub mod multi;
pub mod predictor;
pub mod smooth;
#[cfg(test)]
pub(crate) mod synthetic;
pub mod track;

use std::path::Path;

pub use choice::{FaceChoice, FaceSelector};
pub use detector::FaceDetector;
pub use mouth::{LipThickness, MouthCrop, MouthGeometry};
pub use multi::{FaceId, IdentifiedFace, IdentityConfig, MultiFaceTracker};
pub use predictor::{ShapeModel, DEFAULT_MODEL_PATH, MODEL_ENV};
pub use smooth::OneEuro;
pub use track::{FaceTracker, FitSource, TrackedFace, TrackerConfig};

use crate::error::Result;
use crate::raster::{Point, RgbImage};

/// Number of landmarks of the dlib model.
pub const LANDMARK_COUNT: usize = 68;

/// Landmark indices (dlib / iBUG 68-point order) that later stages use.
pub mod idx {
    use std::ops::Range;
    /// Chin (bottom of the jaw line).
    pub const CHIN: usize = 8;
    /// Nose tip.
    pub const NOSE_TIP: usize = 30;
    /// Top of the nose bridge (between the eyes).
    pub const NOSE_BRIDGE: usize = 27;
    /// The subject's right eye (left in the image).
    pub const RIGHT_EYE: Range<usize> = 36..42;
    /// The subject's left eye (right in the image).
    pub const LEFT_EYE: Range<usize> = 42..48;
    /// Outer lip contour.
    pub const OUTER_LIP: Range<usize> = 48..60;
    /// Inner lip contour (the mouth opening).
    pub const INNER_LIP: Range<usize> = 60..68;
    /// Left mouth corner in the image (outer contour).
    pub const MOUTH_CORNER_L: usize = 48;
    /// Right mouth corner in the image (outer contour).
    pub const MOUTH_CORNER_R: usize = 54;
    /// Inner upper lip, centre.
    pub const INNER_UPPER_MID: usize = 62;
    /// Inner lower lip, centre.
    pub const INNER_LOWER_MID: usize = 66;
}

/// A face rectangle in dlib's convention: integer pixel edges, right and
/// bottom inclusive (a box of width `right - left + 1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FaceBox {
    /// Left edge (px).
    pub left: i64,
    /// Top edge (px).
    pub top: i64,
    /// Right edge, inclusive (px).
    pub right: i64,
    /// Bottom edge, inclusive (px).
    pub bottom: i64,
}

impl FaceBox {
    /// Width in pixels (`right - left + 1`).
    #[must_use]
    pub fn width(&self) -> i64 {
        self.right - self.left + 1
    }

    /// Height in pixels (`bottom - top + 1`).
    #[must_use]
    pub fn height(&self) -> i64 {
        self.bottom - self.top + 1
    }

    /// Area in pixels (0 for an empty box).
    #[must_use]
    pub fn area(&self) -> i64 {
        self.width().max(0) * self.height().max(0)
    }

    /// Intersection over union with `other` (dlib's definition, inclusive edges).
    #[must_use]
    pub fn iou(&self, other: &FaceBox) -> f64 {
        let inter = FaceBox {
            left: self.left.max(other.left),
            top: self.top.max(other.top),
            right: self.right.min(other.right),
            bottom: self.bottom.min(other.bottom),
        };
        let i = inter.area();
        let u = self.area() + other.area() - i;
        if u <= 0 {
            0.0
        } else {
            i as f64 / u as f64
        }
    }

    /// The box as `[left, top, right, bottom]`.
    #[must_use]
    pub fn ltrb(&self) -> [i64; 4] {
        [self.left, self.top, self.right, self.bottom]
    }
}

/// The 68 landmarks of one face, in dlib's order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landmarks(pub [Point; LANDMARK_COUNT]);

impl Landmarks {
    /// Point `i` (dlib index).
    #[must_use]
    pub fn get(&self, i: usize) -> Point {
        self.0[i]
    }

    /// The mean of the points in `range`.
    #[must_use]
    pub fn centroid(&self, range: std::ops::Range<usize>) -> Point {
        let n = range.len() as f32;
        let (sx, sy) = self.0[range]
            .iter()
            .fold((0.0, 0.0), |(sx, sy), p| (sx + p.x, sy + p.y));
        Point::new(sx / n, sy / n)
    }

    /// Centre of the subject's right eye (image left).
    #[must_use]
    pub fn right_eye(&self) -> Point {
        self.centroid(idx::RIGHT_EYE)
    }

    /// Centre of the subject's left eye (image right).
    #[must_use]
    pub fn left_eye(&self) -> Point {
        self.centroid(idx::LEFT_EYE)
    }

    /// Distance between the two eye centres (the scale the method normalises by).
    #[must_use]
    pub fn inter_eye_distance(&self) -> f32 {
        self.right_eye().distance(self.left_eye())
    }

    /// Roll angle of the eye line in radians (0 = level, positive = the
    /// image-right eye is lower).
    #[must_use]
    pub fn eye_roll(&self) -> f32 {
        let (a, b) = (self.right_eye(), self.left_eye());
        (b.y - a.y).atan2(b.x - a.x)
    }

    /// The inner-lip polygon (points 60-67).
    #[must_use]
    pub fn inner_lip(&self) -> [Point; 8] {
        let mut out = [Point::default(); 8];
        out.copy_from_slice(&self.0[idx::INNER_LIP]);
        out
    }

    /// The outer-lip polygon (points 48-59).
    #[must_use]
    pub fn outer_lip(&self) -> [Point; 12] {
        let mut out = [Point::default(); 12];
        out.copy_from_slice(&self.0[idx::OUTER_LIP]);
        out
    }

    /// Vertical inner-lip opening at the centre (px): distance from point 62
    /// to point 66.
    #[must_use]
    pub fn inner_opening(&self) -> f32 {
        self.get(idx::INNER_UPPER_MID)
            .distance(self.get(idx::INNER_LOWER_MID))
    }

    /// The points as `[[x, y]; 68]`.
    #[must_use]
    pub fn to_xy(&self) -> Vec<[f32; 2]> {
        self.0.iter().map(|p| [p.x, p.y]).collect()
    }
}

/// One face found in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Face {
    /// The box the landmarks were fitted in.
    pub face_box: FaceBox,
    /// The 68 landmarks.
    pub landmarks: Landmarks,
}

/// The seam between the pipeline and a landmark implementation: find faces,
/// fit landmarks in a box.
pub trait LandmarkDetector {
    /// All faces in `img`, most confident first.
    fn detect(&mut self, img: &RgbImage) -> Vec<FaceBox>;
    /// The 68 landmarks of the face in `face_box`.
    fn fit(&mut self, img: &RgbImage, face_box: &FaceBox) -> Landmarks;
    /// The model's mean shape in the unit box (used to derive a box from landmarks).
    fn mean_shape(&self) -> Landmarks;
}

/// dlib's HOG detector and 68-point model: the real [`LandmarkDetector`].
#[derive(Debug)]
pub struct DlibLandmarks {
    detector: FaceDetector,
    model: ShapeModel,
    scratch: predictor::FitScratch,
}

impl DlibLandmarks {
    /// Loads the landmark model from `model_path` (or the default, see
    /// [`predictor::resolve_model_path`]) and builds the detector.
    pub fn new(model_path: Option<&Path>) -> Result<Self> {
        let model = ShapeModel::load_default(model_path)?;
        Ok(Self::with_model(model))
    }

    /// Uses an already loaded model.
    #[must_use]
    pub fn with_model(model: ShapeModel) -> Self {
        DlibLandmarks {
            detector: FaceDetector::new(),
            model,
            scratch: predictor::FitScratch::default(),
        }
    }

    /// The landmark model.
    pub fn model(&self) -> &ShapeModel {
        &self.model
    }

    /// Detects every face and fits its landmarks, largest face first.
    pub fn faces(&mut self, img: &RgbImage) -> Vec<Face> {
        let mut boxes = self.detect(img);
        boxes.sort_by_key(|b| std::cmp::Reverse(b.area()));
        boxes
            .into_iter()
            .map(|b| Face {
                face_box: b,
                landmarks: self.fit(img, &b),
            })
            .collect()
    }
}

impl LandmarkDetector for DlibLandmarks {
    fn detect(&mut self, img: &RgbImage) -> Vec<FaceBox> {
        self.detector.detect(img)
    }

    fn fit(&mut self, img: &RgbImage, face_box: &FaceBox) -> Landmarks {
        self.model.fit_with(img, face_box, &mut self.scratch)
    }

    fn mean_shape(&self) -> Landmarks {
        self.model.mean_shape()
    }
}
