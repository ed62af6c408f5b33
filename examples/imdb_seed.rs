//! Writes a small `.imdb` database with one entry of every layer kind, with
//! and without sources, groups, openings and landmarks: the seed of the
//! `.imdb` fuzz target (`scripts/fuzz.sh`).
//!
//! `cargo run --example imdb_seed -- OUT.imdb`

use innermouth::db::{DbWriter, Entry, LayerKind, SourceFrame};
use innermouth::raster::Point;

fn main() -> innermouth::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "seed.imdb".into());
    let mut w = DbWriter::create(&out, "fuzz seed")?;
    for (i, kind) in LayerKind::ALL.into_iter().enumerate() {
        let mut e = Entry::new(kind, format!("person{}", i % 2));
        e.width = 3 + i as u32;
        e.height = 2;
        if i % 2 == 0 {
            e.source = Some(SourceFrame {
                video: "clip.mp4".into(),
                frame: i as u32,
            });
            e.group = Some("D,A(te),B(ta)".into());
            e.group_index = Some(i as u32);
        } else {
            e.opening_px = Some(1.5);
            e.landmarks = vec![Point::new(1.5, 2.25)];
        }
        let n = (e.width * e.height) as usize * kind.channels();
        let px: Vec<u8> = (0..n).map(|k| (k * 37 + i) as u8).collect();
        w.push(e, &px)?;
    }
    let s = w.finish()?;
    println!("wrote {out} ({} entries, {} bytes)", s.entries, s.file_len);
    Ok(())
}
