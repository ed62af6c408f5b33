//! Flicker of per-frame Poisson blending with and without temporal smoothing
//! of the boundary offset, on real footage, with the region fixed or moving.
//!
//! ```text
//! cargo run --release --example poisson_flicker -- FRAMES_DIR SOURCES_DIR X Y [n] [motion]
//! ```
//! Blends the i-th source crop (sorted by name) into the i-th frame over the
//! inscribed ellipse, its top-left corner at (X, Y) plus, when `motion` (in
//! pixels, default 0) is given, a deterministic wander of that amplitude
//! (two slow sines and a one-pixel jitter, like a tracked mouth). Prints,
//! over the pixels inside both the current and the previous region: the
//! mean absolute frame-to-frame change of the output and of the correction
//! (output minus source: the part the boundary decides); the mean seam error
//! (output minus frame on the region's inner ring); and the median time per
//! frame, warm (the blender's state kept) and cold (reset every frame).

use std::time::Instant;

use innermouth::poisson::{ellipse_mask, BoundarySmoothing, PoissonBlender, PoissonOptions};
use innermouth::raster::{read_rgb, RgbImage};

fn sorted(dir: &str, n: usize) -> Vec<RgbImage> {
    let mut p: Vec<_> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    p.sort();
    p.iter()
        .take(n)
        .map(|p| read_rgb(p).expect("png"))
        .collect()
}

/// The region's top-left corner in frame i.
fn origin(i: usize, base: (i32, i32), amp: f64) -> (i32, i32) {
    let t = i as f64;
    // A small deterministic jitter in {-1, 0, 1}.
    let jitter = |k: u64| ((k.wrapping_mul(0x9e3779b97f4a7c15) >> 40) % 3) as f64 - 1.0;
    let dx = amp * (0.31 * t).sin() + if amp > 0.0 { jitter(2 * i as u64) } else { 0.0 };
    let dy = 0.6 * amp * (0.23 * t + 1.0).sin()
        + if amp > 0.0 {
            jitter(2 * i as u64 + 1)
        } else {
            0.0
        };
    (base.0 + dx.round() as i32, base.1 + dy.round() as i32)
}

fn main() -> innermouth::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 4 {
        eprintln!("usage: poisson_flicker FRAMES_DIR SOURCES_DIR X Y [n] [motion]");
        std::process::exit(2);
    }
    let n: usize = a.get(4).map_or(60, |v| v.parse().expect("n"));
    let amp: f64 = a.get(5).map_or(0.0, |v| v.parse().expect("motion"));
    let frames = sorted(&a[0], n);
    let sources = sorted(&a[1], n);
    let base: (i32, i32) = (a[2].parse().expect("X"), a[3].parse().expect("Y"));
    let (sw, sh) = sources[0].dimensions();
    let mask = ellipse_mask(sw, sh);
    let inside = |x: i32, y: i32, o: (i32, i32)| {
        let (mx, my) = (x - o.0, y - o.1);
        mx >= 0
            && my >= 0
            && mx < sw as i32
            && my < sh as i32
            && mask.get_pixel(mx as u32, my as u32).0[0] >= 128
    };
    let count = frames.len().min(sources.len());
    let (fw, fh) = frames[0].dimensions();
    println!("{count} frames, region {sw}x{sh} ellipse, motion amplitude {amp} px");
    for (name, smoothing) in [
        ("per-frame", None),
        ("smoothed boundary", Some(BoundarySmoothing::default())),
    ] {
        let mut blender = PoissonBlender::new(PoissonOptions::default(), smoothing)?;
        let mut prev: Option<(RgbImage, (i32, i32))> = None;
        let (mut out_change, mut corr_change, mut pairs) = (0.0, 0.0, 0usize);
        let (mut seam, mut ring_n) = (0.0, 0usize);
        let mut times = Vec::new();
        let mut iterations = 0usize;
        for i in 0..count {
            let o = origin(i, base, amp);
            let mut out = frames[i].clone();
            let t = Instant::now();
            let s = blender.blend_into(&mut out, &sources[i], o, &mask)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            iterations += s.iterations.iter().sum::<usize>();
            for y in 0..fh as i32 {
                for x in 0..fw as i32 {
                    if !inside(x, y, o) {
                        continue;
                    }
                    let p = out.get_pixel(x as u32, y as u32).0;
                    let on_ring = [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|&(dx, dy)| {
                        let (qx, qy) = (x + dx, y + dy);
                        qx >= 0 && qy >= 0 && qx < fw as i32 && qy < fh as i32 && !inside(qx, qy, o)
                    });
                    if on_ring {
                        let f = frames[i].get_pixel(x as u32, y as u32).0;
                        for c in 0..3 {
                            seam += (p[c] as f64 - f[c] as f64).abs();
                        }
                        ring_n += 3;
                    }
                    let Some((po, pori)) = &prev else { continue };
                    if !inside(x, y, *pori) {
                        continue;
                    }
                    let q = po.get_pixel(x as u32, y as u32).0;
                    let s_now = sources[i].get_pixel((x - o.0) as u32, (y - o.1) as u32).0;
                    let s_prev = sources[i - 1]
                        .get_pixel((x - pori.0) as u32, (y - pori.1) as u32)
                        .0;
                    for c in 0..3 {
                        out_change += (p[c] as f64 - q[c] as f64).abs();
                        corr_change += ((p[c] as f64 - s_now[c] as f64)
                            - (q[c] as f64 - s_prev[c] as f64))
                            .abs();
                    }
                    pairs += 3;
                }
            }
            prev = Some((out, o));
        }
        // Cold: the same frames with the state reset before each.
        let mut cold = Vec::new();
        let mut cold_iterations = 0usize;
        for i in 0..count {
            let mut out = frames[i].clone();
            blender.reset();
            let t = Instant::now();
            let s = blender.blend_into(&mut out, &sources[i], origin(i, base, amp), &mask)?;
            cold_iterations += s.iterations.iter().sum::<usize>();
            cold.push(t.elapsed().as_secs_f64() * 1e3);
        }
        for v in [&mut times, &mut cold] {
            v.sort_by(|p, q| p.partial_cmp(q).expect("finite"));
        }
        println!(
            "{name}: output change {:.3}, correction change {:.3}, seam error on ring {:.3}; \
             median {:.2} ms/frame warm ({:.1} iterations/channel), {:.2} ms cold ({:.1})",
            out_change / pairs as f64,
            corr_change / pairs as f64,
            seam / ring_n as f64,
            times[times.len() / 2],
            iterations as f64 / (3 * count) as f64,
            cold[cold.len() / 2],
            cold_iterations as f64 / (3 * count) as f64
        );
    }
    Ok(())
}
