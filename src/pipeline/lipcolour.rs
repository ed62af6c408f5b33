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
//! to 0 over `5 x` [`FEATHER`] px into the skin (the ring grown by three
//! times the feather, then blurred twice by a box of that half-width); it is 0
//! inside the inner-lip polygon and outside the re-synthesised region. One shift per frame keeps the re-synthesised
//! texture and follows the input's colour from frame to frame.
//!
//! ## Measured
//! `innermouth eval` (the 5 HDTF and 3 video-retalking clips, 40 frames,
//! 1312-entry lip database), default method: mouth-ellipse PSNR 22.80 dB
//! without, 22.91 with, no clip worse (+0.00 to +0.43); inner-polygon PSNR
//! 16.71 -> 16.72 and temporal error 28.86 -> 28.85 (real footage's lips
//! are close to the database's already). On the SadTalker clip the lips
//! keep their orange-red where they had turned pink (every 25th frame
//! looked at, no seam at the feather). The paper preset does without it.

use crate::raster::{mask, GrayImage, RgbImage};

/// Pixels the inner-lip polygon is dilated by before the lip ring is taken:
/// beyond the shaded cavity's fill, which reaches 4 px past the polygon.
pub const INNER_MARGIN: i32 = 5;

/// Half-width of the box blur (applied twice) that feathers the weight, px.
pub const FEATHER: i32 = 2;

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
    let (w, h) = synth.dimensions();
    let inner_d = mask::morph(inner, INNER_MARGIN);
    let mut ring = GrayImage::new(w, h);
    let mut n = 0usize;
    let mut sum = [0f64; 3];
    for ((((r, o), i), a), b) in ring
        .pixels_mut()
        .zip(outer.pixels())
        .zip(inner_d.pixels())
        .zip(input.pixels())
        .zip(synth.pixels())
    {
        if o.0[0] >= 128 && i.0[0] < 128 {
            r.0[0] = 255;
            n += 1;
            for ((v, &x), &y) in sum.iter_mut().zip(&a.0).zip(&b.0) {
                *v += f64::from(x) - f64::from(y);
            }
        }
    }
    if n < MIN_RING {
        return None;
    }
    let shift = sum.map(|v| (v / n as f64) as f32);
    // The ring grown by more than the blur's reach (the two boxes reach
    // 2 x FEATHER px along each axis, 2.8 x FEATHER diagonally), then
    // blurred: 1 on the whole ring, fading to 0 over 5 x FEATHER px beyond.
    let grown: Vec<f32> = mask::morph(&ring, 3 * FEATHER)
        .pixels()
        .map(|p| f32::from(p.0[0]) / 255.0)
        .collect();
    let mut weight = box_blur(&grown, w as usize, h as usize, FEATHER);
    weight = box_blur(&weight, w as usize, h as usize, FEATHER);
    for (((p, &wt), i), g) in synth
        .pixels_mut()
        .zip(&weight)
        .zip(inner.pixels())
        .zip(region.pixels())
    {
        let k = if i.0[0] >= 128 {
            0.0
        } else {
            wt * f32::from(g.0[0]) / 255.0
        };
        if k > 0.0 {
            for (v, &d) in p.0.iter_mut().zip(&shift) {
                *v = (f32::from(*v) + k * d).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Some(shift)
}

/// Separable box blur of `v` (`w x h`) with half-width `r`, borders clamped
/// to the image (the mean over the part of the box inside it).
fn box_blur(v: &[f32], w: usize, h: usize, r: i32) -> Vec<f32> {
    let r = r.max(0) as usize;
    let mut tmp = vec![0f32; v.len()];
    for y in 0..h {
        let row = &v[y * w..(y + 1) * w];
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
            tmp[y * w + x] = row[a..=b].iter().sum::<f32>() / (b - a + 1) as f32;
        }
    }
    let mut out = vec![0f32; v.len()];
    for x in 0..w {
        for y in 0..h {
            let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
            let s: f32 = (a..=b).map(|yy| tmp[yy * w + x]).sum();
            out[y * w + x] = s / (b - a + 1) as f32;
        }
    }
    out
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
        let near = mask::morph(&outer, 5 * FEATHER + 1);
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
