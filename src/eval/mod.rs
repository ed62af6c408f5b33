//! Measuring the filter against real footage.
//!
//! The protocol (see `innermouth eval`) takes a real talking video, empties
//! its inner mouth as a poor animation shows it ([`empty_inner_mouth`]),
//! re-generates it, and compares the result with the real frames in the
//! inner-mouth polygon and in the mouth ellipse, with the measures of
//! [`metrics`].

pub mod metrics;

use crate::face::Landmarks;
use crate::raster::{mask, GrayImage, Point, Rgb, RgbImage};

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
    let lip = lm.outer_lip();
    let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for p in &lip {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    let c = Point::new((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let rx = ((x1 - x0) / 2.0 * 1.25).max(4.0);
    let ry = ((y1 - y0) / 2.0 * 1.25).max(4.0);
    mask::ellipse(width, height, c, rx, ry)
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
