//! Speech timing speed: forced alignment and phone recognition of a 37.7 s
//! read clip (`speech/aaai22_abstract.wav`), one core. The target is at
//! least 20x real time, i.e. under 1.9 s per run; the real-time factor is
//! printed.
//!
//! `cargo bench --bench speech`. Needs ../shared/data (skips without it).

use criterion::{criterion_group, criterion_main, Criterion};
use innermouth::timing::speech::score::read_align_json;
use innermouth::timing::speech::{Engine, Transcript};

#[path = "../tests/common/mod.rs"]
mod common;
use common::shared;

fn speech(c: &mut Criterion) {
    let Some(wav) = shared("data/speech/aaai22_abstract.wav") else {
        return;
    };
    let reference = read_align_json(&wav.with_extension("align.json")).unwrap();
    let transcript = Transcript::parse(&reference.words.join(" "), "reference").unwrap();
    let audio = innermouth::video::audio::read(&wav).unwrap();
    let mut engine = Engine::new().unwrap();
    let seconds = audio.seconds();
    let mut g = c.benchmark_group("speech");
    g.sample_size(10);
    g.bench_function("align_37s", |b| {
        b.iter(|| {
            engine
                .align(&audio.samples, &transcript, &mut |_, _| {})
                .unwrap()
        })
    });
    g.bench_function("recognise_37s", |b| {
        b.iter(|| engine.recognise(&audio.samples, &mut |_, _| {}).unwrap())
    });
    g.finish();
    for (name, f) in [("align", true), ("recognise", false)] {
        let t = std::time::Instant::now();
        let runs = 3;
        for _ in 0..runs {
            if f {
                engine
                    .align(&audio.samples, &transcript, &mut |_, _| {})
                    .unwrap();
            } else {
                engine.recognise(&audio.samples, &mut |_, _| {}).unwrap();
            }
        }
        let per = t.elapsed().as_secs_f64() / f64::from(runs);
        println!(
            "speech/{name}: {:.1}x real time ({per:.2} s for {seconds:.1} s)",
            seconds / per
        );
    }
}

criterion_group!(benches, speech);
criterion_main!(benches);
