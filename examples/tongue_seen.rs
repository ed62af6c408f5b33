//! Where a video shows a tongue, as `innermouth eval` finds one
//! ([`innermouth::eval::tongue::find_tongue`]): one line per frame (frame,
//! tongue share of the opening, tongue pixels, visible or not) and, with an
//! output path, a sheet of the frames' mouth crops with what was found
//! tinted (green: visible, yellow: too little to be seen).
//!
//! For a side-by-side video give the panel to read (0 = left, 1 = right)
//! and the number of panels: the face is tracked in the first panel (the
//! input, as the evaluation tracks the frames the filter was given), since
//! on a mouth full of teeth dlib puts the inner lips at the teeth's edges.
//!
//! `cargo run --release --example tongue_seen -- VIDEO [PANEL PANELS] [SHEET.png FRAME,FRAME,...]`

use std::path::Path;

use image::{imageops, Rgb, RgbImage};
use innermouth::eval::tongue::find_tongue;
use innermouth::face::{DlibLandmarks, FaceTracker, TrackerConfig};
use innermouth::video::{self, FrameRate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let video_path = args
        .first()
        .ok_or("usage: tongue_seen VIDEO [PANEL PANELS] [SHEET FRAMES]")?;
    let panel: u32 = args.get(1).map_or(Ok(0), |s| s.parse())?;
    let panels: u32 = args.get(2).map_or(Ok(1), |s| s.parse())?;
    let sheet_path = args.get(3);
    let wanted: Vec<u64> = args
        .get(4)
        .map(|s| s.split(',').filter_map(|f| f.parse().ok()).collect())
        .unwrap_or_default();
    let mut src = video::open(Path::new(video_path), FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let mut frame = RgbImage::new(info.width, info.height);
    let w = info.width / panels.max(1);
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    let mut tiles = Vec::new();
    let mut index = 0u64;
    while src.read_frame(&mut frame)? {
        let first = imageops::crop_imm(&frame, 0, 0, w, info.height).to_image();
        let view = imageops::crop_imm(&frame, panel * w, 0, w, info.height).to_image();
        match tracker.next_frame(&first).map(|t| t.face.landmarks) {
            Some(lm) => {
                let t = find_tongue(&view, &lm);
                println!(
                    "{index} {:.3} {} {}",
                    t.fraction(),
                    t.tongue_pixels,
                    u8::from(t.visible())
                );
                if wanted.contains(&index) {
                    tiles.push((index, t.overlay(&lm)));
                }
            }
            None => println!("{index} - - -"),
        }
        index += 1;
    }
    if let Some(path) = sheet_path {
        let (tw, th) = tiles.first().map_or((1, 1), |(_, t)| t.dimensions());
        let cols = 3u32;
        let rows = (tiles.len() as u32).div_ceil(cols).max(1);
        let mut sheet = RgbImage::from_pixel(cols * tw, rows * th, Rgb([255, 255, 255]));
        for (i, (_, t)) in tiles.iter().enumerate() {
            let i = i as u32;
            imageops::replace(
                &mut sheet,
                t,
                i64::from(i % cols * tw),
                i64::from(i / cols * th),
            );
        }
        sheet.save(path)?;
        eprintln!("wrote {path} (frames {wanted:?})");
    }
    Ok(())
}
