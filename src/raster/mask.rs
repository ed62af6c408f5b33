//! Masks: polygons and ellipses rasterised with soft (area-coverage) edges,
//! dilation and erosion by a radius.
//!
//! Coverage is measured by 4x4 supersampling per pixel, so a mask edge is a
//! 1-px ramp rather than a staircase: blends and alpha layers built from
//! these masks do not show jaggies. A pixel `(x, y)` covers the square
//! `[x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]`, matching [`super::Point`]'s
//! convention that pixel centres sit at integer coordinates.

use super::{GrayImage, Point};

const SUB: usize = 4;

/// Fills `mask` (0-255 coverage) with the polygon `pts`, replacing its content.
pub fn fill_polygon_into(mask: &mut GrayImage, pts: &[Point]) {
    mask.pixels_mut().for_each(|p| p.0[0] = 0);
    if pts.len() < 3 {
        return;
    }
    let (w, h) = (mask.width() as i64, mask.height() as i64);
    let min_x = pts.iter().map(|p| p.x).fold(f32::MAX, f32::min).floor() as i64 - 1;
    let max_x = pts.iter().map(|p| p.x).fold(f32::MIN, f32::max).ceil() as i64 + 1;
    let min_y = pts.iter().map(|p| p.y).fold(f32::MAX, f32::min).floor() as i64 - 1;
    let max_y = pts.iter().map(|p| p.y).fold(f32::MIN, f32::max).ceil() as i64 + 1;
    // Scanlines: per sub-sample row, the edges' crossings (the very
    // expression `inside_polygon` evaluates), sorted; a sample is inside
    // when an odd number of crossings lie to its right. The same coverage
    // as testing every sample against every edge, at a fraction of the cost.
    let (x0, x1) = (min_x.max(0), max_x.min(w - 1));
    if x1 < x0 {
        return;
    }
    let mut hits = vec![0u32; (x1 - x0 + 1) as usize];
    let mut cross: Vec<f32> = Vec::with_capacity(pts.len());
    for y in min_y.max(0)..=max_y.min(h - 1) {
        hits.fill(0);
        for sy in 0..SUB {
            let fy = y as f32 - 0.5 + (sy as f32 + 0.5) / SUB as f32;
            cross.clear();
            let mut j = pts.len() - 1;
            for i in 0..pts.len() {
                let (a, b) = (pts[i], pts[j]);
                if (a.y > fy) != (b.y > fy) {
                    let t = (fy - a.y) / (b.y - a.y);
                    cross.push(a.x + t * (b.x - a.x));
                }
                j = i;
            }
            if cross.is_empty() {
                continue;
            }
            cross.sort_by(f32::total_cmp);
            for (k, x) in (x0..=x1).enumerate() {
                for sx in 0..SUB {
                    let fx = x as f32 - 0.5 + (sx as f32 + 0.5) / SUB as f32;
                    let right = cross.len() - cross.partition_point(|&c| c <= fx);
                    hits[k] += (right % 2) as u32;
                }
            }
        }
        for (k, x) in (x0..=x1).enumerate() {
            mask.put_pixel(
                x as u32,
                y as u32,
                image::Luma([((hits[k] * 255 + 8) / (SUB * SUB) as u32) as u8]),
            );
        }
    }
}

/// A `width x height` mask of the polygon `pts`.
#[must_use]
pub fn polygon(width: u32, height: u32, pts: &[Point]) -> GrayImage {
    let mut m = GrayImage::new(width, height);
    fill_polygon_into(&mut m, pts);
    m
}

/// A `width x height` mask of the axis-aligned ellipse with centre `c` and
/// radii `rx`, `ry`.
#[must_use]
pub fn ellipse(width: u32, height: u32, c: Point, rx: f32, ry: f32) -> GrayImage {
    let mut m = GrayImage::new(width, height);
    if rx <= 0.0 || ry <= 0.0 {
        return m;
    }
    for (x, y, p) in m.enumerate_pixels_mut() {
        let mut hits = 0u32;
        for sy in 0..SUB {
            for sx in 0..SUB {
                let fx = x as f32 - 0.5 + (sx as f32 + 0.5) / SUB as f32 - c.x;
                let fy = y as f32 - 0.5 + (sy as f32 + 0.5) / SUB as f32 - c.y;
                hits += ((fx / rx).powi(2) + (fy / ry).powi(2) <= 1.0) as u32;
            }
        }
        p.0[0] = ((hits * 255 + 8) / (SUB * SUB) as u32) as u8;
    }
    m
}

/// Grows (`radius > 0`) or shrinks (`radius < 0`) the set of pixels with
/// value >= 128 by `|radius|` px (Euclidean disc), giving a hard 0/255 mask.
#[must_use]
pub fn morph(mask: &GrayImage, radius: i32) -> GrayImage {
    let (w, h) = (mask.width() as i32, mask.height() as i32);
    let r = radius.abs();
    let grow = radius > 0;
    let on = |x: i32, y: i32| -> bool {
        x >= 0 && y >= 0 && x < w && y < h && mask.get_pixel(x as u32, y as u32).0[0] >= 128
    };
    let mut out = GrayImage::new(mask.width(), mask.height());
    let offsets: Vec<(i32, i32)> = (-r..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
        .filter(|(dx, dy)| dx * dx + dy * dy <= r * r)
        .collect();
    for y in 0..h {
        for x in 0..w {
            let v = if grow {
                offsets.iter().any(|(dx, dy)| on(x + dx, y + dy))
            } else {
                offsets.iter().all(|(dx, dy)| {
                    let (xx, yy) = (x + dx, y + dy);
                    // Outside the image does not erode: a region touching the
                    // border keeps its border pixels.
                    if xx < 0 || yy < 0 || xx >= w || yy >= h {
                        true
                    } else {
                        on(xx, yy)
                    }
                })
            };
            out.put_pixel(x as u32, y as u32, image::Luma([if v { 255 } else { 0 }]));
        }
    }
    out
}

/// Chamfer (3-4 metric: 3 per px straight, 4 diagonally) distance of every
/// pixel of a `w x h` row-major grid to the nearest seed (`seed(k)` true
/// for index `k`), into `d` (0 on the seeds). `border_is_seed`: whether the
/// pixels just beyond the grid's edge count as seeds (distances to a
/// region's outside, where the image's edge is outside) or as nothing
/// (distances within a window chosen larger than any that matters).
pub fn chamfer_distance_into(
    w: usize,
    h: usize,
    seed: impl Fn(usize) -> bool,
    border_is_seed: bool,
    d: &mut Vec<u32>,
) {
    const FAR: u32 = u32::MAX / 4;
    let beyond = if border_is_seed { 0 } else { FAR };
    d.clear();
    d.extend((0..w * h).map(|k| if seed(k) { 0 } else { FAR }));
    let at = |d: &Vec<u32>, x: isize, y: isize| -> u32 {
        if x < 0 || y < 0 || x as usize >= w || y as usize >= h {
            beyond
        } else {
            d[y as usize * w + x as usize]
        }
    };
    for y in 0..h as isize {
        for x in 0..w as isize {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let v = (at(d, x - 1, y) + 3)
                .min(at(d, x, y - 1) + 3)
                .min(at(d, x - 1, y - 1) + 4)
                .min(at(d, x + 1, y - 1) + 4);
            d[i] = d[i].min(v);
        }
    }
    for y in (0..h as isize).rev() {
        for x in (0..w as isize).rev() {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let v = (at(d, x + 1, y) + 3)
                .min(at(d, x, y + 1) + 3)
                .min(at(d, x + 1, y + 1) + 4)
                .min(at(d, x - 1, y + 1) + 4);
            d[i] = d[i].min(v);
        }
    }
}

/// Number of pixels with value >= 128.
#[must_use]
pub fn count(mask: &GrayImage) -> usize {
    mask.pixels().filter(|p| p.0[0] >= 128).count()
}

/// The bounding box `(x0, y0, x1, y1)` (inclusive) of the pixels whose
/// value `on` accepts; None when it accepts none.
#[must_use]
pub fn bounds(mask: &GrayImage, on: impl Fn(u8) -> bool) -> Option<(u32, u32, u32, u32)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for (x, y, p) in mask.enumerate_pixels() {
        if on(p.0[0]) {
            let r = b.get_or_insert((x, y, x, y));
            *r = (r.0.min(x), r.1.min(y), r.2.max(x), r.3.max(y));
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn bounds_box_the_accepted_pixels_only() {
        let mut m = GrayImage::new(20, 10);
        assert_eq!(bounds(&m, |v| v > 0), None);
        m.put_pixel(3, 7, image::Luma([255]));
        m.put_pixel(12, 2, image::Luma([100]));
        assert_eq!(bounds(&m, |v| v > 0), Some((3, 2, 12, 7)));
        assert_eq!(bounds(&m, |v| v >= 128), Some((3, 7, 3, 7)));
    }

    fn inside_polygon(pts: &[Point], x: f32, y: f32) -> bool {
        // Even-odd rule.
        let mut inside = false;
        let n = pts.len();
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (pts[i], pts[j]);
            if (a.y > y) != (b.y > y) {
                let t = (y - a.y) / (b.y - a.y);
                if x < a.x + t * (b.x - a.x) {
                    inside = !inside;
                }
            }
            j = i;
        }
        inside
    }

    /// The obvious fill: every sub-sample against every edge.
    fn fill_reference(w: u32, h: u32, pts: &[Point]) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let mut hits = 0u32;
            for sy in 0..SUB {
                for sx in 0..SUB {
                    let fx = x as f32 - 0.5 + (sx as f32 + 0.5) / SUB as f32;
                    let fy = y as f32 - 0.5 + (sy as f32 + 0.5) / SUB as f32;
                    hits += u32::from(inside_polygon(pts, fx, fy));
                }
            }
            image::Luma([((hits * 255 + 8) / (SUB * SUB) as u32) as u8])
        })
    }

    proptest! {
        #[test]
        fn the_scanline_fill_equals_testing_every_sample(
            raw in prop::collection::vec((-5.0f32..45.0, -5.0f32..35.0), 3..13),
            snap in any::<bool>(),
        ) {
            // Snapped vertices put edges through sample rows and columns.
            let pts: Vec<Point> = raw
                .iter()
                .map(|&(x, y)| if snap {
                    Point::new((x * 8.0).round() / 8.0, (y * 8.0).round() / 8.0)
                } else {
                    Point::new(x, y)
                })
                .collect();
            prop_assert_eq!(polygon(40, 30, &pts), fill_reference(40, 30, &pts));
        }
    }

    #[test]
    fn chamfer_distances_from_a_seed_and_from_the_border() {
        let (w, h) = (9usize, 7usize);
        let mut d = Vec::new();
        // One seed: the exact 3-4 distance 3 (max - min) + 4 min.
        chamfer_distance_into(w, h, |k| k == 3 * w + 4, false, &mut d);
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = ((x as i64 - 4).unsigned_abs(), (y as i64 - 3).unsigned_abs());
                let want = 3 * (dx.max(dy) - dx.min(dy)) + 4 * dx.min(dy);
                assert_eq!(u64::from(d[y * w + x]), want, "({x}, {y})");
            }
        }
        // No seed inside, the border a seed: 3 per px to the nearest edge.
        chamfer_distance_into(w, h, |_| false, true, &mut d);
        for y in 0..h {
            for x in 0..w {
                let m = x.min(y).min(w - 1 - x).min(h - 1 - y) + 1;
                assert_eq!(d[y * w + x] as usize, 3 * m, "({x}, {y})");
            }
        }
    }

    #[test]
    fn square_polygon_has_its_area_and_soft_edges() {
        let sq = [
            Point::new(2.0, 2.0),
            Point::new(12.0, 2.0),
            Point::new(12.0, 7.0),
            Point::new(2.0, 7.0),
        ];
        let m = polygon(20, 10, &sq);
        let area: f64 = m.pixels().map(|p| p.0[0] as f64 / 255.0).sum();
        assert!((area - 50.0).abs() < 0.5, "area {area}");
        // Edge pixels at x = 2 are half covered.
        let v = m.get_pixel(2, 4).0[0];
        assert!((120..=135).contains(&v), "edge coverage {v}");
        assert_eq!(m.get_pixel(7, 4).0[0], 255);
        assert_eq!(m.get_pixel(15, 4).0[0], 0);
    }

    #[test]
    fn ellipse_area_and_morphology() {
        let m = ellipse(101, 81, Point::new(50.0, 40.0), 30.0, 20.0);
        let area: f64 = m.pixels().map(|p| p.0[0] as f64 / 255.0).sum();
        let exact = std::f64::consts::PI * 600.0;
        assert!((area - exact).abs() < 0.01 * exact);
        let grown = count(&morph(&m, 3));
        let shrunk = count(&morph(&m, -3));
        let exact_grown = std::f64::consts::PI * 33.0 * 23.0;
        let exact_shrunk = std::f64::consts::PI * 27.0 * 17.0;
        assert!(
            (grown as f64 - exact_grown).abs() < 0.03 * exact_grown,
            "{grown}"
        );
        assert!(
            (shrunk as f64 - exact_shrunk).abs() < 0.03 * exact_shrunk,
            "{shrunk}"
        );
    }
}
