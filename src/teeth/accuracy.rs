//! How well skull-constant placement predicts the real teeth (METHOD 5:
//! apply the filter to real video and compare with the real frames).
//!
//! For a frame of real footage, [`measure_frame`] segments the frame's own
//! mouth crop (the same mean shift the database is built with) and compares
//! the teeth edges it finds with the edges [`SkullAnchors`] predicts from
//! the nose tip and the chin. Only frames where the segmentation sees teeth
//! at the teeth centre count. Errors are vertical distances in crop pixels,
//! that is at the database's scale (the working scale by default), and also
//! given in frame pixels.

use serde::Serialize;

use crate::face::{Landmarks, MouthCrop, MouthGeometry};
use crate::raster::RgbImage;

use super::db::teeth_centre;
use super::place::SkullAnchors;
use super::segment::{segment_mouth, MouthSegmentation, SegmentParams};

/// Predicted and measured edges of one frame (crop px; `None` = not seen).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EdgeCheck {
    /// Frame number.
    pub frame: u64,
    /// Predicted upper edge y.
    pub predicted_upper: f32,
    /// Predicted lower edge y.
    pub predicted_lower: f32,
    /// Measured upper edge y.
    pub measured_upper: Option<f32>,
    /// Measured lower edge y.
    pub measured_lower: Option<f32>,
    /// Frame px per crop px.
    pub frame_per_crop: f32,
}

impl EdgeCheck {
    /// |predicted - measured| of the upper edge, crop px.
    #[must_use]
    pub fn upper_error(&self) -> Option<f32> {
        self.measured_upper
            .map(|m| (m - self.predicted_upper).abs())
    }

    /// |predicted - measured| of the lower edge, crop px.
    #[must_use]
    pub fn lower_error(&self) -> Option<f32> {
        self.measured_lower
            .map(|m| (m - self.predicted_lower).abs())
    }
}

/// Segments the mouth of `frame` (face `lm`) in its crop at `geometry`.
#[must_use]
pub fn segment_frame(
    frame: &RgbImage,
    lm: &Landmarks,
    geometry: MouthGeometry,
) -> (MouthCrop, MouthSegmentation) {
    let crop = MouthCrop::new(lm, geometry);
    let img = crop.extract(frame);
    let l = crop.landmarks_in_crop(lm);
    let s = geometry.inter_eye / crate::face::mouth::WORKING_INTER_EYE;
    let seg = segment_mouth(
        &img,
        &l.inner_lip(),
        &l.outer_lip(),
        teeth_centre(&l).x,
        &SegmentParams::at_scale(s),
    );
    (crop, seg)
}

/// Predicted against measured edges for one frame.
#[must_use]
pub fn measure_frame(
    frame_no: u64,
    frame: &RgbImage,
    lm: &Landmarks,
    anchors: &SkullAnchors,
    geometry: MouthGeometry,
) -> EdgeCheck {
    let (crop, seg) = segment_frame(frame, lm, geometry);
    let e = anchors.predict(lm, &crop);
    EdgeCheck {
        frame: frame_no,
        predicted_upper: e.upper.y,
        predicted_lower: e.lower.y,
        measured_upper: seg.upper_edge.map(|p| p.y),
        measured_lower: seg.lower_edge.map(|p| p.y),
        frame_per_crop: 1.0 / crop.to_crop.scale(),
    }
}

/// Medians over a clip.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AccuracySummary {
    /// Frames with a face.
    pub frames: usize,
    /// Frames with upper teeth measured.
    pub upper_frames: usize,
    /// Median upper-edge error, crop px (`None` without such frames).
    pub upper_median: Option<f32>,
    /// Median upper-edge error, frame px.
    pub upper_median_frame_px: Option<f32>,
    /// Frames with lower teeth measured.
    pub lower_frames: usize,
    /// Median lower-edge error, crop px.
    pub lower_median: Option<f32>,
    /// Median lower-edge error, frame px.
    pub lower_median_frame_px: Option<f32>,
}

fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The medians of `checks`.
#[must_use]
pub fn summarize(checks: &[EdgeCheck]) -> AccuracySummary {
    let up: Vec<f32> = checks.iter().filter_map(EdgeCheck::upper_error).collect();
    let lo: Vec<f32> = checks.iter().filter_map(EdgeCheck::lower_error).collect();
    let upf: Vec<f32> = checks
        .iter()
        .filter_map(|c| c.upper_error().map(|e| e * c.frame_per_crop))
        .collect();
    let lof: Vec<f32> = checks
        .iter()
        .filter_map(|c| c.lower_error().map(|e| e * c.frame_per_crop))
        .collect();
    AccuracySummary {
        frames: checks.len(),
        upper_frames: up.len(),
        upper_median: median(up),
        upper_median_frame_px: median(upf),
        lower_frames: lo.len(),
        lower_median: median(lo),
        lower_median_frame_px: median(lof),
    }
}
