//! Poisson blending on real frames: a mouth crop of one oracle frame into
//! another, inside, touching and leaving the frame.

mod common;

use innermouth::poisson::{
    blend_into, ellipse_mask, BoundarySmoothing, PoissonBlender, PoissonOptions,
};
use innermouth::raster::read_rgb;

#[test]
fn real_blend_converges_everywhere() {
    let Some(a) = common::shared("oracle/landmarks/hdtf_rd_radio2_f050.png") else {
        return;
    };
    let Some(b) = common::shared("oracle/landmarks/hdtf_wda_markey_f060.png") else {
        return;
    };
    let frame = read_rgb(a).expect("frame");
    let other = read_rgb(b).expect("other");
    let source = image::imageops::crop_imm(&other, 149, 308, 241, 201).to_image();
    let mask = ellipse_mask(241, 201);
    for mixed in [false, true] {
        let opts = PoissonOptions {
            mixed_gradients: mixed,
            ..PoissonOptions::default()
        };
        for origin in [(97, 265), (0, 0), (-60, -40), (400, 400), (271, 311)] {
            let mut out = frame.clone();
            let s = blend_into(&mut out, &source, origin, &mask, &opts).expect("blend");
            assert!(s.pixels > 1000, "{origin:?}");
            assert!(
                s.residual.iter().all(|&r| r <= 1e-5),
                "{origin:?}: {:?}",
                s.residual
            );
            // Continuity with the frame: on the region's inner ring the result
            // is much closer to the frame than the pasted source is.
            let inside = |x: i32, y: i32| {
                let (sx, sy) = (x - origin.0, y - origin.1);
                x >= 0
                    && y >= 0
                    && x < 512
                    && y < 512
                    && sx >= 0
                    && sy >= 0
                    && sx < 241
                    && sy < 201
                    && mask.get_pixel(sx as u32, sy as u32).0[0] >= 128
            };
            let (mut d_out, mut d_src, mut n) = (0.0, 0.0, 0.0);
            for (x, y, p) in out.enumerate_pixels() {
                let (x, y) = (x as i32, y as i32);
                if !inside(x, y) {
                    continue;
                }
                let ring = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                    .iter()
                    .any(|&(qx, qy)| qx >= 0 && qy >= 0 && qx < 512 && qy < 512 && !inside(qx, qy));
                if !ring {
                    continue;
                }
                let s_px = source
                    .get_pixel((x - origin.0) as u32, (y - origin.1) as u32)
                    .0;
                let f_px = frame.get_pixel(x as u32, y as u32).0;
                for c in 0..3 {
                    d_out += (p.0[c] as f64 - f_px[c] as f64).abs();
                    d_src += (s_px[c] as f64 - f_px[c] as f64).abs();
                    n += 1.0;
                }
            }
            assert!(
                d_out / n < 0.5 * d_src / n,
                "{origin:?} mixed={mixed}: ring error {} vs source {}",
                d_out / n,
                d_src / n
            );
        }
    }
}

/// Boundary smoothing: on a flickering frame (brightness alternating by 6
/// levels) the region's frame-to-frame change beyond what the motion causes
/// shrinks, with the region fixed and with it moving every frame.
#[test]
fn smoothing_reduces_flicker() {
    let Some(a) = common::shared("oracle/landmarks/hdtf_rd_radio2_f050.png") else {
        return;
    };
    let frame = read_rgb(a).expect("frame");
    let source = image::imageops::crop_imm(&frame, 97, 265, 241, 201).to_image();
    let mask = ellipse_mask(241, 201);
    for moving in [false, true] {
        let flicker = |smooth: Option<BoundarySmoothing>, light: u8| {
            let mut blender = PoissonBlender::new(PoissonOptions::default(), smooth).expect("opts");
            let mut prev: Option<image::RgbImage> = None;
            let mut total = 0.0;
            for f in 0..8 {
                let mut fr = frame.clone();
                let delta = if f % 2 == 0 { 0u8 } else { light };
                fr.pixels_mut()
                    .for_each(|p| p.0.iter_mut().for_each(|v| *v = v.saturating_add(delta)));
                // Moving: the region wanders by up to two pixels, as the mouth
                // ellipse does in the filter (the smoothing state must survive).
                let origin = if moving {
                    (
                        97 + [0, 1, 2, 1, 0, -1, -2, -1][f],
                        265 + [0, 0, 1, 2, 1, 0, -1, -1][f],
                    )
                } else {
                    (97, 265)
                };
                blender
                    .blend_into(&mut fr, &source, origin, &mask)
                    .expect("blend");
                let region = image::imageops::crop_imm(&fr, 157, 315, 121, 101).to_image();
                if let Some(p) = &prev {
                    total += p
                        .as_raw()
                        .iter()
                        .zip(region.as_raw())
                        .map(|(&a, &b)| (a as f64 - b as f64).abs())
                        .sum::<f64>()
                        / region.as_raw().len() as f64;
                }
                prev = Some(region);
            }
            total / 7.0
        };
        // The change a moving region causes by itself (no flicker) is not
        // flicker: it is subtracted.
        let motion = flicker(None, 0);
        let plain = flicker(None, 6) - motion;
        let smooth = flicker(Some(BoundarySmoothing::default()), 6) - motion;
        eprintln!(
            "moving={moving}: change from motion {motion:.3}; flicker per frame {plain:.3}, smoothed {smooth:.3}"
        );
        assert!(plain > 2.0, "moving={moving}: {plain}");
        assert!(smooth < plain * 0.6, "moving={moving}: {smooth} vs {plain}");
    }
}
