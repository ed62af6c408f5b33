//! The input's lip colour kept through re-synthesis.
//!
//! ## Why
//! The re-synthesis rebuilds the lips from other people's lip images, and
//! the Poisson blend only matches the frame on the blend ellipse, well
//! outside the lips. So the lips came out in the database's average colour:
//! on sadtalker_art2_RD_Radio31 (a character with deep orange-red lips)
//! they turned pink. Inside the lips there is nothing else to anchor the
//! colour to, so it is taken back from the input.
//!
//! ## How
//! In crop coordinates, after re-synthesis: the mean difference, per
//! channel, between the input crop and the re-synthesised one over the lip
//! ring (inside the outer-lip polygon, outside the inner-lip polygon dilated
//! by [`INNER_MARGIN`] px, whose teeth and cavity are the filter's own) is
//! added to the re-synthesised lips. The weight is 1 on the ring and fades
//! to 0 over [`REACH`] px into the skin (a smoothstep of the chamfer
//! distance to the ring); it is 0 inside the inner-lip polygon and outside
//! the re-synthesised region. The work is done in a window around the lips,
//! with chamfer distances (two passes) rather than disc morphology over the
//! whole crop: 0.30 ms per 241x201 crop, against 12.2 ms for the first
//! version's disc dilations over the whole crop (same minutes, release
//! build). One shift per frame keeps the re-synthesised
//! texture and follows the input's colour from frame to frame.
//!
//! Then [`keep_input_colour`] takes the input's local colour (a box mean
//! of the difference) at every re-synthesised pixel outside the opening:
//! one shift per frame cannot undo a patch of another person's skin that
//! is yellower or greener than the frame's (vr_face1_man_suit showed a
//! yellow-green patch below a mouth corner in every frame).
//!
//! ## Measured
//! The lips keep their colour where re-synthesis had turned them the
//! database's (orange-red lips pink on a SadTalker output), and no clip of
//! the evaluation scores worse (`docs/measurements.md`, "Lip colour").

use crate::raster::{mask, GrayImage, RgbImage};

/// Pixels the inner-lip polygon is dilated by before the lip ring is taken:
/// beyond the shaded cavity's fill, which reaches 4 px past the polygon.
pub const INNER_MARGIN: i32 = 5;

/// Distance from the lip ring at which the shift has faded to 0, px.
pub const REACH: f32 = 8.0;

/// Fewest ring pixels for a shift to be measured.
const MIN_RING: usize = 20;

/// Shifts the lips of `synth` toward the colour of `input` (both crops of
/// the same size). `outer` and `inner` are the outer- and inner-lip polygon
/// masks, `region` the re-synthesised region (0-255). Returns the shift
/// applied (per channel, levels), None when the ring is too small.
pub fn match_lip_colour(
    input: &RgbImage,
    synth: &mut RgbImage,
    outer: &GrayImage,
    inner: &GrayImage,
    region: &GrayImage,
) -> Option<[f32; 3]> {
    let (fw, fh) = (synth.width() as usize, synth.height() as usize);
    // The window: the outer lip's box grown by the fade's reach (every
    // pixel the shift can touch), so the per-frame work is the mouth's.
    let (x0, y0, x1, y1) = mask::bounds(outer, |v| v >= 128)?;
    let [x0, y0, x1, y1] = [x0, y0, x1, y1].map(|v| v as usize);
    let m = REACH as usize + 1;
    let (x0, y0) = (x0.saturating_sub(m), y0.saturating_sub(m));
    let (x1, y1) = ((x1 + m).min(fw - 1), (y1 + m).min(fh - 1));
    let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
    let at = |x: usize, y: usize| (y0 + y) * fw + x0 + x;
    let (o, i, g) = (outer.as_raw(), inner.as_raw(), region.as_raw());
    // The ring: in the outer lip, more than INNER_MARGIN px from the inner.
    let to_inner = chamfer(w, h, |x, y| i[at(x, y)] >= 128);
    let ring: Vec<bool> = (0..w * h)
        .map(|k| o[at(k % w, k / w)] >= 128 && to_inner[k] > 3 * INNER_MARGIN as u32)
        .collect();
    let n = ring.iter().filter(|&&r| r).count();
    if n < MIN_RING {
        return None;
    }
    let (a, b) = (input.as_raw(), synth.as_raw());
    let mut sum = [0f64; 3];
    for (k, _) in ring.iter().enumerate().filter(|(_, &r)| r) {
        let p = 3 * at(k % w, k / w);
        for c in 0..3 {
            sum[c] += f64::from(a[p + c]) - f64::from(b[p + c]);
        }
    }
    let shift = sum.map(|v| (v / n as f64) as f32);
    // The weight: 1 on the ring, a smoothstep down to 0 at REACH px from it.
    let to_ring = chamfer(w, h, |x, y| ring[y * w + x]);
    let out = synth.as_mut();
    for (k, &dr) in to_ring.iter().enumerate() {
        let q = at(k % w, k / w);
        if i[q] >= 128 || g[q] == 0 {
            continue;
        }
        let d = dr as f32 / 3.0;
        if d >= REACH {
            continue;
        }
        let t = 1.0 - d / REACH;
        let wt = t * t * (3.0 - 2.0 * t) * f32::from(g[q]) / 255.0;
        for (v, &sc) in out[3 * q..3 * q + 3].iter_mut().zip(&shift) {
            *v = (f32::from(*v) + wt * sc).round().clamp(0.0, 255.0) as u8;
        }
    }
    Some(shift)
}

/// Radius of the box over which [`keep_input_colour`] takes the input's
/// local colour, px at the crop's scale: the re-synthesised detail finer
/// than about twice this stays the database's.
pub const LOCAL_RADIUS: usize = 4;

/// Moves `synth` to the input's local colour outside the opening: at every
/// pixel of `region` (the re-synthesised region, 0-255) more than
/// [`INNER_MARGIN`] px from `inner` (the inner-lip polygon), the mean of
/// `input - synth`, per channel, over the pixels around it (a box of
/// [`LOCAL_RADIUS`]) that are as far from the opening and in the region,
/// weighted by the region.
///
/// The lip database is of other people filmed under other light: a patch
/// of another person's skin can be yellower or greener than the frame's,
/// and the one shift per frame of [`match_lip_colour`] cannot undo a local
/// cast. Around the opening the input is the frame's own lips and skin, so
/// its low frequencies are kept there and the database gives only the
/// detail; in and near the opening (the filter's own teeth and cavity, the
/// input's empty mouth) nothing changes. The work is done in the region's
/// bounding box.
pub fn keep_input_colour(
    input: &RgbImage,
    synth: &mut RgbImage,
    inner: &GrayImage,
    region: &GrayImage,
) {
    let fw = synth.width() as usize;
    let (g, i) = (region.as_raw(), inner.as_raw());
    let Some((x0, y0, x1, y1)) = mask::bounds(region, |v| v > 0) else {
        return;
    };
    let [x0, y0, x1, y1] = [x0, y0, x1, y1].map(|v| v as usize);
    let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
    let at = |x: usize, y: usize| (y0 + y) * fw + x0 + x;
    let to_inner = chamfer(w, h, |x, y| i[at(x, y)] >= 128);
    let known = |k: usize| to_inner[k] > 3 * INNER_MARGIN as u32 && g[at(k % w, k / w)] > 0;
    // Integral images of the difference and of the count, over the known
    // pixels of the window.
    let (a, b) = (input.as_raw(), synth.as_raw());
    let stride = w + 1;
    let mut sum = vec![[0i32; 4]; stride * (h + 1)];
    for y in 0..h {
        let mut row = [0i32; 4];
        for x in 0..w {
            if known(y * w + x) {
                let q = 3 * at(x, y);
                for c in 0..3 {
                    row[c] += i32::from(a[q + c]) - i32::from(b[q + c]);
                }
                row[3] += 1;
            }
            let above = sum[y * stride + x + 1];
            sum[(y + 1) * stride + x + 1] = std::array::from_fn(|c| above[c] + row[c]);
        }
    }
    let r = LOCAL_RADIUS;
    let out = synth.as_mut();
    for y in 0..h {
        let (ya, yb) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            if !known(y * w + x) {
                continue;
            }
            let (xa, xb) = (x.saturating_sub(r), (x + r + 1).min(w));
            let s = |yy: usize, xx: usize| sum[yy * stride + xx];
            let (s11, s01, s10, s00) = (s(yb, xb), s(ya, xb), s(yb, xa), s(ya, xa));
            let n = s11[3] - s01[3] - s10[3] + s00[3];
            if n < 1 {
                continue;
            }
            let q = at(x, y);
            let wt = f32::from(g[q]) / 255.0 / n as f32;
            for c in 0..3 {
                let d = (s11[c] - s01[c] - s10[c] + s00[c]) as f32;
                let v = f32::from(out[3 * q + c]) + wt * d;
                out[3 * q + c] = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// The chamfer distance of every pixel of a `w x h` window to the nearest
/// one where `on` holds (nothing beyond the window counts: the window is
/// larger than any distance that matters).
fn chamfer(w: usize, h: usize, on: impl Fn(usize, usize) -> bool) -> Vec<u32> {
    let mut d = Vec::new();
    mask::chamfer_distance_into(w, h, |k| on(k % w, k / w), false, &mut d);
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::Point;
    use image::{Luma, Rgb};

    fn ellipse_pts(cx: f32, cy: f32, rx: f32, ry: f32) -> Vec<Point> {
        (0..32)
            .map(|k| {
                let a = 2.0 * std::f32::consts::PI * k as f32 / 32.0;
                Point::new(cx + rx * a.cos(), cy + ry * a.sin())
            })
            .collect()
    }

    #[test]
    fn a_local_cast_takes_the_inputs_colour_and_keeps_its_detail() {
        let (w, h) = (60, 40);
        let skin = [180u8, 140, 120];
        let input = RgbImage::from_pixel(w, h, Rgb(skin));
        // The re-synthesis: a checkerboard of +-10 over the skin, a
        // green-yellow patch at 4..20 x 4..20, and its own opening pixels.
        let opening = GrayImage::from_fn(w, h, |x, y| {
            Luma([if (30..50).contains(&x) && (15..25).contains(&y) {
                255
            } else {
                0
            }])
        });
        let synth0 = RgbImage::from_fn(w, h, |x, y| {
            let t: i32 = if (x + y) % 2 == 0 { 10 } else { -10 };
            let cast: [i32; 3] = if (4..20).contains(&x) && (4..20).contains(&y) {
                [-5, 20, -10]
            } else {
                [0, 0, 0]
            };
            if opening.get_pixel(x, y).0[0] >= 128 {
                return Rgb([60, 30, 30]);
            }
            Rgb(std::array::from_fn(|k| {
                (i32::from(skin[k]) + t + cast[k]) as u8
            }))
        });
        let region = GrayImage::from_pixel(w, h, Luma([255]));
        let mut synth = synth0.clone();
        keep_input_colour(&input, &mut synth, &opening, &region);
        // The patch's centre: the input's colour on average, the texture kept.
        let mean = |img: &RgbImage, k: usize| {
            (10..14)
                .flat_map(|y| (10..14).map(move |x| (x, y)))
                .map(|(x, y)| f32::from(img.get_pixel(x, y).0[k]))
                .sum::<f32>()
                / 16.0
        };
        for (k, &v) in skin.iter().enumerate() {
            assert!((mean(&synth, k) - f32::from(v)).abs() < 2.0, "channel {k}");
        }
        let (a, b) = (synth.get_pixel(11, 11).0[0], synth.get_pixel(12, 11).0[0]);
        assert!(a.abs_diff(b) >= 15, "the detail is gone: {a} {b}");
        // The opening is the filter's own.
        assert_eq!(synth.get_pixel(40, 20), synth0.get_pixel(40, 20));
    }

    #[test]
    fn the_lips_take_the_inputs_colour_and_nothing_else_moves() {
        let (w, h) = (140, 110);
        let outer = mask::polygon(w, h, &ellipse_pts(70.0, 55.0, 36.0, 20.0));
        let inner = mask::polygon(w, h, &ellipse_pts(70.0, 55.0, 20.0, 4.0));
        let region = mask::polygon(w, h, &ellipse_pts(70.0, 55.0, 55.0, 40.0));
        // Input: red lips on skin, teeth inside. Synthesis: pink lips with
        // a texture, other teeth, the same skin.
        let skin = Rgb([200, 160, 140]);
        let paint = |lip: [u8; 3], teeth: [u8; 3], texture: bool| {
            RgbImage::from_fn(w, h, |x, y| {
                if inner.get_pixel(x, y).0[0] >= 128 {
                    Rgb(teeth)
                } else if outer.get_pixel(x, y).0[0] >= 128 {
                    let t = if texture {
                        ((x * 7 + y * 3) % 11) as u8
                    } else {
                        0
                    };
                    Rgb([lip[0] + t, lip[1] + t, lip[2] + t])
                } else {
                    skin
                }
            })
        };
        let input = paint([180, 40, 40], [230, 225, 210], false);
        let synth0 = paint([190, 110, 120], [200, 200, 200], true);
        let mut synth = synth0.clone();
        let shift = match_lip_colour(&input, &mut synth, &outer, &inner, &region).expect("ring");
        assert!((shift[1] + 75.0).abs() < 2.0, "green shift {shift:?}");
        // Deep inside the ring the lips' mean colour is the input's (the
        // synthesis's texture kept on top of it).
        let ring_deep = mask::morph(&outer, -4);
        let inner_wide = mask::morph(&inner, 6);
        let (mut d, mut n) = ([0f64; 3], 0usize);
        for (x, y, p) in synth.enumerate_pixels() {
            if ring_deep.get_pixel(x, y).0[0] >= 128 && inner_wide.get_pixel(x, y).0[0] < 128 {
                for ((v, &a), &b) in d.iter_mut().zip(&p.0).zip(&input.get_pixel(x, y).0) {
                    *v += f64::from(a) - f64::from(b);
                }
                n += 1;
            }
        }
        assert!(n > 100, "{n} deep ring pixels");
        for (c, v) in d.iter().enumerate() {
            let m = v / n as f64;
            assert!(m.abs() < 2.0, "channel {c}: mean difference {m}");
        }
        // The teeth, and the skin beyond the feather, are untouched.
        let near = mask::morph(&outer, REACH as i32 + 2);
        for (x, y, p) in synth.enumerate_pixels() {
            let far = near.get_pixel(x, y).0[0] < 128;
            if inner.get_pixel(x, y).0[0] >= 128 || far {
                assert_eq!(p, synth0.get_pixel(x, y), "({x}, {y})");
            }
        }
    }

    #[test]
    fn outside_the_resynthesised_region_or_without_lips_nothing_changes() {
        let (w, h) = (80, 60);
        let outer = mask::polygon(w, h, &ellipse_pts(40.0, 30.0, 20.0, 10.0));
        let inner = mask::polygon(w, h, &ellipse_pts(40.0, 30.0, 12.0, 3.0));
        let input = RgbImage::from_pixel(w, h, Rgb([180, 40, 40]));
        let synth0 = RgbImage::from_pixel(w, h, Rgb([190, 110, 120]));
        let mut synth = synth0.clone();
        let none = GrayImage::from_pixel(w, h, Luma([0]));
        assert!(match_lip_colour(&input, &mut synth, &outer, &inner, &none).is_some());
        assert_eq!(synth, synth0);
        let tiny = mask::polygon(w, h, &ellipse_pts(40.0, 30.0, 2.0, 1.0));
        assert!(match_lip_colour(&input, &mut synth, &tiny, &inner, &none).is_none());
    }
}
