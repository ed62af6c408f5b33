//! One-Euro smoothing of landmarks (Casiez, Roussel, Vogel, CHI 2012).
//!
//! dlib's points are whole pixels and jitter by a pixel from frame to frame
//! on a still face. A fixed low-pass filter would remove that jitter but lag
//! behind a fast-opening mouth, which is exactly what the inner mouth must
//! follow. The One-Euro filter adapts its cut-off to the speed of each
//! coordinate: slow motion is smoothed hard, fast motion passes almost
//! unfiltered. Off by default; the tracker applies it when configured.

use std::f64::consts::PI;

/// One-Euro filter parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneEuroParams {
    /// Cut-off frequency at rest, Hz. Lower = smoother when still. Default: 1.5.
    pub min_cutoff: f64,
    /// Cut-off increase per px/s of speed. Higher = less lag when moving. Default: 0.05.
    pub beta: f64,
    /// Cut-off of the speed estimate, Hz. Default: 1.0.
    pub d_cutoff: f64,
}

impl Default for OneEuroParams {
    fn default() -> Self {
        OneEuroParams {
            min_cutoff: 1.5,
            beta: 0.05,
            d_cutoff: 1.0,
        }
    }
}

fn alpha(cutoff: f64, dt: f64) -> f64 {
    let tau = 1.0 / (2.0 * PI * cutoff);
    1.0 / (1.0 + tau / dt)
}

/// A One-Euro filter over a vector of coordinates sampled at a fixed rate.
#[derive(Debug, Clone)]
pub struct OneEuro {
    params: OneEuroParams,
    dt: f64,
    x: Vec<f64>,
    dx: Vec<f64>,
    primed: bool,
}

impl OneEuro {
    /// A filter for `n` coordinates sampled at `rate` Hz (the video's fps).
    #[must_use]
    pub fn new(params: OneEuroParams, n: usize, rate: f64) -> Self {
        OneEuro {
            params,
            dt: 1.0 / rate.max(1e-3),
            x: vec![0.0; n],
            dx: vec![0.0; n],
            primed: false,
        }
    }

    /// Forgets the history (after a cut or a lost face).
    pub fn reset(&mut self) {
        self.primed = false;
    }

    /// Filters one sample in place.
    ///
    /// # Panics
    /// If `v` does not have the length given to [`OneEuro::new`].
    pub fn filter(&mut self, v: &mut [f64]) {
        assert_eq!(v.len(), self.x.len(), "OneEuro: sample length");
        if !self.primed {
            self.x.copy_from_slice(v);
            self.dx.iter_mut().for_each(|d| *d = 0.0);
            self.primed = true;
            return;
        }
        let ad = alpha(self.params.d_cutoff, self.dt);
        for ((v, x), dx) in v.iter_mut().zip(&mut self.x).zip(&mut self.dx) {
            let raw_dx = (*v - *x) / self.dt;
            *dx += ad * (raw_dx - *dx);
            let cutoff = self.params.min_cutoff + self.params.beta * dx.abs();
            let a = alpha(cutoff, self.dt);
            *x += a * (*v - *x);
            *v = *x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_jitter_on_a_still_point() {
        let mut f = OneEuro::new(OneEuroParams::default(), 1, 25.0);
        let mut out = Vec::new();
        for i in 0..200 {
            let mut v = [100.0 + if i % 2 == 0 { 1.0 } else { -1.0 }];
            f.filter(&mut v);
            out.push(v[0]);
        }
        let tail = &out[100..];
        let spread = tail.iter().cloned().fold(f64::MIN, f64::max)
            - tail.iter().cloned().fold(f64::MAX, f64::min);
        assert!(spread < 1.0, "jitter of 2 px reduced to {spread}");
    }

    #[test]
    fn follows_a_fast_mouth_opening_with_little_lag() {
        // A lip point moving 20 px in 4 frames (125 px/s at 25 fps), then holding.
        let mut f = OneEuro::new(OneEuroParams::default(), 1, 25.0);
        let track: Vec<f64> = (0..40)
            .map(|i| match i {
                0..=9 => 200.0,
                10..=13 => 200.0 + 5.0 * (i - 9) as f64,
                _ => 220.0,
            })
            .collect();
        let mut out = Vec::new();
        for &t in &track {
            let mut v = [t];
            f.filter(&mut v);
            out.push(v[0]);
        }
        // Within 3 px of the target two frames after the motion ends.
        assert!((out[15] - 220.0).abs() < 3.0, "lag {}", 220.0 - out[15]);
        // A plain exponential filter of the same rest cut-off lags far more.
        let a = alpha(1.5, 1.0 / 25.0);
        let mut y = 200.0;
        for &t in &track[..16] {
            y += a * (t - y);
        }
        assert!((220.0 - y) > 2.0 * (220.0 - out[15]).abs());
    }
}
