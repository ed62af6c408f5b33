//! Measures the patch re-synthesis on real crops: time per frame, mean patch
//! SSD of the approximate search against the exact one, flicker with and
//! without the temporal term, and a before/after contact sheet.
//!
//! ```text
//! cargo run --release --example synth_eval -- DB_DIR TEST_DIR [key=value ...]
//!   frames=4        test frames sampled for the SSD gap (evenly spaced)
//!   k=2,4,8         shortlist lengths to try
//!   radius=8        search radius
//!   exact=1         also run the exact search on the sampled frames (slow)
//!   flicker=60      consecutive frames for the flicker figures (0 = skip)
//!   fsearch=indexed search of the flicker runs (indexed, the default, or shortlist)
//!   sheet=/tmp/x.png  write a before/after contact sheet
//!   radii=0,2,4,8   also report mean SSD (shortlist) per radius
//! ```

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use innermouth::raster::{read_rgb, write_png, RgbImage};
use innermouth::synthesis::{
    IndexParams, LipCrops, Resynthesizer, Seam, SearchMode, SynthesisParams, TemporalCoherence,
};

fn list(s: &str) -> Vec<usize> {
    s.split(',')
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().expect("a number"))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Mean absolute difference of consecutive frames over an ellipse inscribed
/// in the crop's central 60 % (the mouth).
fn flicker(frames: &[RgbImage]) -> f64 {
    let (w, h) = frames[0].dimensions();
    let (cx, cy, ax, ay) = (
        w as f64 / 2.0,
        h as f64 / 2.0,
        w as f64 * 0.3,
        h as f64 * 0.3,
    );
    let mut sum = 0.0;
    let mut n = 0usize;
    for pair in frames.windows(2) {
        for y in 0..h {
            for x in 0..w {
                let (u, v) = ((x as f64 - cx) / ax, (y as f64 - cy) / ay);
                if u * u + v * v > 1.0 {
                    continue;
                }
                let a = pair[0].get_pixel(x, y).0;
                let b = pair[1].get_pixel(x, y).0;
                for c in 0..3 {
                    sum += (a[c] as f64 - b[c] as f64).abs();
                    n += 1;
                }
            }
        }
    }
    sum / n as f64
}

fn rmse(a: &RgbImage, b: &RgbImage) -> f64 {
    let s: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&p, &q)| (p as f64 - q as f64).powi(2))
        .sum();
    (s / a.as_raw().len() as f64).sqrt()
}

/// Mean gradient magnitude (abs horizontal + vertical differences).
fn sharpness(a: &RgbImage) -> f64 {
    let (w, h) = a.dimensions();
    let r = a.as_raw();
    let mut s = 0.0;
    for y in 0..h as usize - 1 {
        for x in 0..w as usize - 1 {
            for c in 0..3 {
                let p = r[(y * w as usize + x) * 3 + c] as f64;
                s += (p - r[(y * w as usize + x + 1) * 3 + c] as f64).abs();
                s += (p - r[((y + 1) * w as usize + x) * 3 + c] as f64).abs();
            }
        }
    }
    s / ((w - 1) * (h - 1) * 3) as f64
}

fn main() -> innermouth::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let db_dir = &args[0];
    let test_dir = &args[1];
    let kv: HashMap<&str, &str> = args[2..].iter().filter_map(|a| a.split_once('=')).collect();
    let frames_n: usize = kv.get("frames").map_or(4, |v| v.parse().unwrap());
    let ks = list(kv.get("k").copied().unwrap_or("2,4,8"));
    let radius: usize = kv.get("radius").map_or(8, |v| v.parse().unwrap());
    let exact = kv.get("exact").is_some_and(|v| *v == "1");
    let flicker_n: usize = kv.get("flicker").map_or(60, |v| v.parse().unwrap());

    let t = Instant::now();
    let db = Arc::new(LipCrops::from_dir(db_dir)?);
    println!(
        "db: {} crops of {}x{} loaded in {:.1} s",
        db.len(),
        db.width(),
        db.height(),
        t.elapsed().as_secs_f64()
    );
    let mut test_paths: Vec<_> = std::fs::read_dir(test_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    test_paths.sort();
    let tests: Vec<RgbImage> = test_paths.iter().map(read_rgb).collect::<Result<_, _>>()?;
    let step = (tests.len() / frames_n).max(1);
    let sampled: Vec<&RgbImage> = tests.iter().step_by(step).take(frames_n).collect();
    println!(
        "test: {} frames, sampled {} (every {step}th)",
        tests.len(),
        sampled.len()
    );

    let base = |search, seam| SynthesisParams {
        radius,
        search,
        seam,
        temporal: None,
    };
    let mut exact_ssd = Vec::new();
    if exact {
        let mut r = Resynthesizer::new(db.clone(), base(SearchMode::Exact, Seam::Average))?;
        let mut times = Vec::new();
        let mut out = RgbImage::new(1, 1);
        for f in &sampled {
            r.reset();
            let t = Instant::now();
            exact_ssd.push(r.resynthesize_into(f, None, &mut out)?.mean_ssd);
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        println!(
            "exact: median {:.1} ms/frame, mean SSD per frame {:?}",
            median(times),
            exact_ssd
        );
    }
    for &k in &ks {
        let mut r =
            Resynthesizer::new(db.clone(), base(SearchMode::Shortlist { k }, Seam::Average))?;
        let mut times = Vec::new();
        let mut ssd = Vec::new();
        let mut out = RgbImage::new(1, 1);
        for f in &sampled {
            r.reset();
            let t = Instant::now();
            let s = r.resynthesize_into(f, None, &mut out)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            ssd.push(s.mean_ssd);
        }
        let gap = if exact {
            let g: Vec<f64> = ssd
                .iter()
                .zip(&exact_ssd)
                .map(|(a, b)| (a / b - 1.0) * 100.0)
                .collect();
            format!(
                "gap vs exact {:.2} % (per frame {:?})",
                g.iter().sum::<f64>() / g.len() as f64,
                g.iter()
                    .map(|g| (g * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            )
        } else {
            String::new()
        };
        println!(
            "shortlist k={k}: median {:.1} ms/frame (cold, no seed), mean SSD {:.1} {gap}",
            median(times),
            ssd.iter().sum::<f64>() / ssd.len() as f64
        );
    }
    if let Some(radii) = kv.get("radii") {
        for r in list(radii) {
            let mut rs = Resynthesizer::new(
                db.clone(),
                SynthesisParams {
                    radius: r,
                    search: SearchMode::Shortlist { k: ks[0] },
                    seam: Seam::Average,
                    temporal: None,
                },
            )?;
            let mut ssd = Vec::new();
            let mut times = Vec::new();
            let mut out = RgbImage::new(1, 1);
            for f in &sampled {
                rs.reset();
                let t = Instant::now();
                ssd.push(rs.resynthesize_into(f, None, &mut out)?.mean_ssd);
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            println!(
                "radius {r} (k={}): mean SSD {:.1}, median {:.1} ms",
                ks[0],
                ssd.iter().sum::<f64>() / ssd.len() as f64,
                median(times)
            );
        }
    }
    // Seams: fidelity and sharpness.
    for seam in [Seam::Average, Seam::MinErrorCut] {
        let mut r = Resynthesizer::new(db.clone(), base(SearchMode::Shortlist { k: ks[0] }, seam))?;
        let (mut e, mut sh, mut shi) = (0.0, 0.0, 0.0);
        for f in &sampled {
            r.reset();
            let o = r.resynthesize(f, None)?;
            e += rmse(&o, f);
            sh += sharpness(&o);
            shi += sharpness(f);
        }
        let n = sampled.len() as f64;
        println!(
            "seam {seam:?}: RMSE to input {:.2}, sharpness {:.3} (input {:.3}, ratio {:.3})",
            e / n,
            sh / n,
            shi / n,
            sh / shi
        );
    }
    if flicker_n > 1 {
        let run = tests.iter().take(flicker_n).collect::<Vec<_>>();
        let fsearch = match kv.get("fsearch").copied().unwrap_or("indexed") {
            "shortlist" => SearchMode::Shortlist { k: ks[0] },
            _ => SearchMode::Indexed(IndexParams::default()),
        };
        println!("flicker search: {fsearch:?}");
        let input_flicker = flicker(&run.iter().map(|f| (*f).clone()).collect::<Vec<_>>());
        for (name, temporal) in [
            ("without temporal term", None),
            ("with temporal term", Some(TemporalCoherence::default())),
        ] {
            let mut r = Resynthesizer::new(
                db.clone(),
                SynthesisParams {
                    radius,
                    search: fsearch,
                    seam: Seam::MinErrorCut,
                    temporal,
                },
            )?;
            let mut outs = Vec::new();
            let mut ssd = 0.0;
            let mut kept = 0;
            let mut times = Vec::new();
            for f in &run {
                let mut o = RgbImage::new(1, 1);
                let t = Instant::now();
                let s = r.resynthesize_into(f, None, &mut o)?;
                times.push(t.elapsed().as_secs_f64() * 1e3);
                ssd += s.mean_ssd;
                kept += s.kept_from_previous;
                outs.push(o);
            }
            println!("flicker {name}: output {:.3} vs input {input_flicker:.3} (ratio {:.3}); mean SSD {:.1}; kept {:.1} % of patches; median {:.1} ms/frame (warm)",
                flicker(&outs), flicker(&outs) / input_flicker, ssd / run.len() as f64, kept as f64 * 100.0 / (run.len() as f64 * r.grid().len() as f64), median(times));
        }
    }
    if let Some(sheet) = kv.get("sheet") {
        let mut r = Resynthesizer::new(
            db.clone(),
            SynthesisParams {
                radius,
                search: SearchMode::Shortlist { k: ks[0] },
                seam: Seam::MinErrorCut,
                temporal: None,
            },
        )?;
        let mut ra = Resynthesizer::new(
            db.clone(),
            SynthesisParams {
                radius,
                search: SearchMode::Shortlist { k: ks[0] },
                seam: Seam::Average,
                temporal: None,
            },
        )?;
        let (w, h) = (db.width() as u32, db.height() as u32);
        let mut img = RgbImage::new(w * 3, h * sampled.len() as u32);
        for (i, f) in sampled.iter().enumerate() {
            let o = r.resynthesize(f, None)?;
            let a = ra.resynthesize(f, None)?;
            r.reset();
            ra.reset();
            image::imageops::replace(&mut img, *f, 0, (i as u32 * h) as i64);
            image::imageops::replace(&mut img, &a, w as i64, (i as u32 * h) as i64);
            image::imageops::replace(&mut img, &o, 2 * w as i64, (i as u32 * h) as i64);
        }
        write_png(sheet, &img)?;
        println!("sheet: {sheet} (columns: input, averaged seams, min-error cut)");
    }
    Ok(())
}
