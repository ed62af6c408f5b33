//! Computes the exact matches (eq. 3) of sampled held-out frames once and
//! writes them to a text file, so that approximate searches can be compared
//! with exact brute force without re-running it (minutes per frame at the
//! paper's scale).
//!
//! ```text
//! cargo run --release --example synth_exact_cache -- DB_DIR TEST_DIR OUT.txt [frames=3] [radius=8] [search=brute|index]
//! ```
//!
//! Frames are sampled like `synth_eval` (every len/frames-th, sorted by
//! name). Each line: `frame_index patch image dx dy ssd`. `search=index`
//! uses the content index without limits (exact, ties included, as the
//! oracle tests check) and takes seconds per frame instead of minutes.

use std::io::Write;
use std::sync::Arc;
use std::time::Instant;

use innermouth::raster::{read_rgb, RgbImage};
use innermouth::synthesis::{
    IndexParams, LipCrops, Resynthesizer, Seam, SearchMode, SynthesisParams,
};

fn main() -> innermouth::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kv: std::collections::HashMap<&str, &str> =
        args[3..].iter().filter_map(|a| a.split_once('=')).collect();
    let frames_n: usize = kv.get("frames").map_or(3, |v| v.parse().unwrap());
    let radius: usize = kv.get("radius").map_or(8, |v| v.parse().unwrap());
    let db = Arc::new(LipCrops::from_dir(&args[0])?);
    let mut paths: Vec<_> = std::fs::read_dir(&args[1])
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    paths.sort();
    let step = (paths.len() / frames_n).max(1);
    let mut r = Resynthesizer::new(
        db,
        SynthesisParams {
            radius,
            search: match kv.get("search").copied() {
                Some("index") => SearchMode::Indexed(IndexParams {
                    max_leaves: 0,
                    max_exact: 0,
                    iterations: 0,
                }),
                _ => SearchMode::Exact,
            },
            seam: Seam::Average,
            temporal: None,
        },
    )?;
    let mut text = String::new();
    let mut out = RgbImage::new(1, 1);
    for fi in (0..paths.len()).step_by(step).take(frames_n) {
        let t = Instant::now();
        let s = r.resynthesize_into(&read_rgb(&paths[fi])?, None, &mut out)?;
        eprintln!(
            "frame {fi}: mean SSD {:.1} in {:.1} s",
            s.mean_ssd,
            t.elapsed().as_secs_f64()
        );
        for (p, m) in r.matches().iter().enumerate() {
            text += &format!("{fi} {p} {} {} {} {}\n", m.image, m.dx, m.dy, m.ssd);
        }
    }
    std::fs::File::create(&args[2])
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .map_err(|e| innermouth::Error::io("writing", std::path::Path::new(&args[2]), e))?;
    Ok(())
}
