//! Drawing for inspection overlays: dots, lines and boxes on RGB frames.
//!
//! Only what overlays need; anti-aliasing is not worth its cost here, the
//! point is to see where landmarks fall.

use super::{Point, Rgb, RgbImage};

/// Sets one pixel if it lies inside the image.
pub fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A filled square dot of side `2 r + 1` centred on `p`.
pub fn dot(img: &mut RgbImage, p: Point, r: i64, c: Rgb<u8>) {
    let (cx, cy) = (p.x.round() as i64, p.y.round() as i64);
    for y in cy - r..=cy + r {
        for x in cx - r..=cx + r {
            put(img, x, y, c);
        }
    }
}

/// A 1-px line from `a` to `b` (Bresenham).
pub fn line(img: &mut RgbImage, a: Point, b: Point, c: Rgb<u8>) {
    let (mut x0, mut y0) = (a.x.round() as i64, a.y.round() as i64);
    let (x1, y1) = (b.x.round() as i64, b.y.round() as i64);
    let dx = (x1 - x0).abs();
    let dy = -(y1 - y0).abs();
    let sx = if x0 < x1 { 1 } else { -1 };
    let sy = if y0 < y1 { 1 } else { -1 };
    let mut err = dx + dy;
    loop {
        put(img, x0, y0, c);
        if x0 == x1 && y0 == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x0 += sx;
        }
        if e2 <= dx {
            err += dx;
            y0 += sy;
        }
    }
}

/// Lines through `pts` in order, closed back to the first when `closed`.
pub fn polyline(img: &mut RgbImage, pts: &[Point], closed: bool, c: Rgb<u8>) {
    for w in pts.windows(2) {
        line(img, w[0], w[1], c);
    }
    if closed && pts.len() > 2 {
        line(img, pts[pts.len() - 1], pts[0], c);
    }
}

/// The outline of the box with corners `(l, t)` and `(r, b)` (inclusive).
pub fn rect(img: &mut RgbImage, l: i64, t: i64, r: i64, b: i64, c: Rgb<u8>) {
    let p = |x: i64, y: i64| Point::new(x as f32, y as f32);
    polyline(img, &[p(l, t), p(r, t), p(r, b), p(l, b)], true, c);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_hits_both_ends_and_clips() {
        let mut img = RgbImage::new(10, 10);
        let red = Rgb([255, 0, 0]);
        line(&mut img, Point::new(1.0, 1.0), Point::new(8.0, 5.0), red);
        assert_eq!(*img.get_pixel(1, 1), red);
        assert_eq!(*img.get_pixel(8, 5), red);
        line(&mut img, Point::new(-5.0, 3.0), Point::new(20.0, 3.0), red);
        assert!((0..10).all(|x| *img.get_pixel(x, 3) == red));
    }
}
