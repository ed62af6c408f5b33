//! Teeth speed: mean-shift segmentation of one mouth crop (what accuracy
//! measurement runs per frame), and placing one frame's two layers.
//!
//! `cargo bench --bench teeth`. Needs ../shared/data (skips without it)
//! and the dlib model.

use criterion::{criterion_group, criterion_main, Criterion};
use innermouth::face::{DlibLandmarks, MouthCrop, MouthGeometry};
use innermouth::raster::{read_rgb, RgbaImage};
use innermouth::teeth::segment::{segment_mouth, SegmentParams};
use innermouth::teeth::{build_from_photo, TeethPlacer};

#[path = "../tests/common/mod.rs"]
mod common;
use common::shared;

fn teeth(c: &mut Criterion) {
    let Some(photo) = shared("data/teeth/biden_official_portrait.jpg") else {
        return;
    };
    let mut f = DlibLandmarks::new(None).unwrap();
    let img = read_rgb(&photo).unwrap();
    let lm = f.faces(&img)[0].landmarks;
    let crop = MouthCrop::new(&lm, MouthGeometry::default());
    let mouth = crop.extract(&img);
    let l = crop.landmarks_in_crop(&lm);
    let mut g = c.benchmark_group("teeth");
    g.bench_function("segment_mouth_241x201", |b| {
        b.iter(|| {
            segment_mouth(
                &mouth,
                &l.inner_lip(),
                &l.outer_lip(),
                120.0,
                &SegmentParams::default(),
            )
        })
    });
    let (db, _) = build_from_photo(&photo, &mut f, None).unwrap();
    let mut placer = TeethPlacer::new(db, &lm);
    let (mut up, mut lo) = (RgbaImage::new(1, 1), RgbaImage::new(1, 1));
    g.bench_function("place_into_one_frame", |b| {
        b.iter(|| placer.place_into(&lm, &crop, &mut up, &mut lo).unwrap())
    });
    g.finish();
}

criterion_group!(benches, teeth);
criterion_main!(benches);
