//! End-to-end throughput of `innermouth apply` at the paper's scale: a
//! 512x512 talking-head clip (hdtf_rd_radio2, 200 frames) through decode,
//! landmarks, teeth placement, composite, re-synthesis from a lip database
//! of about 2200 crops (2281: four other HDTF clips, three LivePortrait,
//! three video-retalking and one StyleTalk clip, none of the clip's person),
//! Poisson blend and H.264 encode. Target: at least 25 frames/s, i.e. at
//! most 8 s per run of 200 frames. Cases: the default (propagation patch
//! search), the paper preset (indexed search), and the default with the
//! indexed search.
//! Each run includes its set-up (teeth database from the photo, skull
//! anchors, lip database, patch index cells), as a user's run does.
//!
//! The lip database is built once into Cargo's target tmp dir and reused.
//! Needs `../shared/data` (skips with a message when absent).

use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, Criterion};
use innermouth::db::lips::{build_lip_db, LipBuildOptions, LipSource};
use innermouth::face::DlibLandmarks;
use innermouth::pipeline::apply::{self, ApplyJob};
use innermouth::pipeline::settings::Preset;
use innermouth::synthesis::SearchMode;

#[path = "../tests/common/mod.rs"]
mod common;

const LIP_CLIPS: [&str; 11] = [
    "hdtf_rd_radio34",
    "hdtf_wda_markey",
    "hdtf_wda_menendez",
    "hdtf_wda_ocasiocortez",
    "lp_d0_man_greenscreen",
    "lp_d10_woman",
    "lp_d12_man_glasses",
    "vr_face1_man_suit",
    "vr_face2_man_map",
    "vr_face5_woman_glasses",
    "sty_noem",
];

fn lip_db(talking: &Path) -> PathBuf {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench_lips_2281.imdb");
    if !path.exists() {
        let sources: Vec<LipSource> = LIP_CLIPS
            .iter()
            .map(|c| LipSource {
                video: talking.join(format!("{c}.mp4")),
                person: (*c).to_string(),
            })
            .collect();
        let detector = DlibLandmarks::new(None).expect("landmark model");
        build_lip_db(
            &sources,
            &path,
            &LipBuildOptions::default(),
            detector,
            |_, _, _| {},
        )
        .expect("lip database");
    }
    path
}

fn job(video: PathBuf, teeth: PathBuf, lips: PathBuf, out: PathBuf, preset: Preset) -> ApplyJob {
    ApplyJob::new(video, out)
        .teeth(teeth)
        .lips(lips)
        .settings(preset.settings())
}

fn bench_apply(c: &mut Criterion) {
    let (Some(talking), Some(teeth)) = (
        common::shared("data/talking"),
        common::shared("data/teeth/lacamoire_smile.jpg"),
    ) else {
        return;
    };
    let lips = lip_db(&talking);
    let dir = tempfile::tempdir().expect("tempdir");
    let mut g = c.benchmark_group("apply_512x512_200_frames_2281_crops");
    g.sample_size(10);
    let cases = [
        ("default", Preset::Improved, "propagation"),
        ("paper", Preset::Paper, "indexed"),
        ("default_indexed", Preset::Improved, "indexed"),
    ];
    for (name, preset, search) in cases {
        let mut j = job(
            talking.join("hdtf_rd_radio2.mp4"),
            teeth.clone(),
            lips.clone(),
            dir.path().join(format!("{name}.mp4")),
            preset,
        );
        j.settings.render.synthesis.search = SearchMode::from_name(search).expect("search");
        let r = apply::run(&j, &mut |_| {}).expect("apply");
        let per_frame: Vec<String> = r
            .times
            .stages()
            .iter()
            .map(|(n, s)| format!("{n} {:.1}", s * 1e3 / r.frames as f64))
            .collect();
        eprintln!("{name}: ms per frame: {}", per_frame.join(", "));
        g.bench_function(name, |b| {
            b.iter(|| apply::run(&j, &mut |_| {}).expect("apply").frames)
        });
    }
    g.finish();
}

criterion_group!(benches, bench_apply);
criterion_main!(benches);
