//! The Poisson blend against a dense Gaussian-elimination solve of the same
//! discrete equations, on small random images, masks and placements
//! (including regions that touch or leave the frame).

use innermouth::poisson::{self, ellipse_mask, PoissonBlender, PoissonOptions};
use innermouth::raster::{GrayImage, RgbImage};
use proptest::prelude::*;

fn noise(w: u32, h: u32, seed: u64) -> RgbImage {
    let mut x = seed | 1;
    RgbImage::from_fn(w, h, |px, py| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // Smooth ramp plus noise so that values stay away from 0 and 255 mostly.
        let base = 60 + (px * 7 + py * 5) % 120;
        let n = (x >> 59) as u32;
        image::Rgb([
            (base + n) as u8,
            (base / 2 + 3 * n) as u8,
            (200 - base / 2 + n) as u8,
        ])
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn matches_dense_solve(
        fw in 4u32..20, fh in 4u32..20, sw in 2u32..14, sh in 2u32..14,
        ox in -6i32..20, oy in -6i32..20, seed in any::<u64>(), mixed in any::<bool>(), ellipse in any::<bool>(),
    ) {
        let frame = noise(fw, fh, seed);
        let source = noise(sw, sh, seed.rotate_left(17));
        let mask = if ellipse {
            ellipse_mask(sw, sh)
        } else {
            let mut x = seed ^ 0x9e3779b97f4a7c15;
            GrayImage::from_fn(sw, sh, |_, _| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                image::Luma([if (x >> 62) != 0 { 255 } else { 0 }])
            })
        };
        let opts = PoissonOptions { mixed_gradients: mixed, ..PoissonOptions::default() };
        let reference = poisson::dense_reference(&frame, &source, (ox, oy), &mask, mixed);
        let mut out = frame.clone();
        let res = poisson::blend_into(&mut out, &source, (ox, oy), &mask, &opts);
        if reference.len() == (fw * fh) as usize {
            prop_assert!(res.is_err());
            return Ok(());
        }
        let stats = res.unwrap();
        prop_assert_eq!(stats.pixels, reference.len());
        let inside: std::collections::HashSet<(u32, u32)> = reference.iter().map(|&(x, y, _)| (x, y)).collect();
        for &(x, y, v) in &reference {
            let got = out.get_pixel(x, y).0;
            for c in 0..3 {
                let want = v[c].clamp(0.0, 255.0);
                prop_assert!((got[c] as f64 - want).abs() <= 0.5 + 1e-2,
                    "pixel ({x},{y}) channel {c}: got {} want {want:.4}", got[c]);
            }
        }
        // Outside the region the frame is untouched.
        for (x, y, p) in out.enumerate_pixels() {
            if !inside.contains(&(x, y)) {
                prop_assert_eq!(p, frame.get_pixel(x, y));
            }
        }
    }
}

/// With a source equal to the frame, the blend changes nothing.
#[test]
fn identity_blend() {
    let frame = noise(64, 48, 3);
    let source = image::imageops::crop_imm(&frame, 10, 8, 30, 20).to_image();
    let mut out = frame.clone();
    poisson::blend_into(
        &mut out,
        &source,
        (10, 8),
        &ellipse_mask(30, 20),
        &PoissonOptions::default(),
    )
    .unwrap();
    assert_eq!(out, frame);
}

/// A constant offset of the source is removed completely (the result follows
/// the frame's colours), also with a region leaving the frame.
#[test]
fn offset_is_removed() {
    let frame = noise(50, 40, 9);
    for origin in [(5i32, 5i32), (-7, -3), (30, 25)] {
        let mut source = RgbImage::new(24, 20);
        for (x, y, p) in source.enumerate_pixels_mut() {
            let (fx, fy) = (x as i32 + origin.0, y as i32 + origin.1);
            let t = if fx >= 0 && fy >= 0 && fx < 50 && fy < 40 {
                frame.get_pixel(fx as u32, fy as u32).0
            } else {
                [100, 100, 100]
            };
            *p = image::Rgb([
                t[0].saturating_sub(30),
                t[1].saturating_sub(30),
                t[2].saturating_sub(30),
            ]);
        }
        let mut out = frame.clone();
        let mask = ellipse_mask(24, 20);
        poisson::blend_into(&mut out, &source, origin, &mask, &PoissonOptions::default()).unwrap();
        let mut max = 0i32;
        for (x, y, p) in out.enumerate_pixels() {
            for c in 0..3 {
                max = max.max((p.0[c] as i32 - frame.get_pixel(x, y).0[c] as i32).abs());
            }
        }
        // Away from the source's own border (where the guidance mixes) the
        // offset is gone; the noise levels keep the max within a few levels.
        assert!(max <= 1, "origin {origin:?}: max deviation {max}");
    }
}

/// The blender with smoothing gives the per-frame answer on the first frame,
/// reuses its hierarchy, and errors on bad input instead of panicking.
#[test]
fn blender_state_and_errors() {
    let frame = noise(40, 40, 5);
    let source = noise(20, 16, 6);
    let mask = ellipse_mask(20, 16);
    let mut a = frame.clone();
    poisson::blend_into(&mut a, &source, (10, 12), &mask, &PoissonOptions::default()).unwrap();
    let mut blender =
        PoissonBlender::new(PoissonOptions::default(), Some(Default::default())).unwrap();
    let mut b = frame.clone();
    blender
        .blend_into(&mut b, &source, (10, 12), &mask)
        .unwrap();
    assert_eq!(a, b);
    let mut c = frame.clone();
    let s = blender
        .blend_into(&mut c, &source, (10, 12), &mask)
        .unwrap();
    assert_eq!(
        s.iterations,
        [0, 0, 0],
        "same frame again: warm start is already converged"
    );
    assert!(poisson::blend_into(
        &mut c,
        &source,
        (0, 0),
        &GrayImage::new(3, 3),
        &PoissonOptions::default()
    )
    .is_err());
    let whole = GrayImage::from_pixel(40, 40, image::Luma([255]));
    assert!(poisson::blend_into(
        &mut c,
        &noise(40, 40, 1),
        (0, 0),
        &whole,
        &PoissonOptions::default()
    )
    .is_err());
    assert!(PoissonBlender::new(
        PoissonOptions {
            tolerance: 0.0,
            ..Default::default()
        },
        None
    )
    .is_err());
    for bins in [0, poisson::MAX_ANGLE_BINS + 1] {
        let s = poisson::BoundarySmoothing {
            angle_bins: bins,
            ..Default::default()
        };
        assert!(PoissonBlender::new(PoissonOptions::default(), Some(s)).is_err());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Boundary smoothing on a region that moves and a frame whose brightness
    /// flickers: by the maximum principle the smoothed blend differs from the
    /// per-frame blend by at most `max_deviation` (plus rounding) everywhere,
    /// and neither changes more pixels than the region has.
    #[test]
    fn smoothing_is_bounded_on_a_moving_region(
        fw in 12u32..28, fh in 12u32..28, sw in 4u32..14, sh in 4u32..14,
        ox in -4i32..16, oy in -4i32..16, seed in any::<u64>(), mixed in any::<bool>(),
        steps in proptest::collection::vec((-2i32..3, -2i32..3, 0u8..12), 2..5),
        max_dev in 0.0f32..6.0,
    ) {
        let base = noise(fw, fh, seed);
        let source = noise(sw, sh, seed.rotate_left(29));
        let mask = ellipse_mask(sw, sh);
        let opts = PoissonOptions { mixed_gradients: mixed, ..PoissonOptions::default() };
        let smoothing = poisson::BoundarySmoothing { max_deviation: max_dev, ..Default::default() };
        let mut smooth = PoissonBlender::new(opts, Some(smoothing)).unwrap();
        let mut origin = (ox, oy);
        for (dx, dy, light) in steps {
            origin = (origin.0 + dx, origin.1 + dy);
            let mut frame = base.clone();
            frame.pixels_mut().for_each(|p| p.0.iter_mut().for_each(|v| *v = v.saturating_add(light)));
            let mut plain = frame.clone();
            let mut smoothed = frame.clone();
            let a = poisson::blend_into(&mut plain, &source, origin, &mask, &opts);
            let b = smooth.blend_into(&mut smoothed, &source, origin, &mask);
            prop_assert_eq!(a.is_ok(), b.is_ok());
            let Ok(stats) = a else { continue };
            let mut changed = 0usize;
            for ((p, s), f) in plain.pixels().zip(smoothed.pixels()).zip(frame.pixels()) {
                for c in 0..3 {
                    let d = (p.0[c] as f32 - s.0[c] as f32).abs();
                    prop_assert!(d <= max_dev + 1.0, "differs by {d} > {max_dev} + 1");
                    if p.0[c] != f.0[c] || s.0[c] != f.0[c] {
                        changed += 1;
                    }
                }
            }
            prop_assert!(changed <= 3 * stats.pixels);
        }
    }
}
