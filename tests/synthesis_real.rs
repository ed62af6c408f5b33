//! The searches on real mouth crops (cut from the oracle frames in
//! shared/oracle/landmarks around dlib's mouth points), and the SIMD kernel
//! against the portable one.

mod common;

use std::sync::Arc;

use innermouth::raster::{read_rgb, RgbImage};
use innermouth::synthesis::{
    brute_force, kernel, IndexParams, LipCrops, PatchGrid, PropagationParams, Resynthesizer, Seam,
    SearchMode, SynthesisParams, TemporalCoherence, CROP_HEIGHT, CROP_WIDTH,
};
use proptest::prelude::*;

/// 241x201 crops centred on the mouth (landmarks 48-67) of every oracle frame
/// large enough to hold one.
fn real_crops() -> Option<Vec<RgbImage>> {
    let jsonl = common::shared("oracle/landmarks/dlib_cpp_reference.jsonl")?;
    let dir = jsonl.parent().expect("parent").to_path_buf();
    let mut crops = Vec::new();
    for line in std::fs::read_to_string(&jsonl).expect("read").lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("json");
        let path = dir.join(v["image"].as_str().expect("image"));
        let Ok(img) = read_rgb(&path) else { continue };
        let Some(face) = v["faces"].get(0) else {
            continue;
        };
        let pts = face["landmarks68"].as_array().expect("points");
        let mouth: Vec<(f64, f64)> = pts[48..68]
            .iter()
            .map(|p| (p[0].as_f64().expect("x"), p[1].as_f64().expect("y")))
            .collect();
        let cx = mouth.iter().map(|p| p.0).sum::<f64>() / 20.0;
        let cy = mouth.iter().map(|p| p.1).sum::<f64>() / 20.0;
        let x0 =
            (cx as i64 - CROP_WIDTH as i64 / 2).clamp(0, img.width() as i64 - CROP_WIDTH as i64);
        let y0 =
            (cy as i64 - CROP_HEIGHT as i64 / 2).clamp(0, img.height() as i64 - CROP_HEIGHT as i64);
        if x0 < 0 || y0 < 0 {
            continue;
        }
        crops.push(
            image::imageops::crop_imm(&img, x0 as u32, y0 as u32, CROP_WIDTH, CROP_HEIGHT)
                .to_image(),
        );
    }
    assert!(
        crops.len() >= 4,
        "expected several oracle frames, found {}",
        crops.len()
    );
    Some(crops)
}

/// Exact and shortlist searches against the brute force on real crops: one
/// crop held out as the input, the others the database.
#[test]
fn real_crops_exact_equals_brute_force() {
    let Some(mut crops) = real_crops() else {
        return;
    };
    let input = crops.remove(0);
    let db = Arc::new(LipCrops::from_images(crops).expect("db"));
    let grid = PatchGrid::new(db.width(), db.height());
    for radius in [0usize, 2] {
        let oracle = brute_force(&db, input.as_raw(), &grid, radius, &vec![false; grid.len()]);
        let p = SynthesisParams {
            radius,
            search: SearchMode::Exact,
            seam: Seam::Average,
            temporal: None,
        };
        let mut exact = Resynthesizer::new(db.clone(), p).expect("params");
        let out = exact.resynthesize(&input, None).expect("frame");
        assert_eq!(exact.matches(), &oracle[..], "radius {radius}");
        assert_eq!(out.dimensions(), input.dimensions());
        let exact_mean = oracle.iter().map(|m| m.ssd as f64).sum::<f64>() / oracle.len() as f64;
        let mut short = Resynthesizer::new(
            db.clone(),
            SynthesisParams {
                search: SearchMode::Shortlist { k: 2 },
                ..p
            },
        )
        .expect("params");
        let stats = short
            .resynthesize_into(&input, None, &mut RgbImage::new(1, 1))
            .expect("frame");
        assert!(stats.mean_ssd >= exact_mean - 1e-9);
        for (a, b) in short.matches().iter().zip(&oracle) {
            assert!(a.ssd >= b.ssd);
        }
        // A shortlist as long as the database is exact.
        let mut full = Resynthesizer::new(
            db.clone(),
            SynthesisParams {
                search: SearchMode::Shortlist { k: db.len() },
                ..p
            },
        )
        .expect("params");
        full.resynthesize(&input, None).expect("frame");
        assert_eq!(full.matches(), &oracle[..]);
        eprintln!(
            "radius {radius}: exact mean SSD {exact_mean:.1}, shortlist k=2 {:.1}",
            stats.mean_ssd
        );
    }
}

/// The temporal term: with unbounded slack the second frame keeps every
/// source of the first; with zero slack it is the frame's own exact answer.
#[test]
fn temporal_term_keeps_or_releases_sources() {
    let Some(mut crops) = real_crops() else {
        return;
    };
    let a = crops.remove(0);
    let b = crops.remove(0);
    let db = Arc::new(LipCrops::from_images(crops).expect("db"));
    let base = SynthesisParams {
        radius: 2,
        search: SearchMode::Exact,
        seam: Seam::MinErrorCut,
        temporal: None,
    };
    let mut fresh = Resynthesizer::new(db.clone(), base).expect("params");
    fresh.resynthesize(&a, None).expect("frame");
    let a_matches = fresh.matches().to_vec();
    fresh.reset();
    fresh.resynthesize(&b, None).expect("frame");
    let b_matches = fresh.matches().to_vec();
    assert_ne!(a_matches, b_matches);
    let sticky = TemporalCoherence {
        relative: 1e9,
        absolute: u32::MAX / 2,
    };
    let mut r = Resynthesizer::new(
        db.clone(),
        SynthesisParams {
            temporal: Some(sticky),
            ..base
        },
    )
    .expect("params");
    r.resynthesize(&a, None).expect("frame");
    let stats = r
        .resynthesize_into(&b, None, &mut RgbImage::new(1, 1))
        .expect("frame");
    assert!(stats.kept_from_previous > 0);
    for (m, q) in r.matches().iter().zip(&a_matches) {
        assert_eq!((m.image, m.dx, m.dy), (q.image, q.dx, q.dy));
    }
    let strict = TemporalCoherence {
        relative: 0.0,
        absolute: 0,
    };
    let mut r = Resynthesizer::new(
        db,
        SynthesisParams {
            temporal: Some(strict),
            ..base
        },
    )
    .expect("params");
    r.resynthesize(&a, None).expect("frame");
    r.resynthesize(&b, None).expect("frame");
    for (m, q) in r.matches().iter().zip(&b_matches) {
        assert_eq!(m.ssd, q.ssd, "zero slack keeps a source only at equal cost");
    }
}

proptest! {
    /// The dispatched kernel (the loop compiled for AVX2 where the CPU has
    /// it) and the portable one (compiled for baseline x86-64) each equal
    /// the obvious sum in 64-bit integers.
    #[test]
    fn kernel_dispatch_equals_portable(a in proptest::collection::vec(any::<u8>(), 0..300), seed in any::<u8>(), start in proptest::collection::vec(0u32..1_000_000, 300)) {
        let b: Vec<u8> = a.iter().map(|&v| v.wrapping_mul(seed).wrapping_add(7)).collect();
        let mut p = start[..a.len()].to_vec();
        let mut d = p.clone();
        kernel::accumulate_sq_diff_portable(&mut p, &a, &b);
        kernel::accumulate_sq_diff_dispatched(&mut d, &a, &b);
        for j in 0..a.len() {
            let diff = a[j] as i64 - b[j] as i64;
            let want = start[j] as i64 + diff * diff;
            prop_assert_eq!(p[j] as i64, want, "portable, element {}", j);
            prop_assert_eq!(d[j] as i64, want, "dispatched, element {}", j);
        }
    }
}

/// The exact search gives the same matches on the portable path as on the
/// AVX2 path (when the CPU has it). The switch is one of the `internals`
/// hooks, which the test command turns on.
#[cfg(feature = "internals")]
#[test]
fn portable_path_equals_fast_path() {
    let Some(mut crops) = real_crops() else {
        return;
    };
    let input = crops.remove(0);
    let db = Arc::new(LipCrops::from_images(crops).expect("db"));
    let p = SynthesisParams {
        radius: 3,
        search: SearchMode::Exact,
        seam: Seam::Average,
        temporal: None,
    };
    let mut fast = Resynthesizer::new(db.clone(), p).expect("params");
    fast.resynthesize(&input, None).expect("frame");
    kernel::force_portable(true);
    let mut slow = Resynthesizer::new(db, p).expect("params");
    let r = slow.resynthesize(&input, None);
    kernel::force_portable(false);
    r.expect("frame");
    assert_eq!(fast.matches(), slow.matches());
}

/// Runs `params` (an approximate search) on `input`, checks that every
/// match names a valid source at its true SSD within +-8 px and is never
/// better than `exact`'s, and returns the frame's mean-SSD gap to
/// `exact_mean`.
fn approximate_gap(
    db: &Arc<LipCrops>,
    input: &RgbImage,
    exact: &Resynthesizer,
    exact_mean: f64,
    params: SynthesisParams,
) -> f64 {
    let grid = PatchGrid::new(db.width(), db.height());
    let mut fast = Resynthesizer::new(db.clone(), params).expect("params");
    let stats = fast
        .resynthesize_into(input, None, &mut RgbImage::new(1, 1))
        .expect("frame");
    for (i, (a, b)) in fast.matches().iter().zip(exact.matches()).enumerate() {
        assert!(a.ssd >= b.ssd, "patch {i}: {a:?} better than exact {b:?}");
        let (x, y) = grid.corner(i);
        let ssd = patch_ssd_slow(
            input.as_raw(),
            db.crop(a.image as usize),
            db.width(),
            x,
            y,
            a.dx,
            a.dy,
        );
        assert_eq!(ssd, a.ssd, "patch {i}");
        assert!(a.dx.abs() <= 8 && a.dy.abs() <= 8);
    }
    stats.mean_ssd / exact_mean - 1.0
}

/// The propagation search on real crops at the paper's radius: every match
/// names a valid source at its true SSD, never better than exact, and the
/// frame's mean SSD stays within the bound measured for this database (one
/// crop held out as the input, the others the database).
#[test]
fn propagation_gap_on_real_crops() {
    let Some(mut crops) = real_crops() else {
        return;
    };
    let input = crops.remove(0);
    let db = Arc::new(LipCrops::from_images(crops).expect("db"));
    let p = SynthesisParams {
        radius: 8,
        search: SearchMode::Exact,
        seam: Seam::Average,
        temporal: None,
    };
    let mut exact = Resynthesizer::new(db.clone(), p).expect("params");
    let exact_stats = exact
        .resynthesize_into(&input, None, &mut RgbImage::new(1, 1))
        .expect("frame");
    let gap = approximate_gap(
        &db,
        &input,
        &exact,
        exact_stats.mean_ssd,
        SynthesisParams {
            search: SearchMode::Propagation(PropagationParams::default()),
            ..p
        },
    );
    eprintln!(
        "{} crops: exact mean SSD {:.1}, propagation {:.1}, gap {:.1} %",
        db.len(),
        exact_stats.mean_ssd,
        exact_stats.mean_ssd * (1.0 + gap),
        gap * 100.0
    );
    assert!(gap <= PROPAGATION_GAP_BOUND, "gap {gap}");
}

/// The indexed search on real crops at the paper's radius: without limits
/// it returns the exact search's matches (the code lower bound holds on real
/// data); with the default limits every match is valid, never better than
/// exact, and the mean SSD stays within the bound measured here.
#[test]
fn indexed_search_on_real_crops() {
    let Some(mut crops) = real_crops() else {
        return;
    };
    let input = crops.remove(0);
    let next = crops.remove(0);
    let db = Arc::new(LipCrops::from_images(crops).expect("db"));
    let p = SynthesisParams {
        radius: 8,
        search: SearchMode::Exact,
        seam: Seam::Average,
        temporal: None,
    };
    let mut exact = Resynthesizer::new(db.clone(), p).expect("params");
    let exact_stats = exact
        .resynthesize_into(&input, None, &mut RgbImage::new(1, 1))
        .expect("frame");
    let unlimited = IndexParams {
        max_leaves: 0,
        max_exact: 0,
        iterations: 0,
    };
    let mut full = Resynthesizer::new(
        db.clone(),
        SynthesisParams {
            search: SearchMode::Indexed(unlimited),
            ..p
        },
    )
    .expect("params");
    full.resynthesize(&next, None).expect("frame");
    full.resynthesize(&input, None).expect("frame");
    assert_eq!(full.matches(), exact.matches());
    let gap = approximate_gap(
        &db,
        &input,
        &exact,
        exact_stats.mean_ssd,
        SynthesisParams {
            search: SearchMode::Indexed(IndexParams::default()),
            ..p
        },
    );
    eprintln!(
        "{} crops: exact mean SSD {:.1}, indexed {:.1}, gap {:.2} %",
        db.len(),
        exact_stats.mean_ssd,
        exact_stats.mean_ssd * (1.0 + gap),
        gap * 100.0
    );
    assert!(gap <= INDEXED_GAP_BOUND, "gap {gap}");
}

/// Measured gap of the default indexed search on the oracle crops (see
/// `indexed_search_on_real_crops`): 0.004 % (0.55 % with 48 leaves); the
/// bound is the paper-scale target.
const INDEXED_GAP_BOUND: f64 = 0.02;

/// Measured gap of the default propagation search on the oracle crops: 1.3 %
/// (see `propagation_gap_on_real_crops`), with margin.
const PROPAGATION_GAP_BOUND: f64 = 0.04;

fn patch_ssd_slow(a: &[u8], b: &[u8], w: usize, x: usize, y: usize, dx: i8, dy: i8) -> u32 {
    let mut s = 0;
    for v in 0..6 {
        for u in 0..6 {
            for c in 0..3 {
                let i = ((y + v) * w + x + u) * 3 + c;
                let j = (((y + v) as isize + dy as isize) as usize * w
                    + ((x + u) as isize + dx as isize) as usize)
                    * 3
                    + c;
                let d = a[i] as i32 - b[j] as i32;
                s += (d * d) as u32;
            }
        }
    }
    s
}

proptest! {
    /// The 108-value patch kernel: the dispatched path (AVX2 when present)
    /// returns the portable path's value, which is the exact SSD whenever it
    /// is at most the bound.
    #[test]
    fn patch_kernel_dispatch_equals_portable(
        q in proptest::collection::vec(any::<u8>(), 108),
        crop in proptest::collection::vec(any::<u8>(), 30 * 10 * 3),
        x in 0usize..24, y in 0usize..4, bound in prop_oneof![Just(u32::MAX), 0u32..200_000],
    ) {
        let q: [u8; 108] = q.try_into().unwrap();
        let start = (y * 30 + x) * 3;
        let a = kernel::patch_ssd_bounded_portable(&q, &crop, start, 90, bound);
        let b = kernel::patch_ssd_bounded_dispatched(&q, &crop, start, 90, bound);
        prop_assert_eq!(a, b);
        let mut exact = 0u32;
        for r in 0..6 { for j in 0..18 {
            let d = q[r * 18 + j] as i32 - crop[start + r * 90 + j] as i32;
            exact += (d * d) as u32;
        }}
        if a <= bound { prop_assert_eq!(a, exact); } else { prop_assert!(exact > bound); }
    }
}

/// The temporal term with the indexed search (seeded by the previous
/// frame): with unbounded slack the second frame keeps every source of the
/// first; with the default slack some are kept and the rest re-searched.
#[test]
fn temporal_term_with_indexed_search() {
    let Some(mut crops) = real_crops() else {
        return;
    };
    let a = crops.remove(0);
    let b = crops.remove(0);
    let db = Arc::new(LipCrops::from_images(crops).expect("db"));
    let sticky = SynthesisParams {
        radius: 8,
        search: SearchMode::Indexed(IndexParams::default()),
        seam: Seam::MinErrorCut,
        temporal: Some(TemporalCoherence {
            relative: 1e9,
            absolute: u32::MAX / 2,
        }),
    };
    let mut r = Resynthesizer::new(db.clone(), sticky).expect("params");
    r.resynthesize(&a, None).expect("frame");
    let first = r.matches().to_vec();
    let stats = r
        .resynthesize_into(&b, None, &mut RgbImage::new(1, 1))
        .expect("frame");
    assert!(stats.kept_from_previous > 0);
    for (m, q) in r.matches().iter().zip(&first) {
        assert_eq!((m.image, m.dx, m.dy), (q.image, q.dx, q.dy));
    }
    let mut d = Resynthesizer::new(
        db,
        SynthesisParams {
            temporal: Some(TemporalCoherence::default()),
            ..sticky
        },
    )
    .expect("params");
    d.resynthesize(&a, None).expect("frame");
    let stats = d
        .resynthesize_into(&b, None, &mut RgbImage::new(1, 1))
        .expect("frame");
    assert!(stats.kept_from_previous > 0 && stats.kept_from_previous < stats.patches);
}
