//! Dumps, per frame of real talking videos, what a teeth-placement model can
//! be fitted to: the landmarks tracked on the real frame and on the frame
//! with its inner mouth emptied (what the filter sees in `innermouth eval`),
//! and the teeth edges the segmentation measures on the real frame, all in
//! frame pixels. One JSON line per frame on standard output.
//!
//! ```text
//! cargo run --release --example teeth_edges_dump -- VIDEO... > edges.jsonl
//! ```

use std::path::Path;

use innermouth::eval::empty_inner_mouth;
use innermouth::face::{DlibLandmarks, FaceTracker, Landmarks, MouthGeometry, TrackerConfig};
use innermouth::raster::{Point, RgbImage};
use innermouth::teeth::accuracy::segment_frame;
use innermouth::video::{self, FrameRate};

fn points(l: &Landmarks) -> Vec<[f32; 2]> {
    l.0.iter().map(|p| [p.x, p.y]).collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut real_t = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    let mut empty_t = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    for v in std::env::args().skip(1) {
        let mut src = video::open(Path::new(&v), FrameRate::new(25, 1))?;
        let info = src.info().clone();
        let mut frame = RgbImage::new(info.width, info.height);
        let mut index = 0u64;
        let clip = Path::new(&v)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        while src.read_frame(&mut frame)? {
            let Some(lm) = real_t.next_frame(&frame).map(|t| t.face.landmarks) else {
                index += 1;
                continue;
            };
            let mut e = frame.clone();
            empty_inner_mouth(&mut e, &lm);
            let le = empty_t.next_frame(&e).map(|t| t.face.landmarks);
            let (crop, seg) = segment_frame(&frame, &lm, MouthGeometry::default());
            let back = crop.to_crop.inverse();
            let edge = |p: Option<Point>| p.map(|p| back.apply(p)).map(|p| [p.x, p.y]);
            let line = serde_json::json!({
                "clip": clip,
                "frame": index,
                "real": points(&lm),
                "emptied": le.as_ref().map(points),
                "upper": edge(seg.upper_edge),
                "lower": edge(seg.lower_edge),
            });
            println!("{line}");
            index += 1;
        }
    }
    Ok(())
}
