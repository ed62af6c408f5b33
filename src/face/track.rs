//! Following one face through a video.
//!
//! The HOG detector costs tens of milliseconds per 512x512 frame, the
//! landmark fit about one. So the tracker detects on the first frame and then
//! derives each frame's box from the previous frame's landmarks: the box that
//! maps the model's mean shape best onto the stable points (brows, eyes,
//! nose, upper jaw; not the mouth or chin, which move with speech), corrected
//! by the offset measured between that derived box and the detector's box at
//! the last detection, so tracked boxes keep dlib's convention. It detects
//! again when the fit is lost (the face left the frame, or its scale jumped)
//! and every [`TrackerConfig::redetect_every`] frames (a full-frame
//! detection, so the box is dlib's again and drift cannot accumulate).
//!
//! A frame where no face is found returns `None`; the caller passes it
//! through and counts it.

use super::smooth::{OneEuro, OneEuroParams};
use super::{Face, FaceBox, LandmarkDetector, Landmarks, LANDMARK_COUNT};
use crate::raster::{Point, RgbImage};

/// Tracking options.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// Re-detect every this many frames (0 = only when lost). Default: 100
    /// (4 s at 25 fps: a HOG detection costs ~100 fits).
    pub redetect_every: u32,
    /// One-Euro smoothing of the landmarks. Default: `None` (off).
    pub smoothing: Option<OneEuroParams>,
    /// Frame rate, for the smoothing filter. Default: 25.
    pub fps: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            redetect_every: 100,
            smoothing: None,
            fps: 25.0,
        }
    }
}

/// How a frame's face was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FitSource {
    /// The box came from the face detector.
    Detected,
    /// The box came from the previous frame's landmarks.
    Tracked,
}

/// A face found by the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedFace {
    /// Box and landmarks (smoothed if smoothing is on).
    pub face: Face,
    /// Where the box came from.
    pub source: FitSource,
}

#[derive(Debug, Clone, Copy)]
struct Calibration {
    /// Detector box minus derived box, in units of the derived box's size.
    dl: f64,
    dt: f64,
    ds: f64,
}

/// Points that move with the skull, not with the jaw.
fn is_stable(i: usize) -> bool {
    matches!(i, 0..=3 | 13..=47)
}

/// The square box (left, top, side) whose unit square maps the mean shape's
/// stable points best (least squares, scale + translation) onto `lm`.
fn derive_box(mean: &Landmarks, lm: &Landmarks) -> (f64, f64, f64) {
    let (mut mx, mut my, mut px, mut py, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in (0..LANDMARK_COUNT).filter(|&i| is_stable(i)) {
        mx += mean.0[i].x as f64;
        my += mean.0[i].y as f64;
        px += lm.0[i].x as f64;
        py += lm.0[i].y as f64;
        n += 1.0;
    }
    let (mx, my, px, py) = (mx / n, my / n, px / n, py / n);
    let (mut num, mut den) = (0.0, 0.0);
    for i in (0..LANDMARK_COUNT).filter(|&i| is_stable(i)) {
        let (ax, ay) = (mean.0[i].x as f64 - mx, mean.0[i].y as f64 - my);
        let (bx, by) = (lm.0[i].x as f64 - px, lm.0[i].y as f64 - py);
        num += ax * bx + ay * by;
        den += ax * ax + ay * ay;
    }
    let s = if den > 0.0 { num / den } else { 1.0 };
    (px - s * mx, py - s * my, s)
}

/// The state of following one face from its own landmarks: its last fit,
/// the offset between derived and detected boxes, frames since its last
/// detection, its smoothing. [`FaceTracker`] holds one,
/// [`MultiFaceTracker`](super::multi::MultiFaceTracker) one per face.
#[derive(Debug)]
pub(super) struct Follow {
    pub(super) last: Option<(Landmarks, FaceBox)>,
    calibration: Calibration,
    pub(super) since_detect: u32,
    smoother: Option<OneEuro>,
    scratch: Vec<f64>,
}

impl Follow {
    pub(super) fn new(config: &TrackerConfig) -> Self {
        Follow {
            last: None,
            calibration: Calibration {
                dl: 0.0,
                dt: 0.0,
                ds: 0.0,
            },
            since_detect: 0,
            smoother: config
                .smoothing
                .map(|p| OneEuro::new(p, 2 * LANDMARK_COUNT, config.fps)),
            scratch: vec![0.0; 2 * LANDMARK_COUNT],
        }
    }

    /// Forgets the last fit and the smoothing history.
    pub(super) fn reset(&mut self) {
        self.last = None;
        self.reset_smoothing();
    }

    pub(super) fn reset_smoothing(&mut self) {
        if let Some(s) = &mut self.smoother {
            s.reset();
        }
    }

    /// Whether this frame is due for the periodic full-frame detection.
    pub(super) fn periodic_due(&self, config: &TrackerConfig) -> bool {
        config.redetect_every > 0 && self.since_detect + 1 >= config.redetect_every
    }

    fn box_from_landmarks(&self, mean: &Landmarks, lm: &Landmarks) -> FaceBox {
        let (l, t, s) = derive_box(mean, lm);
        let c = self.calibration;
        let (l, t, s) = (l + c.dl * s, t + c.dt * s, s * (1.0 + c.ds));
        FaceBox {
            left: l.round() as i64,
            top: t.round() as i64,
            right: (l + s).round() as i64,
            bottom: (t + s).round() as i64,
        }
    }

    /// Measures the offset between the detector's box and the box derived
    /// from the landmarks fitted in it.
    pub(super) fn calibrate(&mut self, mean: &Landmarks, detected: &FaceBox, lm: &Landmarks) {
        let (l, t, s) = derive_box(mean, lm);
        if s > 1.0 {
            self.calibration = Calibration {
                dl: (detected.left as f64 - l) / s,
                dt: (detected.top as f64 - t) / s,
                ds: (detected.width() as f64 - 1.0) / s - 1.0,
            };
        }
    }

    fn lost(&self, mean: &Landmarks, img: &RgbImage, used: &FaceBox, lm: &Landmarks) -> bool {
        let (l, t, s) = derive_box(mean, lm);
        // Fraction of the derived box inside the frame.
        let (w, h) = (img.width() as f64, img.height() as f64);
        let ix = ((l + s).min(w) - l.max(0.0)).max(0.0);
        let iy = ((t + s).min(h) - t.max(0.0)).max(0.0);
        let inside = ix * iy / (s * s).max(1.0);
        let used_side = used.width() as f64;
        let scale_jump = (s * (1.0 + self.calibration.ds) / used_side - 1.0).abs();
        inside < 0.6 || scale_jump > 0.25 || s < 20.0
    }

    /// The face fitted in the box derived from the last frame's landmarks,
    /// or `None` when there is no last frame or the fit is lost.
    pub(super) fn track<D: LandmarkDetector>(
        &self,
        detector: &mut D,
        mean: &Landmarks,
        img: &RgbImage,
    ) -> Option<(FaceBox, Landmarks)> {
        let (prev_lm, _) = self.last?;
        let b = self.box_from_landmarks(mean, &prev_lm);
        let lm = detector.fit(img, &b);
        (!self.lost(mean, img, &b, &lm)).then_some((b, lm))
    }

    /// Keeps this frame's fit and gives the face out (smoothed if on).
    pub(super) fn accept(&mut self, b: FaceBox, lm: Landmarks, source: FitSource) -> TrackedFace {
        self.since_detect = match source {
            FitSource::Detected => 0,
            FitSource::Tracked => self.since_detect + 1,
        };
        self.last = Some((lm, b));
        let mut out = lm;
        if let Some(s) = &mut self.smoother {
            for (i, p) in lm.0.iter().enumerate() {
                self.scratch[2 * i] = p.x as f64;
                self.scratch[2 * i + 1] = p.y as f64;
            }
            s.filter(&mut self.scratch);
            for (i, p) in out.0.iter_mut().enumerate() {
                *p = Point::new(self.scratch[2 * i] as f32, self.scratch[2 * i + 1] as f32);
            }
        }
        TrackedFace {
            face: Face {
                face_box: b,
                landmarks: out,
            },
            source,
        }
    }
}

/// Follows one face from frame to frame. See the module docs.
#[derive(Debug)]
pub struct FaceTracker<D: LandmarkDetector> {
    detector: D,
    config: TrackerConfig,
    mean: Landmarks,
    follow: Follow,
    /// The most faces one detection has found.
    most_faces: usize,
}

impl<D: LandmarkDetector> FaceTracker<D> {
    /// A tracker over `detector`.
    pub fn new(detector: D, config: TrackerConfig) -> Self {
        let mean = detector.mean_shape();
        let follow = Follow::new(&config);
        FaceTracker {
            detector,
            config,
            mean,
            follow,
            most_faces: 0,
        }
    }

    /// The most faces that one full-frame detection has found so far (at
    /// the first frame, after a lost face and at every re-detection). One
    /// face is followed whatever the count; a caller reports the others.
    #[must_use]
    pub fn most_faces_seen(&self) -> usize {
        self.most_faces
    }

    /// The wrapped detector.
    pub fn detector_mut(&mut self) -> &mut D {
        &mut self.detector
    }

    /// Forgets the current face (e.g. at a scene cut): the next frame is
    /// detected afresh.
    pub fn reset(&mut self) {
        self.follow.reset();
    }

    /// Pick the detection to follow: the one overlapping the last face
    /// most, or the largest when there is no last face.
    fn choose(&self, boxes: &[FaceBox]) -> Option<FaceBox> {
        match &self.follow.last {
            Some((_, prev)) => boxes
                .iter()
                .copied()
                .max_by(|a, b| prev.iou(a).total_cmp(&prev.iou(b))),
            None => boxes.iter().copied().max_by_key(|b| b.area()),
        }
    }

    fn detect_full(&mut self, img: &RgbImage) -> Option<FaceBox> {
        let boxes = self.detector.detect(img);
        self.most_faces = self.most_faces.max(boxes.len());
        self.choose(&boxes)
    }

    /// The face in this frame, or `None` when there is none.
    pub fn next_frame(&mut self, img: &RgbImage) -> Option<TrackedFace> {
        let periodic = self.follow.periodic_due(&self.config);
        let mut result: Option<(FaceBox, Landmarks, FitSource)> = None;
        if let Some((_, prev_box)) = self.follow.last {
            if periodic {
                let boxes = self.detector.detect(img);
                self.most_faces = self.most_faces.max(boxes.len());
                if let Some(b) = self.choose(&boxes).filter(|b| b.iou(&prev_box) > 0.3) {
                    let lm = self.detector.fit(img, &b);
                    self.follow.calibrate(&self.mean, &b, &lm);
                    result = Some((b, lm, FitSource::Detected));
                }
            }
            if result.is_none() {
                result = self
                    .follow
                    .track(&mut self.detector, &self.mean, img)
                    .map(|(b, lm)| (b, lm, FitSource::Tracked));
            }
        }
        let (b, lm, source) = match result {
            Some(r) => r,
            None => {
                let Some(b) = self.detect_full(img) else {
                    self.follow.reset();
                    self.follow.since_detect = 0;
                    return None;
                };
                let lm = self.detector.fit(img, &b);
                self.follow.calibrate(&self.mean, &b, &lm);
                self.follow.reset_smoothing();
                (b, lm, FitSource::Detected)
            }
        };
        Some(self.follow.accept(b, lm, source))
    }
}
