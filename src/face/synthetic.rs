//! Synthetic landmarks for the crate's unit tests: a frontal face whose
//! lips are two rings of points, so a test can set the opening exactly.

use super::{Landmarks, LANDMARK_COUNT};
use crate::raster::Point;

/// The lips of [`face`]: outer half-width and half-height at a closed
/// mouth, inner half-width, and the eyes' offset from the mouth centre.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lips {
    pub outer: (f32, f32),
    pub inner_half_width: f32,
    pub eyes: (f32, f32),
}

/// A frontal face with its mouth centred at (`cx`, `cy`) and its inner
/// lips `open` px apart; every point not set lies 50 px above the mouth,
/// the chin 80 px below it.
pub(crate) fn face(cx: f32, cy: f32, open: f32, lips: Lips) -> Landmarks {
    let mut p = [Point::new(cx, cy - 50.0); LANDMARK_COUNT];
    p[36..42].fill(Point::new(cx - lips.eyes.0, cy - lips.eyes.1));
    p[42..48].fill(Point::new(cx + lips.eyes.0, cy - lips.eyes.1));
    p[8] = Point::new(cx, cy + 80.0);
    let ring = |rx: f32, ry: f32, k: usize, n: usize| {
        let a = std::f32::consts::PI + std::f32::consts::TAU * k as f32 / n as f32;
        Point::new(cx + rx * a.cos(), cy + ry * a.sin())
    };
    for k in 0..12 {
        p[48 + k] = ring(lips.outer.0, lips.outer.1 + open / 2.0, k, 12);
    }
    for k in 0..8 {
        p[60 + k] = ring(lips.inner_half_width, open / 2.0, k, 8);
    }
    Landmarks(p)
}
