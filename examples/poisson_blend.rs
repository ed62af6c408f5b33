//! Blends a source crop into a frame over the inscribed ellipse and reports
//! the time; used by `scripts/poisson_vs_opencv.py`.
//!
//! ```text
//! cargo run --release --example poisson_blend -- FRAME.png SOURCE.png X Y OUT.png [repeats] [mixed]
//! ```
//! X, Y: frame position of the source's top-left corner. Prints
//! `cached_region_median_ms=... new_domain_median_ms=... median_ms=...
//! iterations=... residual=...`: `median_ms` is the one-frame `blend_into`
//! (the mask repeats, so the region's multigrid hierarchy kept per thread
//! is reused), `new_domain_median_ms` the same with the mask alternating
//! between two domains (the hierarchy built every time),
//! `cached_region_median_ms` a `PoissonBlender` reset before every frame.

use std::time::Instant;

use innermouth::poisson::{blend_into, ellipse_mask, PoissonBlender, PoissonOptions};
use innermouth::raster::{read_rgb, write_png};

fn main() -> innermouth::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 5 {
        eprintln!("usage: poisson_blend FRAME SOURCE X Y OUT [repeats] [mixed]");
        std::process::exit(2);
    }
    let frame = read_rgb(&a[0])?;
    let source = read_rgb(&a[1])?;
    let (x, y): (i32, i32) = (a[2].parse().expect("X"), a[3].parse().expect("Y"));
    let repeats: usize = a.get(5).map_or(20, |v| v.parse().expect("repeats"));
    let opts = PoissonOptions {
        mixed_gradients: a.get(6).is_some_and(|v| v == "mixed"),
        ..PoissonOptions::default()
    };
    let mask = ellipse_mask(source.width(), source.height());
    let mut times = Vec::new();
    let mut out = frame.clone();
    let mut stats = Default::default();
    for _ in 0..repeats {
        out.clone_from(&frame);
        let t = Instant::now();
        stats = blend_into(&mut out, &source, (x, y), &mask, &opts)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(|p, q| p.partial_cmp(q).expect("finite"));
    write_png(&a[4], &out)?;
    // A new domain every blend: the ellipse, and the ellipse with a pixel
    // outside it (an island in its box).
    let mut other = mask.clone();
    other.put_pixel(1, 1, image::Luma([255]));
    let mut fresh = Vec::new();
    for k in 0..repeats {
        out.clone_from(&frame);
        let m = if k % 2 == 0 { &other } else { &mask };
        let t = Instant::now();
        blend_into(&mut out, &source, (x, y), m, &opts)?;
        fresh.push(t.elapsed().as_secs_f64() * 1e3);
    }
    fresh.sort_by(|p, q| p.partial_cmp(q).expect("finite"));
    // The per-frame cost in a video, where the region's hierarchy is cached
    // (same mask and origin) and the solve starts cold (no warm start).
    let mut blender = PoissonBlender::new(opts, None)?;
    let mut cached = Vec::new();
    for _ in 0..repeats {
        out.clone_from(&frame);
        blender.reset();
        let t = Instant::now();
        blender.blend_into(&mut out, &source, (x, y), &mask)?;
        cached.push(t.elapsed().as_secs_f64() * 1e3);
    }
    cached.sort_by(|p, q| p.partial_cmp(q).expect("finite"));
    print!("cached_region_median_ms={:.3} ", cached[cached.len() / 2]);
    print!("new_domain_median_ms={:.3} ", fresh[fresh.len() / 2]);
    println!(
        "median_ms={:.3} min_ms={:.3} pixels={} iterations={:?} residual={:?}",
        times[times.len() / 2],
        times[0],
        stats.pixels,
        stats.iterations,
        stats.residual
    );
    Ok(())
}
