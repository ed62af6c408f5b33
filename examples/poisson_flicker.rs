//! Flicker of per-frame Poisson blending with and without temporal smoothing
//! of the boundary offset, on real footage.
//!
//! ```text
//! cargo run --release --example poisson_flicker -- FRAMES_DIR SOURCES_DIR X Y [n]
//! ```
//! Blends the i-th source crop (sorted by name) into the i-th frame at (X, Y)
//! over the inscribed ellipse. Prints, over the region: the mean absolute
//! frame-to-frame change of the output and of the correction (output minus
//! source: the part the boundary decides), and the mean seam error (output
//! minus frame on the region's inner ring).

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

fn main() -> innermouth::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = a.get(4).map_or(60, |v| v.parse().expect("n"));
    let frames = sorted(&a[0], n);
    let sources = sorted(&a[1], n);
    let (ox, oy): (i32, i32) = (a[2].parse().expect("X"), a[3].parse().expect("Y"));
    let (sw, sh) = sources[0].dimensions();
    let mask = ellipse_mask(sw, sh);
    let region: Vec<(u32, u32)> = (0..sh)
        .flat_map(|y| (0..sw).map(move |x| (x, y)))
        .filter(|&(x, y)| mask.get_pixel(x, y).0[0] >= 128)
        .collect();
    let ring: Vec<(u32, u32)> = region
        .iter()
        .copied()
        .filter(|&(x, y)| {
            [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)]
                .iter()
                .any(|&(dx, dy)| {
                    let (qx, qy) = (x as i32 + dx, y as i32 + dy);
                    qx < 0
                        || qy < 0
                        || qx >= sw as i32
                        || qy >= sh as i32
                        || mask.get_pixel(qx as u32, qy as u32).0[0] < 128
                })
        })
        .collect();
    let count = frames.len().min(sources.len());
    let mut src_change = 0.0;
    for i in 1..count {
        for &(x, y) in &region {
            for c in 0..3 {
                src_change += (sources[i].get_pixel(x, y).0[c] as f64
                    - sources[i - 1].get_pixel(x, y).0[c] as f64)
                    .abs();
            }
        }
    }
    src_change /= ((count - 1) * region.len() * 3) as f64;
    println!("{count} frames; source change in region {src_change:.3}");
    for (name, smoothing) in [
        ("per-frame", None),
        ("smoothed boundary", Some(BoundarySmoothing::default())),
    ] {
        let mut blender = PoissonBlender::new(PoissonOptions::default(), smoothing)?;
        let mut prev: Option<(RgbImage, Vec<[f32; 3]>)> = None;
        let (mut out_change, mut corr_change, mut seam) = (0.0, 0.0, 0.0);
        let mut times = Vec::new();
        for i in 0..count {
            let mut out = frames[i].clone();
            let t = Instant::now();
            blender.blend_into(&mut out, &sources[i], (ox, oy), &mask)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            let corr: Vec<[f32; 3]> = region
                .iter()
                .map(|&(x, y)| {
                    let o = out
                        .get_pixel((x as i32 + ox) as u32, (y as i32 + oy) as u32)
                        .0;
                    let s = sources[i].get_pixel(x, y).0;
                    [0, 1, 2].map(|c| o[c] as f32 - s[c] as f32)
                })
                .collect();
            for &(x, y) in &ring {
                let (fx, fy) = ((x as i32 + ox) as u32, (y as i32 + oy) as u32);
                for c in 0..3 {
                    seam += (out.get_pixel(fx, fy).0[c] as f64
                        - frames[i].get_pixel(fx, fy).0[c] as f64)
                        .abs();
                }
            }
            if let Some((po, pc)) = &prev {
                for (k, &(x, y)) in region.iter().enumerate() {
                    let (fx, fy) = ((x as i32 + ox) as u32, (y as i32 + oy) as u32);
                    for c in 0..3 {
                        out_change += (out.get_pixel(fx, fy).0[c] as f64
                            - po.get_pixel(fx, fy).0[c] as f64)
                            .abs();
                        corr_change += (corr[k][c] - pc[k][c]).abs() as f64;
                    }
                }
            }
            prev = Some((out, corr));
        }
        let m = ((count - 1) * region.len() * 3) as f64;
        times.sort_by(|p, q| p.partial_cmp(q).expect("finite"));
        println!(
            "{name}: output change {:.3}, correction change {:.3}, seam error on ring {:.3}, median {:.2} ms/frame (warm)",
            out_change / m,
            corr_change / m,
            seam / (count * ring.len() * 3) as f64,
            times[times.len() / 2]
        );
    }
    Ok(())
}
