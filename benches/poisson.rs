//! Poisson blending speed: a 241x201 crop into a 512x512 frame over the
//! inscribed ellipse (the target: at most 3 ms).
//!
//! Uses a real frame and crop when `$INNERMOUTH_TEST_FRAME` and
//! `$INNERMOUTH_TEST_SOURCE` (defaults from `scripts/make_crops.sh` in
//! `/tmp/im_crops`) exist, otherwise smooth synthetic images.
//!
//! - `cold`: the one-frame `blend_into` (no warm start; the allocations of
//!   its work vectors and the last region's multigrid hierarchy are kept
//!   per thread, and the mask repeats, so the hierarchy is reused).
//! - `cold_new_domain`: the same with the mask alternating between two
//!   domains (the ellipse, and the ellipse with a one-pixel island in its
//!   box), so every blend builds its hierarchy.
//! - `warm_moving`: a `PoissonBlender` (with boundary smoothing) fed the
//!   same frame with the region moving by a pixel or two each frame, as in
//!   the filter, where the mouth ellipse follows the tracked mouth.
//! - `warm_fixed`: the same blender, region fixed.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use innermouth::poisson::{
    blend_into, ellipse_mask, BoundarySmoothing, PoissonBlender, PoissonOptions,
};
use innermouth::raster::{read_rgb, RgbImage};

fn synthetic(w: u32, h: u32, phase: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let v = ((x * 3 + y * 2 + phase) % 200) as u8;
        image::Rgb([v + 20, (v / 2) + 60, 200 - v / 2])
    })
}

fn bench(c: &mut Criterion) {
    let frame_p = std::env::var("INNERMOUTH_TEST_FRAME")
        .unwrap_or("/tmp/im_crops/test_frames/f_0050.png".into());
    let src_p = std::env::var("INNERMOUTH_TEST_SOURCE")
        .unwrap_or("/tmp/im_crops/db/lp_d10_woman_0100.png".into());
    let (frame, source) = match (read_rgb(&frame_p), read_rgb(&src_p)) {
        (Ok(f), Ok(s)) => (f, s),
        _ => {
            eprintln!("no real images at {frame_p} / {src_p}: synthetic");
            (synthetic(512, 512, 0), synthetic(241, 201, 77))
        }
    };
    let mask = ellipse_mask(source.width(), source.height());
    let origin = (176, 274);
    let opts = PoissonOptions::default();
    let mut g = c.benchmark_group("poisson");
    g.sample_size(30).measurement_time(Duration::from_secs(5));
    let mut out = frame.clone();
    g.bench_function("cold_241x201_ellipse_512", |b| {
        b.iter(|| {
            out.clone_from(&frame);
            black_box(blend_into(&mut out, &source, origin, &mask, &opts).expect("blend"))
        })
    });
    let mut other = mask.clone();
    // A pixel outside the ellipse joins the domain (an island).
    other.put_pixel(1, 1, image::Luma([255]));
    let masks = [&mask, &other];
    let mut flip = 0usize;
    g.bench_function("cold_new_domain_241x201_ellipse_512", |b| {
        b.iter(|| {
            flip ^= 1;
            out.clone_from(&frame);
            black_box(blend_into(&mut out, &source, origin, masks[flip], &opts).expect("blend"))
        })
    });
    let mut moving = PoissonBlender::new(opts, Some(BoundarySmoothing::default())).expect("opts");
    let path = [
        (0, 0),
        (1, 0),
        (2, 1),
        (1, 2),
        (0, 1),
        (-1, 0),
        (-2, -1),
        (-1, -1),
    ];
    let mut k = 0usize;
    g.bench_function("warm_moving_241x201_ellipse_512", |b| {
        b.iter(|| {
            k = (k + 1) % path.len();
            let o = (origin.0 + path[k].0, origin.1 + path[k].1);
            out.clone_from(&frame);
            black_box(
                moving
                    .blend_into(&mut out, &source, o, &mask)
                    .expect("blend"),
            )
        })
    });
    let mut fixed = PoissonBlender::new(opts, Some(BoundarySmoothing::default())).expect("opts");
    g.bench_function("warm_fixed_241x201_ellipse_512", |b| {
        b.iter(|| {
            out.clone_from(&frame);
            black_box(
                fixed
                    .blend_into(&mut out, &source, origin, &mask)
                    .expect("blend"),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
