//! The fast patch searches against the brute-force oracle of eq. (3).

mod common;

use std::sync::Arc;

use innermouth::raster::{GrayImage, RgbImage};
use innermouth::synthesis::{
    brute_force, IndexParams, LipCrops, PatchGrid, PatchMatch, PropagationParams, Resynthesizer,
    Seam, SearchMode, SynthesisParams,
};
use proptest::prelude::*;

fn image_from(w: u32, h: u32, bytes: &[u8]) -> RgbImage {
    RgbImage::from_raw(w, h, bytes.to_vec()).unwrap()
}

/// Small random databases; few grey levels so that ties happen often.
fn db_strategy() -> impl Strategy<Value = (u32, u32, Vec<Vec<u8>>, Vec<u8>, usize, u8)> {
    (
        6u32..30,
        6u32..24,
        1usize..5,
        0usize..4,
        prop_oneof![Just(4u8), Just(255u8)],
    )
        .prop_flat_map(|(w, h, n, r, levels)| {
            let len = (w * h * 3) as usize;
            (
                Just(w),
                Just(h),
                proptest::collection::vec(proptest::collection::vec(0u8..=levels, len), n),
                proptest::collection::vec(0u8..=levels, len),
                Just(r),
                Just(levels),
            )
        })
}

/// An approximate match `a` of patch `p` is no better than the exact `b`,
/// lies inside the +-r window and the crop, and carries its true SSD.
fn check_source(
    db: &LipCrops,
    input: &RgbImage,
    grid: &PatchGrid,
    r: usize,
    p: usize,
    a: &PatchMatch,
    b: &PatchMatch,
) -> Result<(), TestCaseError> {
    let (w, h) = (db.width(), db.height());
    prop_assert!(a.ssd >= b.ssd);
    prop_assert!(a.dx.unsigned_abs() as usize <= r && a.dy.unsigned_abs() as usize <= r);
    let (x, y) = grid.corner(p);
    let (sx, sy) = (x as isize + a.dx as isize, y as isize + a.dy as isize);
    prop_assert!(sx >= 0 && sy >= 0 && sx as usize + 6 <= w && sy as usize + 6 <= h);
    let crop = db.crop(a.image as usize);
    let mut ssd = 0u32;
    for v in 0..6 {
        for u in 0..6 {
            for c in 0..3 {
                let i = ((y + v) * w + x + u) * 3 + c;
                let j = ((sy as usize + v) * w + sx as usize + u) * 3 + c;
                let d = input.as_raw()[i] as i32 - crop[j] as i32;
                ssd += (d * d) as u32;
            }
        }
    }
    prop_assert_eq!(ssd, a.ssd);
    Ok(())
}

fn params(search: SearchMode, radius: usize) -> SynthesisParams {
    SynthesisParams {
        radius,
        search,
        seam: Seam::Average,
        temporal: None,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The exact tile search returns the brute force's matches, ties included.
    #[test]
    fn exact_equals_brute_force((w, h, crops, input, r, _l) in db_strategy()) {
        let db = Arc::new(LipCrops::from_images(crops.iter().map(|c| image_from(w, h, c)).collect()).unwrap());
        let input = image_from(w, h, &input);
        let grid = PatchGrid::new(w as usize, h as usize);
        let oracle = brute_force(&db, input.as_raw(), &grid, r, &vec![false; grid.len()]);
        let mut fast = Resynthesizer::new(db.clone(), params(SearchMode::Exact, r)).unwrap();
        fast.resynthesize(&input, None).unwrap();
        prop_assert_eq!(fast.matches(), &oracle[..]);
    }

    /// With a shortlist as long as the database, the shortlist search is exact;
    /// with a shorter one it is never better than exact and each patch's SSD
    /// is the true SSD of the source it names.
    #[test]
    fn shortlist_bounds((w, h, crops, input, r, _l) in db_strategy(), k in 1usize..5) {
        let db = Arc::new(LipCrops::from_images(crops.iter().map(|c| image_from(w, h, c)).collect()).unwrap());
        let input = image_from(w, h, &input);
        let grid = PatchGrid::new(w as usize, h as usize);
        let oracle = brute_force(&db, input.as_raw(), &grid, r, &vec![false; grid.len()]);
        let mut s = Resynthesizer::new(db.clone(), params(SearchMode::Shortlist { k }, r)).unwrap();
        s.resynthesize(&input, None).unwrap();
        for (p, (a, b)) in s.matches().iter().zip(&oracle).enumerate() {
            prop_assert!(a.ssd >= b.ssd);
            let (x, y) = grid.corner(p);
            let crop = db.crop(a.image as usize);
            let mut ssd = 0u32;
            for v in 0..6 { for u in 0..6 { for c in 0..3 {
                let i = ((y + v) * w as usize + x + u) * 3 + c;
                let j = ((((y + v) as isize + a.dy as isize) as usize) * w as usize
                    + ((x + u) as isize + a.dx as isize) as usize) * 3 + c;
                let d = input.as_raw()[i] as i32 - crop[j] as i32;
                ssd += (d * d) as u32;
            }}}
            prop_assert_eq!(ssd, a.ssd);
            prop_assert!(a.dx.unsigned_abs() as usize <= r && a.dy.unsigned_abs() as usize <= r);
        }
        if k >= db.len() {
            prop_assert_eq!(s.matches(), &oracle[..]);
        }
    }

    /// The propagation search: each match names a source inside the crop and
    /// the window at its true SSD, never better than the brute force's, and
    /// patches under the keep mask are not searched; over a single crop at
    /// radius 0 (one candidate per patch) it is exact; a second frame seeded
    /// by the first is never worse than the seed.
    #[test]
    fn propagation_bounds((w, h, crops, input, r, _l) in db_strategy(), iterations in 0usize..4, random in 0usize..6, sweep in 0usize..3, step in 1usize..4, seed in any::<u64>()) {
        let db = Arc::new(LipCrops::from_images(crops.iter().map(|c| image_from(w, h, c)).collect()).unwrap());
        let input = image_from(w, h, &input);
        let grid = PatchGrid::new(w as usize, h as usize);
        let mut x = seed;
        let mask = GrayImage::from_fn(w, h, |_, _| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            image::Luma([if (x >> 60) < 4 { 255 } else { 0 }])
        });
        let skip: Vec<bool> = (0..grid.len()).map(|p| {
            let (x0, y0) = grid.corner(p);
            (y0..y0 + 6).all(|y| (x0..x0 + 6).all(|x| mask.get_pixel(x as u32, y as u32).0[0] == 255))
        }).collect();
        let oracle = brute_force(&db, input.as_raw(), &grid, r, &skip);
        let pp = PropagationParams { iterations, random, sweep, init_step: step, ..PropagationParams::default() };
        let mut s = Resynthesizer::new(db.clone(), params(SearchMode::Propagation(pp), r)).unwrap();
        s.resynthesize(&input, Some(&mask)).unwrap();
        let first = s.matches().to_vec();
        for (p, (a, b)) in first.iter().zip(&oracle).enumerate() {
            if skip[p] { prop_assert!(a.is_none()); continue; }
            check_source(&db, &input, &grid, r, p, a, b)?;
        }
        if db.len() == 1 && r == 0 {
            prop_assert_eq!(&first[..], &oracle[..]);
        }
        s.resynthesize(&input, Some(&mask)).unwrap();
        for (a, b) in s.matches().iter().zip(&first) {
            prop_assert!(a.ssd <= b.ssd);
        }
    }

    /// The indexed search with no leaf or re-rank limit is exact: the brute
    /// force's matches, ties included, cold, and seeded by another frame
    /// (a database crop) whose matches it must overturn where they are not
    /// the minimum; under a random keep mask too.
    #[test]
    fn indexed_exact_equals_brute_force((w, h, crops, input, r, _l) in db_strategy(), seed in any::<u64>()) {
        let db = Arc::new(LipCrops::from_images(crops.iter().map(|c| image_from(w, h, c)).collect()).unwrap());
        let input = image_from(w, h, &input);
        let grid = PatchGrid::new(w as usize, h as usize);
        let oracle = brute_force(&db, input.as_raw(), &grid, r, &vec![false; grid.len()]);
        let ip = IndexParams { max_leaves: 0, max_exact: 0, iterations: 0 };
        let mut s = Resynthesizer::new(db.clone(), params(SearchMode::Indexed(ip), r)).unwrap();
        s.resynthesize(&input, None).unwrap();
        prop_assert_eq!(s.matches(), &oracle[..]);
        s.reset();
        s.resynthesize(&db.crop_image(0), None).unwrap();
        s.resynthesize(&input, None).unwrap();
        prop_assert_eq!(s.matches(), &oracle[..]);
        let mut x = seed;
        let mask = GrayImage::from_fn(w, h, |_, _| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            image::Luma([if (x >> 60) < 6 { 255 } else { 0 }])
        });
        let skip: Vec<bool> = (0..grid.len()).map(|p| {
            let (x0, y0) = grid.corner(p);
            (y0..y0 + 6).all(|y| (x0..x0 + 6).all(|x| mask.get_pixel(x as u32, y as u32).0[0] == 255))
        }).collect();
        let masked = brute_force(&db, input.as_raw(), &grid, r, &skip);
        s.reset();
        s.resynthesize(&input, Some(&mask)).unwrap();
        prop_assert_eq!(s.matches(), &masked[..]);
    }

    /// The approximate indexed search (few leaves, few re-ranks, optional
    /// propagation): every match names a source inside the crop and the
    /// window at its true SSD, never better than the brute force's.
    #[test]
    fn indexed_approximate_bounds((w, h, crops, input, r, _l) in db_strategy(), max_leaves in 1usize..4, max_exact in 0usize..4, iterations in 0usize..2) {
        let db = Arc::new(LipCrops::from_images(crops.iter().map(|c| image_from(w, h, c)).collect()).unwrap());
        let input = image_from(w, h, &input);
        let grid = PatchGrid::new(w as usize, h as usize);
        let oracle = brute_force(&db, input.as_raw(), &grid, r, &vec![false; grid.len()]);
        let ip = IndexParams { max_leaves, max_exact, iterations };
        let mut s = Resynthesizer::new(db.clone(), params(SearchMode::Indexed(ip), r)).unwrap();
        s.resynthesize(&input, None).unwrap();
        for (p, (a, b)) in s.matches().iter().zip(&oracle).enumerate() {
            check_source(&db, &input, &grid, r, p, a, b)?;
        }
    }

    /// Pixels under a full keep mask are the input's; patches entirely inside
    /// it are not searched.
    #[test]
    fn keep_mask_keeps_input((w, h, crops, input, r, _l) in db_strategy(), seed in any::<u64>(), cut in any::<bool>()) {
        let db = Arc::new(LipCrops::from_images(crops.iter().map(|c| image_from(w, h, c)).collect()).unwrap());
        let input = image_from(w, h, &input);
        let mut x = seed;
        let mask = GrayImage::from_fn(w, h, |_, _| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            image::Luma([if (x >> 60) < 8 { 255 } else { 0 }])
        });
        let mut p = params(SearchMode::Exact, r);
        p.seam = if cut { Seam::MinErrorCut } else { Seam::Average };
        let mut s = Resynthesizer::new(db, p).unwrap();
        let out = s.resynthesize(&input, Some(&mask)).unwrap();
        for (xy, m) in mask.enumerate_pixels().filter(|(_, _, m)| m.0[0] == 255).map(|(x, y, m)| ((x, y), m)) {
            let _ = m;
            prop_assert_eq!(out.get_pixel(xy.0, xy.1), input.get_pixel(xy.0, xy.1));
        }
    }
}

/// A crop that is in the database is reproduced exactly (every patch finds
/// itself at SSD 0), with either seam.
#[test]
fn database_crop_reproduces_itself() {
    let (w, h) = (31u32, 25u32);
    let mut x = 7u64;
    let crops: Vec<RgbImage> = (0..3)
        .map(|_| {
            RgbImage::from_fn(w, h, |_, _| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                image::Rgb([(x >> 56) as u8, (x >> 48) as u8, (x >> 40) as u8])
            })
        })
        .collect();
    let input = crops[1].clone();
    let db = Arc::new(LipCrops::from_images(crops).unwrap());
    for seam in [Seam::Average, Seam::MinErrorCut] {
        for search in [SearchMode::Exact, SearchMode::Shortlist { k: 1 }] {
            let mut p = params(search, 2);
            p.seam = seam;
            let mut s = Resynthesizer::new(db.clone(), p).unwrap();
            let stats = s
                .resynthesize_into(&input, None, &mut RgbImage::new(1, 1))
                .unwrap();
            assert_eq!(stats.mean_ssd, 0.0, "{seam:?} {search:?}");
            let out = s.resynthesize(&input, None).unwrap();
            assert_eq!(out, input, "{seam:?} {search:?}");
        }
    }
}

/// Bad sizes are errors, not panics.
#[test]
fn size_mismatch_is_an_error() {
    let db = Arc::new(LipCrops::from_images(vec![RgbImage::new(12, 12)]).unwrap());
    let mut s = Resynthesizer::new(db, SynthesisParams::default()).unwrap();
    let err = s.resynthesize(&RgbImage::new(13, 12), None).unwrap_err();
    assert!(err.to_string().contains("13x12"), "{err}");
    let err = s
        .resynthesize(&RgbImage::new(12, 12), Some(&GrayImage::new(3, 3)))
        .unwrap_err();
    assert!(err.to_string().contains("3x3"), "{err}");
    assert!(LipCrops::from_images(vec![RgbImage::new(12, 12), RgbImage::new(12, 13)]).is_err());
    assert!(LipCrops::from_images(vec![]).is_err());
    assert!(LipCrops::from_images(vec![RgbImage::new(5, 12)]).is_err());
}
