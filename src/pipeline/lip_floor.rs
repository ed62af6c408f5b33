//! The lips keep their thickness: the opening may not eat into them.
//!
//! The filter fills the input's opening, and finds it from the landmarks'
//! inner lip grown over the input's dark pixels
//! ([`RenderConfig::grow_opening`](super::render::RenderConfig::grow_opening)).
//! A dark region larger than the mouth then becomes a mouth larger than
//! the person's: dlib puts the inner lip at the edge of whatever is dark,
//! so a generator's smeared dark mouth, or a mouth emptied with a margin
//! for the evaluation, opens the output wider than the real mouth and
//! leaves lips thinner than the person has.
//!
//! Measured (`examples/lip_thickness.rs`, 120 frames of each of 11 clips of
//! `shared/data/talking`, working scale): on the real frames the lower lip
//! keeps its closed-mouth thickness while the mouth speaks (median over
//! open frames 15 to 22 px, within 10 % of the closed frames' on 10 clips),
//! the upper lip keeps 0.8 to 0.9 of it; on the evaluation's emptied frames
//! the landmarks' lower lip is 11.6 to 17.1 px and the opening 1.3 to 1.8
//! times the real one.
//!
//! The teeth photo shows the person's own lips, unemptied and open, so its
//! landmarks give the thickness ([`LipThickness::of_crop_landmarks`],
//! recorded in the teeth database). In each frame the opening is then cut
//! where it would leave a lip thinner than [`LIP_FLOOR`] of the photo's,
//! or than the frame's own landmarks give it ([`kept_thickness`]: the
//! opening grows over dark pixels only up to the landmarks' inner lip
//! where they see the lips thicker),
//! and the cut-off part of the input's opening is filled from the
//! surrounding lip ([`fill_from_outside`]) so that re-synthesis makes lip
//! of it. Where the input's lips are thick enough nothing changes.
//!
//! The floor is what real speech allows, not what scores best. With the
//! clip's widest opening as the photo (a photo showing teeth is a wide
//! one), the real open frames whose lips are thinner than the photo's are
//! 3 to 96 % (the lower lip of vr_face1: its widest frame has a thick
//! one), so a floor of 1 would cut real lips; thinner than 0.8 of the
//! photo's are 0 to 16 % on 10 of the 11 clips (lp_d10_woman, whose widest
//! frame's lips are the thickest of the clip, 53 % upper and 31 % lower).
//! On the evaluation (8 clips, 40 frames, default) the floor of 0.8 moved
//! the mean inner-mouth PSNR from 15.50 to 15.92 dB and the temporal error
//! from 31.77 to 30.89; a floor of 1 would have given 16.08 dB and 30.46.

use crate::face::{Landmarks, LipThickness};
use crate::raster::{polyline_y, GrayImage, Point, RgbImage};

/// The least share of the photo's lip thickness a frame's lips keep.
pub const LIP_FLOOR: f32 = 0.8;

/// The thickness a frame's lips keep, per measured point: [`LIP_FLOOR`]
/// (`floor`) of the photo's (`photo`, when the database recorded it), and
/// never less than the frame's own landmarks give them (`own`).
///
/// Growing the opening over the input's dark pixels
/// ([`RenderConfig::grow_opening`](super::render::RenderConfig::grow_opening))
/// is for a dark region that reaches past the landmarks' inner lip, and
/// it has to stop at the lips: where the dark region eats into lips the
/// landmarks still see as lips, the part past the inner lip is lip the
/// input has lost, not mouth. With the photo's floor alone, a photo with
/// thin lips (a wide smile stretches them) let the opening eat a few px
/// of each lip. On the 8-clip evaluation (40 frames, default) keeping the
/// landmarks' own thickness as well moved the mean inner-mouth PSNR from
/// 15.80 to 16.19 dB and the temporal error from 30.16 to 28.59, and
/// hdtf_wda_markey from 11.76 to 13.40 dB; keeping 1.15 of it, past the
/// landmarks, gave 16.23 dB but a worse teeth-edge median (9.2 px against
/// 7.4), so the landmarks' inner lip is where the opening stops.
#[must_use]
pub fn kept_thickness(photo: Option<LipThickness>, own: LipThickness, floor: f32) -> LipThickness {
    let keep = |p: Option<[f32; 3]>, o: [f32; 3]| -> [f32; 3] {
        std::array::from_fn(|i| o[i].max(p.map_or(0.0, |p| floor * p[i])))
    };
    LipThickness {
        upper: keep(photo.map(|p| p.upper), own.upper),
        lower: keep(photo.map(|p| p.lower), own.lower),
    }
}

/// Where the opening may lie in a crop of `width` x `height` whose
/// landmarks are `lmc` (roll-free crop coordinates), so that each lip keeps
/// `floor` of `lips` (working scale, `scale` crop px per working px): 255
/// allowed, 0 not. Between the mouth corners the allowed band runs from
/// the outer upper lip plus the floor's thickness down to the outer lower
/// lip minus it, the thickness interpolated between the three measured
/// points of each lip and 0 at the corners; outside the corners everything
/// is allowed (the outer lip bounds the opening there).
#[must_use]
pub fn allowed_opening(
    width: u32,
    height: u32,
    lmc: &Landmarks,
    lips: &LipThickness,
    scale: f32,
    floor: f32,
) -> GrayImage {
    let k = floor.max(0.0) * scale;
    let p = |i: usize| lmc.get(i);
    let sorted = |mut v: Vec<Point>| {
        v.sort_by(|a, b| a.x.total_cmp(&b.x));
        v
    };
    let upper_outer = sorted((48..=54).map(p).collect());
    let lower_outer = sorted([54, 55, 56, 57, 58, 59, 48].map(p).to_vec());
    let thick = |xs: [usize; 3], t: [f32; 3]| {
        let mut v: Vec<Point> = vec![Point::new(p(48).x, 0.0), Point::new(p(54).x, 0.0)];
        v.extend(xs.iter().zip(t).map(|(&i, t)| Point::new(p(i).x, t * k)));
        sorted(v)
    };
    let upper_t = thick([50, 51, 52], lips.upper);
    let lower_t = thick([58, 57, 56], lips.lower);
    let (left, right) = (p(48).x.min(p(54).x), p(48).x.max(p(54).x));
    // Each column's band, once: the mask is per pixel, the lips per column.
    let bands: Vec<(f32, f32)> = (0..width)
        .map(|x| {
            let xf = x as f32;
            if xf < left || xf > right {
                return (f32::NEG_INFINITY, f32::INFINITY);
            }
            (
                polyline_y(&upper_outer, xf) + polyline_y(&upper_t, xf),
                polyline_y(&lower_outer, xf) - polyline_y(&lower_t, xf),
            )
        })
        .collect();
    GrayImage::from_fn(width, height, |x, y| {
        let (top, bottom) = bands[x as usize];
        let yf = y as f32;
        image::Luma([if yf >= top && yf <= bottom { 255 } else { 0 }])
    })
}

/// Fills the pixels of `img` where `band` is set from the pixels around
/// them that `known` accepts (by index), layer by layer from the outside
/// in: each pixel takes the mean of its already known 8-neighbours. Pixels
/// no known pixel reaches are left as they are.
pub fn fill_from_outside(img: &mut RgbImage, band: &GrayImage, known: impl Fn(usize) -> bool) {
    let (w, h) = img.dimensions();
    let n = (w * h) as usize;
    let mut state: Vec<bool> = (0..n).map(|i| band.as_raw()[i] < 128 && known(i)).collect();
    let mut todo: Vec<usize> = (0..n).filter(|&i| band.as_raw()[i] >= 128).collect();
    while !todo.is_empty() {
        let mut done = Vec::new();
        let mut rest = Vec::new();
        for &i in &todo {
            let (x, y) = ((i as u32 % w) as i64, (i as u32 / w) as i64);
            let mut sum = [0u32; 3];
            let mut c = 0u32;
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = (ny as u32 * w + nx as u32) as usize;
                    if state[j] {
                        let q = img.as_raw();
                        for k in 0..3 {
                            sum[k] += u32::from(q[3 * j + k]);
                        }
                        c += 1;
                    }
                }
            }
            if c > 0 {
                done.push((i, sum.map(|s| ((s + c / 2) / c) as u8)));
            } else {
                rest.push(i);
            }
        }
        if done.is_empty() {
            break;
        }
        for (i, v) in done {
            img.as_mut()[3 * i..3 * i + 3].copy_from_slice(&v);
            state[i] = true;
        }
        todo = rest;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lips_keep_the_photos_floor_and_at_least_their_own_thickness() {
        let photo = LipThickness {
            upper: [10.0, 10.0, 10.0],
            lower: [20.0, 5.0, 20.0],
        };
        let own = LipThickness {
            upper: [9.0, 7.0, 2.0],
            lower: [12.0, 12.0, 1.0],
        };
        let k = kept_thickness(Some(photo), own, 0.8);
        assert_eq!(k.upper, [9.0, 8.0, 8.0]);
        assert_eq!(k.lower, [16.0, 12.0, 16.0]);
        // No photo thickness: the frame's own.
        assert_eq!(kept_thickness(None, own, 0.8), own);
    }

    /// A mouth 60 px wide: outer upper lip at y 90, outer lower at y 120,
    /// inner lips at 95 and 115, corners at y 105.
    fn mouth() -> Landmarks {
        let mut l = Landmarks([Point::default(); 68]);
        let (x0, x1) = (90.0, 150.0);
        let xs = |i: usize, n: usize| x0 + (x1 - x0) * i as f32 / n as f32;
        l.0[48] = Point::new(x0, 105.0);
        l.0[54] = Point::new(x1, 105.0);
        for (k, i) in (49..=53).enumerate() {
            l.0[i] = Point::new(xs(k + 1, 6), 90.0);
        }
        for (k, i) in [59, 58, 57, 56, 55].into_iter().enumerate() {
            l.0[i] = Point::new(xs(k + 1, 6), 120.0);
        }
        l.0[60] = Point::new(x0 + 2.0, 105.0);
        l.0[64] = Point::new(x1 - 2.0, 105.0);
        for (k, i) in (61..=63).enumerate() {
            l.0[i] = Point::new(xs(k + 2, 6), 95.0);
        }
        for (k, i) in [67, 66, 65].into_iter().enumerate() {
            l.0[i] = Point::new(xs(k + 2, 6), 115.0);
        }
        l
    }

    #[test]
    fn the_photo_thickness_is_measured_from_the_outer_to_the_inner_lip() {
        let t = LipThickness::of_crop_landmarks(&mouth(), 110.0);
        assert_eq!(t.upper, [5.0; 3]);
        assert_eq!(t.lower, [5.0; 3]);
        let half = LipThickness::of_crop_landmarks(&mouth(), 220.0);
        assert_eq!(half.upper, [2.5; 3]);
    }

    #[test]
    fn the_opening_stops_short_of_the_lips_by_the_floor() {
        let l = mouth();
        let lips = LipThickness {
            upper: [8.0; 3],
            lower: [10.0; 3],
        };
        let m = allowed_opening(241, 201, &l, &lips, 1.0, 1.0);
        let on = |x: u32, y: u32| m.get_pixel(x, y).0[0] == 255;
        // At the centre column: from 90 + 8 down to 120 - 10.
        assert!(!on(120, 97) && on(120, 99) && on(120, 109) && !on(120, 111));
        // Toward a corner the thickness falls to 0.
        assert!(on(92, 105));
        // Beyond the corners nothing is cut.
        assert!(on(80, 60) && on(160, 150));
        // A floor of 0 keeps everything between the outer lips.
        let none = allowed_opening(241, 201, &l, &lips, 1.0, 0.0);
        assert!(none.get_pixel(120, 91).0[0] == 255 && none.get_pixel(120, 119).0[0] == 255);
    }

    #[test]
    fn a_band_is_filled_from_outside_only() {
        let mut img = RgbImage::from_pixel(20, 20, image::Rgb([0, 0, 0]));
        // Known: the left half red; the band: columns 10..15; the right
        // part (not known, not band) green and must not bleed in.
        for y in 0..20 {
            for x in 0..20 {
                let c = if x < 10 {
                    [200, 0, 0]
                } else if x >= 15 {
                    [0, 200, 0]
                } else {
                    [0, 0, 0]
                };
                img.put_pixel(x, y, image::Rgb(c));
            }
        }
        let band = GrayImage::from_fn(20, 20, |x, _| {
            image::Luma([if (10..15).contains(&x) { 255 } else { 0 }])
        });
        fill_from_outside(&mut img, &band, |i| i % 20 < 10);
        for y in 0..20 {
            for x in 10..15 {
                assert_eq!(img.get_pixel(x, y).0, [200, 0, 0], "({x}, {y})");
            }
            assert_eq!(img.get_pixel(16, y).0, [0, 200, 0]);
        }
    }
}
