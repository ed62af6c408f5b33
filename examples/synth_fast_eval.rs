//! Time per frame and mean-SSD gap to exact brute force of an approximate
//! search on held-out real frames, against exact matches cached by
//! `synth_exact_cache`.
//!
//! ```text
//! cargo run --release --example synth_fast_eval -- DB_DIR TEST_DIR EXACT.txt [key=value ...]
//!   mode=pm          pm (propagation), shortlist or index
//!   leaves=64        leaves per patch (mode=index; 0: exact)
//!   iters=4 shortlist=0 step=4 jumps=16   propagation parameters
//!   k=4              shortlist length (mode=shortlist)
//!   random=64        random initial candidates per patch
//!   sweep=0          crops swept per band of patch rows at initialisation
//!   warmup=1         frames run before the timed one in the warm runs
//!   reps=3           timed repetitions per frame (median reported)
//!   sheet=/tmp/x.png before/after sheet of the masked, warm results
//!   only=mouth       only the mouth-mask runs (or `only=full`)
//!   build=1          only time building the whole index (`reps` times)
//! ```
//!
//! Every cached frame is run cold (no previous frame) and warm (after the
//! frame before it), over the full crop and with the default mouth keep mask
//! (everything outside an ellipse of 65 x 45 px around the crop centre is
//! kept). The gap is the mean SSD of the searched patches over the exact mean
//! SSD of the same patches, minus one.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use innermouth::raster::{read_rgb, write_png, GrayImage, RgbImage};
use innermouth::synthesis::{
    IndexParams, LipCrops, PatchIndex, PropagationParams, Resynthesizer, Seam, SearchMode,
    SynthesisParams,
};

/// Keep mask of the default mouth region: 0 inside an ellipse of semi-axes
/// 65 x 45 px at the crop centre (lips and inner mouth), 255 outside.
fn mouth_keep_mask(w: u32, h: u32) -> GrayImage {
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    GrayImage::from_fn(w, h, |x, y| {
        let (u, v) = ((x as f64 - cx) / 65.0, (y as f64 - cy) / 45.0);
        image::Luma([if u * u + v * v <= 1.0 { 0 } else { 255 }])
    })
}

/// CPU time of all the process's threads so far, in ms (Linux schedstat).
fn cpu_ms() -> f64 {
    let mut ns = 0u64;
    if let Ok(d) = std::fs::read_dir("/proc/self/task") {
        for t in d.flatten() {
            if let Ok(s) = std::fs::read_to_string(t.path().join("schedstat")) {
                ns += s
                    .split(' ')
                    .next()
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(0);
            }
        }
    }
    ns as f64 / 1e6
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() -> innermouth::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kv: HashMap<&str, &str> = args[3..].iter().filter_map(|a| a.split_once('=')).collect();
    let get = |k: &str, d: usize| kv.get(k).map_or(d, |v| v.parse().unwrap());
    let mode = kv.get("mode").copied().unwrap_or("pm");
    let list = |k: &str, d: usize| -> Vec<usize> {
        kv.get(k).map_or(vec![d], |v| {
            v.split(',').map(|x| x.parse().unwrap()).collect()
        })
    };
    let mut searches = Vec::new();
    if mode == "index" {
        for leaves in list("leaves", 64) {
            for exact in list("exact", 256) {
                for iterations in list("iters", 0) {
                    searches.push(SearchMode::Indexed(IndexParams {
                        max_leaves: leaves,
                        max_exact: exact,
                        iterations,
                    }));
                }
            }
        }
    } else if mode == "pm" {
        searches.push(SearchMode::Propagation(PropagationParams {
            iterations: get("iters", 4),
            shortlist: get("shortlist", 0),
            init_step: get("step", 4),
            jumps: get("jumps", 16),
            random: get("random", 64),
            sweep: get("sweep", 0),
        }));
    } else {
        searches.push(SearchMode::Shortlist { k: get("k", 4) });
    }
    let reps = get("reps", 3);
    let db = Arc::new(LipCrops::from_dir(&args[0])?);
    if get("build", 0) == 1 {
        // Time of building the whole index (every cell), median of `reps`.
        let times: Vec<f64> = (0..reps)
            .map(|_| {
                let (t, c) = (Instant::now(), cpu_ms());
                let index = PatchIndex::build(&db);
                let ms = t.elapsed().as_secs_f64() * 1e3;
                println!(
                    "index build: {ms:.0} ms wall, {:.0} ms cpu, {} patches",
                    cpu_ms() - c,
                    index.patches()
                );
                ms
            })
            .collect();
        println!("index build: median {:.0} ms", median(times));
        return Ok(());
    }
    let mut paths: Vec<_> = std::fs::read_dir(&args[1])
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    paths.sort();
    let mut exact: HashMap<usize, Vec<u32>> = HashMap::new();
    for line in std::fs::read_to_string(&args[2])
        .expect("exact cache")
        .lines()
    {
        let f: Vec<&str> = line.split(' ').collect();
        exact
            .entry(f[0].parse().unwrap())
            .or_default()
            .push(f[5].parse().unwrap());
    }
    let mut frames: Vec<usize> = exact.keys().copied().collect();
    frames.sort();
    for search in searches {
        let t = Instant::now();
        let mut rs = Resynthesizer::new(
            db.clone(),
            SynthesisParams {
                radius: 8,
                search,
                seam: Seam::Average,
                temporal: None,
            },
        )?;
        println!("{search:?}: set up in {:.2} s", t.elapsed().as_secs_f64());
        if let SearchMode::Indexed(_) = search {
            let ix = db.patch_index();
            println!(
                "patch index: {} patches, {:.2} GB",
                ix.patches(),
                ix.memory_bytes() as f64 / 1e9
            );
        }
        let (w, h) = (db.width() as u32, db.height() as u32);
        let mask = mouth_keep_mask(w, h);
        let mut sheet = RgbImage::new(w * 2, h * frames.len() as u32);
        let only = kv.get("only").copied();
        for (name, m) in [("full crop", None), ("mouth mask", Some(&mask))] {
            if only.is_some_and(|o| !name.starts_with(o)) {
                continue;
            }
            for warm in [false, true] {
                let (mut times, mut gaps, mut cpus) = (Vec::new(), Vec::new(), Vec::new());
                let (mut timed_q, mut timed_leaves, mut timed_exact) = (0usize, 0usize, 0usize);
                for (fi_n, &fi) in frames.iter().enumerate() {
                    let input = read_rgb(&paths[fi])?;
                    let before: Vec<RgbImage> = (fi.saturating_sub(get("warmup", 1))..fi)
                        .map(|i| read_rgb(&paths[i]))
                        .collect::<Result<_, _>>()?;
                    let mut out = RgbImage::new(1, 1);
                    let mut ft = Vec::new();
                    let mut fc = Vec::new();
                    for _ in 0..reps {
                        rs.reset();
                        if warm {
                            for b in &before {
                                rs.resynthesize_into(b, m, &mut out)?;
                            }
                        }
                        {
                            use innermouth::synthesis::index::{
                                STATS_EXACT, STATS_LEAVES, STATS_Q,
                            };
                            use std::sync::atomic::Ordering::Relaxed;
                            STATS_Q.store(0, Relaxed);
                            STATS_LEAVES.store(0, Relaxed);
                            STATS_EXACT.store(0, Relaxed);
                        }
                        let t = Instant::now();
                        let c = cpu_ms();
                        rs.resynthesize_into(&input, m, &mut out)?;
                        {
                            use innermouth::synthesis::index::{
                                STATS_EXACT, STATS_LEAVES, STATS_Q,
                            };
                            use std::sync::atomic::Ordering::Relaxed;
                            timed_q += STATS_Q.load(Relaxed);
                            timed_leaves += STATS_LEAVES.load(Relaxed);
                            timed_exact += STATS_EXACT.load(Relaxed);
                        }
                        ft.push(t.elapsed().as_secs_f64() * 1e3);
                        fc.push(cpu_ms() - c);
                    }
                    times.push(median(ft));
                    cpus.push(median(fc));
                    let ex = &exact[&fi];
                    let (mut a, mut b, mut n) = (0.0, 0.0, 0usize);
                    for (p, pm) in rs.matches().iter().enumerate() {
                        if pm.is_none() {
                            continue;
                        }
                        a += f64::from(pm.ssd);
                        b += f64::from(ex[p]);
                        n += 1;
                    }
                    gaps.push((a / b - 1.0) * 100.0);
                    if warm && m.is_some() {
                        image::imageops::replace(&mut sheet, &input, 0, (fi_n as u32 * h) as i64);
                        image::imageops::replace(
                            &mut sheet,
                            &out,
                            w as i64,
                            (fi_n as u32 * h) as i64,
                        );
                    }
                    let _ = n;
                }
                {
                    let q = timed_q.max(1);
                    println!(
                        "  per query of the timed frames: {:.1} leaves, {:.1} exact",
                        timed_leaves as f64 / q as f64,
                        timed_exact as f64 / q as f64
                    );
                }
                println!(
                    "  cpu: median {:.1} ms/frame over all threads ({:.1} ms on 2 idle cores)",
                    median(cpus.clone()),
                    median(cpus.clone()) / 2.0
                );
                println!(
                "{name}, {}: median {:.1} ms/frame (per frame {:?}); gap {:.2} % (per frame {:?})",
                if warm { "warm" } else { "cold" },
                median(times.clone()),
                times
                    .iter()
                    .map(|t| (t * 10.0).round() / 10.0)
                    .collect::<Vec<_>>(),
                gaps.iter().sum::<f64>() / gaps.len() as f64,
                gaps.iter()
                    .map(|g| (g * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            );
            }
        }
        if let Some(p) = kv.get("sheet") {
            write_png(p, &sheet)?;
            println!("sheet: {p} (input | re-synthesised, mouth mask, warm)");
        }
    }
    Ok(())
}
