//! Landmark speed: one 68-point fit, and the whole landmarks job
//! (decode -> track + fit -> draw -> H.264 encode) on a 512x512 25 fps clip,
//! the model loaded once outside the measurement (a clone per iteration is
//! included: about 30 ms).
//!
//! `cargo bench --bench landmarks`. Needs ../shared/data (skips without it)
//! and the dlib model.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use innermouth::face::{DlibLandmarks, LandmarkDetector, ShapeModel};
use innermouth::pipeline::landmarks::{self, LandmarksJob};
use innermouth::raster::read_rgb;

#[path = "../tests/common/mod.rs"]
mod common;
use common::shared;

fn fit(c: &mut Criterion) {
    let Some(frame) = shared("oracle/landmarks/hdtf_rd_radio2_f050.png") else {
        return;
    };
    let img = read_rgb(frame).unwrap();
    let model = ShapeModel::load_default(None).unwrap();
    let mut dlib = DlibLandmarks::with_model(model);
    let face = dlib.detect(&img)[0];
    let mut g = c.benchmark_group("landmarks");
    g.throughput(Throughput::Elements(1));
    g.bench_function("fit_68_points_per_face", |b| {
        b.iter(|| dlib.fit(&img, &face))
    });
    g.bench_function("hog_detect_512x512", |b| b.iter(|| dlib.detect(&img)));
    g.finish();
}

fn job(c: &mut Criterion) {
    let Some(clip) = shared("data/talking/hdtf_rd_radio2.mp4") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let model = ShapeModel::load_default(None).unwrap();
    let mut g = c.benchmark_group("landmarks_job");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(30));
    // 200 frames per iteration: criterion's elements/s is frames/s.
    g.throughput(Throughput::Elements(200));
    g.bench_function("decode_track_encode_hdtf_512", |b| {
        b.iter(|| {
            let mut job = LandmarksJob::new(&clip);
            job.overlay = Some(dir.path().join("o.mp4"));
            let _ = std::fs::remove_file(dir.path().join("o.mp4"));
            let dlib = DlibLandmarks::with_model(model.clone());
            let r = landmarks::run_with(&job, dlib, &mut |_| {}).unwrap();
            assert_eq!(r.frames, 200);
        })
    });
    g.finish();
}

criterion_group!(benches, fit, job);
criterion_main!(benches);
