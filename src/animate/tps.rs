//! Thin-plate spline interpolation of a 2-D displacement field.
//!
//! Used to warp a face photo so that its landmarks move to new positions:
//! the spline passes exactly through every control point and bends as
//! little as possible between them (Bookstein 1989), so the skin between
//! the lips and the jaw stretches smoothly and points far from any moved
//! landmark stay put.

use crate::raster::Point;

/// A fitted spline mapping points `from[i]` to `to[i]`.
#[derive(Debug, Clone)]
pub struct ThinPlate {
    ctrl: Vec<Point>,
    /// Per control point weights (x, y), then the affine part a0 + ax x + ay y.
    wx: Vec<f64>,
    wy: Vec<f64>,
}

fn kernel(r2: f64) -> f64 {
    if r2 <= 0.0 {
        0.0
    } else {
        r2 * r2.ln() * 0.5
    }
}

/// Solves `a x = b` in place by Gaussian elimination with partial pivoting.
/// Returns `None` for a singular system.
#[allow(clippy::needless_range_loop)] // index arithmetic is the algorithm here
fn solve(a: &mut [Vec<f64>], b: &mut [Vec<f64>]) -> Option<()> {
    let n = a.len();
    for col in 0..n {
        let piv = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            if f == 0.0 {
                continue;
            }
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            for k in 0..b[row].len() {
                b[row][k] -= f * b[col][k];
            }
        }
    }
    for col in (0..n).rev() {
        for k in 0..b[col].len() {
            let mut s = b[col][k];
            for j in col + 1..n {
                s -= a[col][j] * b[j][k];
            }
            b[col][k] = s / a[col][col];
        }
    }
    Some(())
}

impl ThinPlate {
    /// Fits the spline through `from[i] -> to[i]`. Returns `None` when the
    /// points are degenerate (fewer than 3, or all on a line, or repeated).
    #[must_use]
    pub fn fit(from: &[Point], to: &[Point]) -> Option<Self> {
        let n = from.len();
        if n < 3 || to.len() != n {
            return None;
        }
        let m = n + 3;
        let mut a = vec![vec![0.0f64; m]; m];
        let mut b = vec![vec![0.0f64; 2]; m];
        for i in 0..n {
            for j in 0..n {
                let dx = (from[i].x - from[j].x) as f64;
                let dy = (from[i].y - from[j].y) as f64;
                a[i][j] = kernel(dx * dx + dy * dy);
            }
            let row = [1.0, from[i].x as f64, from[i].y as f64];
            for k in 0..3 {
                a[i][n + k] = row[k];
                a[n + k][i] = row[k];
            }
            b[i][0] = to[i].x as f64;
            b[i][1] = to[i].y as f64;
        }
        solve(&mut a, &mut b)?;
        Some(ThinPlate {
            ctrl: from.to_vec(),
            wx: b.iter().map(|r| r[0]).collect(),
            wy: b.iter().map(|r| r[1]).collect(),
        })
    }

    /// The image of `p`.
    #[must_use]
    pub fn apply(&self, p: Point) -> Point {
        let n = self.ctrl.len();
        let (px, py) = (p.x as f64, p.y as f64);
        let mut x = self.wx[n] + self.wx[n + 1] * px + self.wx[n + 2] * py;
        let mut y = self.wy[n] + self.wy[n + 1] * px + self.wy[n + 2] * py;
        for (i, c) in self.ctrl.iter().enumerate() {
            let dx = px - c.x as f64;
            let dy = py - c.y as f64;
            let k = kernel(dx * dx + dy * dy);
            x += self.wx[i] * k;
            y += self.wy[i] * k;
        }
        Point::new(x as f32, y as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_control_points_and_reproduces_affine_maps() {
        let from: Vec<Point> = (0..12)
            .map(|i| Point::new((i * 37 % 100) as f32, (i * 53 % 90) as f32))
            .collect();
        // An affine map is reproduced exactly everywhere.
        let aff = |p: Point| Point::new(1.2 * p.x - 0.3 * p.y + 5.0, 0.2 * p.x + 0.9 * p.y - 2.0);
        let to: Vec<Point> = from.iter().map(|&p| aff(p)).collect();
        let t = ThinPlate::fit(&from, &to).unwrap();
        for q in [Point::new(13.0, 71.0), Point::new(-20.0, 5.0)] {
            assert!(t.apply(q).distance(aff(q)) < 1e-2);
        }
        // A bent map passes through its control points.
        let mut bent = to.clone();
        bent[3].y += 10.0;
        let t = ThinPlate::fit(&from, &bent).unwrap();
        for (f, b) in from.iter().zip(&bent) {
            assert!(t.apply(*f).distance(*b) < 1e-2);
        }
    }
}
