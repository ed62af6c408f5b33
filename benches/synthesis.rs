//! Patch re-synthesis speed at the paper's scale (2213 crops of 241x201,
//! R = 8).
//!
//! Real crops are read from `$INNERMOUTH_LIP_CROPS` (default `/tmp/im_crops/db`,
//! made by `scripts/make_crops.sh`) and the input frame from
//! `$INNERMOUTH_TEST_CROPS` (default `/tmp/im_crops/test`); without them a
//! random database of the same size is used. The brute force and the exact
//! search run on a subset and are printed extrapolated to the whole database
//! (both are linear in the number of crops). The propagation search (the
//! filter's default) runs on the whole database, cold and warm, over the full
//! crop and under the default mouth keep mask (outside a 65 x 45 px ellipse
//! kept); so does the indexed search (the library's default, within 2 % of
//! exact), its index built once before.

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use innermouth::raster::{read_rgb, GrayImage, RgbImage};
use innermouth::synthesis::{
    brute_force, kernel, IndexParams, LipCrops, PatchGrid, PropagationParams, Resynthesizer, Seam,
    SearchMode, SynthesisParams, CROP_HEIGHT, CROP_WIDTH,
};

const PAPER_DB_LEN: usize = 2213;

fn random_crop(seed: u64) -> RgbImage {
    let mut x = seed | 1;
    RgbImage::from_fn(CROP_WIDTH, CROP_HEIGHT, |_, _| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        image::Rgb([(x >> 56) as u8, (x >> 48) as u8, (x >> 40) as u8])
    })
}

/// The database, the input frame and the frame after it (for warm runs).
fn load() -> (Arc<LipCrops>, RgbImage, RgbImage) {
    let db_dir = std::env::var_os("INNERMOUTH_LIP_CROPS")
        .map_or(PathBuf::from("/tmp/im_crops/db"), PathBuf::from);
    let test_dir = std::env::var_os("INNERMOUTH_TEST_CROPS")
        .map_or(PathBuf::from("/tmp/im_crops/test"), PathBuf::from);
    if let Ok(db) = LipCrops::from_dir(&db_dir) {
        let mut tests: Vec<_> = std::fs::read_dir(&test_dir)
            .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
            .unwrap_or_default();
        tests.sort();
        if let (Some(p), Some(q)) = (tests.get(tests.len() / 2), tests.get(tests.len() / 2 + 1)) {
            eprintln!(
                "real lip database: {} crops from {}",
                db.len(),
                db_dir.display()
            );
            return (
                Arc::new(db),
                read_rgb(p).expect("test crop"),
                read_rgb(q).expect("test crop"),
            );
        }
    }
    eprintln!(
        "no real crops at {}: using {PAPER_DB_LEN} random crops",
        db_dir.display()
    );
    let db =
        LipCrops::from_images((0..PAPER_DB_LEN as u64).map(random_crop).collect()).expect("db");
    (Arc::new(db), random_crop(999_999), random_crop(999_998))
}

/// Keep mask of the default mouth region: everything outside an ellipse of
/// 65 x 45 px around the crop centre (lips and inner mouth) is kept.
fn mouth_keep_mask(w: u32, h: u32) -> GrayImage {
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    GrayImage::from_fn(w, h, |x, y| {
        let (u, v) = ((x as f64 - cx) / 65.0, (y as f64 - cy) / 45.0);
        image::Luma([if u * u + v * v <= 1.0 { 0 } else { 255 }])
    })
}

fn params(search: SearchMode) -> SynthesisParams {
    SynthesisParams {
        radius: 8,
        search,
        seam: Seam::Average,
        temporal: None,
    }
}

fn bench(c: &mut Criterion) {
    let (db, input, next) = load();
    let grid = PatchGrid::new(db.width(), db.height());
    let skip = vec![false; grid.len()];
    let mut g = c.benchmark_group("synthesis");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));

    let sub4 = db.subset(&(0..4.min(db.len())).collect::<Vec<_>>());
    g.bench_function("brute_force_4_crops", |b| {
        b.iter(|| black_box(brute_force(&sub4, input.as_raw(), &grid, 8, &skip)))
    });
    let sub16 = Arc::new(db.subset(&(0..16.min(db.len())).collect::<Vec<_>>()));
    let mut exact = Resynthesizer::new(sub16, params(SearchMode::Exact)).expect("params");
    let mut out = RgbImage::new(1, 1);
    g.bench_function("exact_16_crops", |b| {
        b.iter(|| {
            exact.reset();
            black_box(
                exact
                    .resynthesize_into(&input, None, &mut out)
                    .expect("frame"),
            )
        })
    });
    for k in [4usize, 8] {
        let mut fast =
            Resynthesizer::new(db.clone(), params(SearchMode::Shortlist { k })).expect("params");
        g.bench_function(format!("shortlist_k{k}_{}_crops_cold", db.len()), |b| {
            b.iter(|| {
                fast.reset();
                black_box(
                    fast.resynthesize_into(&input, None, &mut out)
                        .expect("frame"),
                )
            })
        });
    }
    // The propagation search: cold (no previous frame), and warm (each call
    // seeded by the previous call on the neighbouring frame), over the full
    // crop and under the default mouth keep mask.
    let mask = mouth_keep_mask(db.width() as u32, db.height() as u32);
    let mut pm = Resynthesizer::new(
        db.clone(),
        params(SearchMode::Propagation(PropagationParams::default())),
    )
    .expect("params");
    for (name, m) in [("full", None), ("mouth", Some(&mask))] {
        g.bench_function(format!("propagation_{name}_{}_crops_cold", db.len()), |b| {
            b.iter(|| {
                pm.reset();
                black_box(pm.resynthesize_into(&input, m, &mut out).expect("frame"))
            })
        });
        let mut flip = false;
        pm.reset();
        g.bench_function(format!("propagation_{name}_{}_crops_warm", db.len()), |b| {
            b.iter(|| {
                flip = !flip;
                let f = if flip { &next } else { &input };
                black_box(pm.resynthesize_into(f, m, &mut out).expect("frame"))
            })
        });
    }
    // The indexed search (the library's default): the index is built once per
    // database, outside the timing (its build time is printed).
    let t = std::time::Instant::now();
    let ix = db.patch_index();
    eprintln!(
        "patch index: {} patches, {:.2} GB, built in {:.1} s",
        ix.patches(),
        ix.memory_bytes() as f64 / 1e9,
        t.elapsed().as_secs_f64()
    );
    let mut indexed = Resynthesizer::new(
        db.clone(),
        params(SearchMode::Indexed(IndexParams::default())),
    )
    .expect("params");
    for (name, m) in [("full", None), ("mouth", Some(&mask))] {
        g.bench_function(format!("indexed_{name}_{}_crops_cold", db.len()), |b| {
            b.iter(|| {
                indexed.reset();
                black_box(
                    indexed
                        .resynthesize_into(&input, m, &mut out)
                        .expect("frame"),
                )
            })
        });
        let mut flip = false;
        indexed.reset();
        g.bench_function(format!("indexed_{name}_{}_crops_warm", db.len()), |b| {
            b.iter(|| {
                flip = !flip;
                let f = if flip { &next } else { &input };
                black_box(indexed.resynthesize_into(f, m, &mut out).expect("frame"))
            })
        });
    }
    let mut seamed = Resynthesizer::new(
        db.clone(),
        SynthesisParams {
            seam: Seam::MinErrorCut,
            ..params(SearchMode::Shortlist { k: 4 })
        },
    )
    .expect("params");
    g.bench_function(
        format!("shortlist_k4_min_error_cut_{}_crops_cold", db.len()),
        |b| {
            b.iter(|| {
                seamed.reset();
                black_box(
                    seamed
                        .resynthesize_into(&input, None, &mut out)
                        .expect("frame"),
                )
            })
        },
    );
    g.finish();

    // The inner kernel, portable vs dispatched (AVX2 when present): one tile
    // row band of 81 bytes, 3 rows.
    let a: Vec<u8> = (0..81 * 3).map(|i| (i * 37 % 251) as u8).collect();
    let bb: Vec<u8> = (0..81 * 3).map(|i| (i * 91 % 241) as u8).collect();
    let mut acc = vec![0u32; 81];
    let mut g = c.benchmark_group("kernel");
    g.bench_function("band_portable", |b| {
        b.iter(|| {
            for r in 0..3 {
                kernel::accumulate_sq_diff_portable(
                    &mut acc,
                    &a[r * 81..(r + 1) * 81],
                    &bb[r * 81..(r + 1) * 81],
                );
            }
            black_box(&acc);
        })
    });
    g.bench_function("band_dispatched", |b| {
        b.iter(|| {
            for r in 0..3 {
                kernel::accumulate_sq_diff_dispatched(
                    &mut acc,
                    &a[r * 81..(r + 1) * 81],
                    &bb[r * 81..(r + 1) * 81],
                );
            }
            black_box(&acc);
        })
    });
    // The 108-value patch distance of the propagation search: 256 candidates
    // of one crop (time / 256 = ns per distance), no early exit.
    let q: [u8; 108] = std::array::from_fn(|i| (i * 53 % 256) as u8);
    let crop = db.crop(0);
    let stride = db.width() * 3;
    let starts: Vec<usize> = (0..256)
        .map(|i| ((40 + i / 16) * db.width() + 40 + i % 16) * 3)
        .collect();
    g.bench_function("patch108_x256_portable", |b| {
        b.iter(|| {
            starts
                .iter()
                .map(|&s| kernel::patch_ssd_bounded_portable(&q, crop, s, stride, u32::MAX))
                .sum::<u32>()
        })
    });
    g.bench_function("patch108_x256_dispatched", |b| {
        b.iter(|| {
            starts
                .iter()
                .map(|&s| kernel::patch_ssd_bounded_dispatched(&q, crop, s, stride, u32::MAX))
                .sum::<u32>()
        })
    });
    g.finish();
    eprintln!(
        "extrapolate: brute force x {:.0} and exact x {:.0} for {} crops",
        db.len() as f64 / 4.0,
        db.len() as f64 / 16.0,
        db.len()
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
