//! Opening a lip-database-sized `.imdb` file (METHOD 3.2: 2213 mouth images
//! of 241x201 px, with 68 landmarks each). Target: open in at most 100 ms.
//!
//! Also measures the first access of one image (its lazy checksum) and, for
//! comparison, the full `verify()` that open deliberately does not do. Set
//! `INNERMOUTH_BENCH_DB=path.imdb` to also time opening a real database.

use criterion::{criterion_group, criterion_main, Criterion};
use innermouth::db::{Database, DbWriter, Entry, LayerKind, SourceFrame};
use innermouth::raster::Point;

/// Number of images in the paper's lip database (METHOD 3.2).
const LIP_DB_LEN: usize = 2213;

fn build(path: &std::path::Path) {
    let mut w = DbWriter::create(path, "benchmark lip database").expect("create");
    let len = 241 * 201 * 3;
    let mut px = vec![0u8; len];
    for i in 0..LIP_DB_LEN {
        for (k, b) in px.iter_mut().enumerate() {
            *b = (k * 7 + i * 13) as u8;
        }
        let mut e = Entry::new(LayerKind::LipRgb, format!("person{}", i % 7));
        e.source = Some(SourceFrame {
            video: format!("video{}.mp4", i % 7),
            frame: i as u32,
        });
        e.landmarks = (0..68)
            .map(|k| Point::new(k as f32, i as f32 * 0.01))
            .collect();
        w.push(e, &px).expect("push");
    }
    w.finish().expect("finish");
}

fn bench_open(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("lips.imdb");
    build(&path);
    let mut g = c.benchmark_group("db_open_2213x241x201");
    g.bench_function("open", |b| {
        b.iter(|| Database::open(&path).expect("open").len())
    });
    g.bench_function("open_and_first_access_of_one_image", |b| {
        b.iter(|| {
            let db = Database::open(&path).expect("open");
            db.pixels(1000).expect("pixels")[0]
        })
    });
    g.sample_size(10);
    g.bench_function("open_and_verify_all", |b| {
        b.iter(|| {
            let db = Database::open(&path).expect("open");
            db.verify().expect("verify");
        })
    });
    if let Some(real) = std::env::var_os("INNERMOUTH_BENCH_DB") {
        let real = std::path::PathBuf::from(real);
        g.bench_function("open_real_database", |b| {
            b.iter(|| Database::open(&real).expect("open").len())
        });
    }
    g.finish();
}

criterion_group!(benches, bench_open);
criterion_main!(benches);
