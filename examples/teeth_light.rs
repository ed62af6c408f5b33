//! How real teeth are lit inside the lips, the measurement behind
//! `pipeline::render::{LIP_SHADE, LIP_SHADE_REACH, CORNER_SHADE}`: per
//! clip, over its open frames (at most 150 of the first 400), the luma of
//! the teeth the segmentation finds, by the distance into the opening
//! from its edge (px at the working scale, bands [`DEPTHS`]) and by the
//! distance from the mouth's centre toward its corners (landmarks 48 and
//! 54: under a third, under two thirds and beyond, of half the corners'
//! distance), over the frame's own best-lit teeth: those at least
//! [`REFERENCE_DEPTH`] deep in the middle third. Each slot is the median
//! over the frame's teeth pixels, then over the clip's frames, then over
//! the clips.
//!
//! Run on the real clips it gives the light real teeth have; run on the
//! filter's output of the same clips (`apply`), the light the inserted
//! teeth have. The segmentation calls only lit enamel teeth, so a shaded
//! tooth drops out of these figures rather than darkening them: with
//! `--all` every pixel of the opening (teeth, tongue and cavity) counts,
//! which shows the shade as it is seen.
//!
//! ```text
//! cargo run --release --example teeth_light -- [--all] VIDEO...
//! ```
use std::path::Path;

#[path = "common/open_mouth.rs"]
#[allow(dead_code)] // the lip polygons are inner_colour's
mod common;

use common::{open_mouth, OpenMouth};
use innermouth::face::{DlibLandmarks, FaceTracker, TrackerConfig};
use innermouth::raster::{mask, RgbImage};
use innermouth::teeth::segment::MouthClass;
use innermouth::video::{self, FrameRate};

/// Depth bands' upper bounds, px at the working scale.
const DEPTHS: [f32; 5] = [2.0, 4.0, 6.0, 9.0, f32::MAX];
/// Least depth of the teeth a frame's reference light is taken from.
const REFERENCE_DEPTH: f32 = 6.0;
/// Slots: depth band x corner third.
const SLOTS: usize = 15;

fn luma(p: [u8; 3]) -> f32 {
    0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])
}

fn median(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let all_pixels = args.iter().any(|a| a == "--all");
    let videos: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    let mut clips: Vec<Vec<Option<f32>>> = Vec::new();
    let mut depth = Vec::new();
    for &v in &videos {
        tracker.reset();
        let mut src = video::open(Path::new(v), FrameRate::new(25, 1))?;
        let info = src.info().clone();
        let mut frame = RgbImage::new(info.width, info.height);
        let mut per_frame: Vec<Vec<f32>> = vec![Vec::new(); SLOTS];
        let (mut read, mut frames) = (0, 0);
        while read < 400 && frames < 150 && src.read_frame(&mut frame)? {
            read += 1;
            let Some(lm) = tracker.next_frame(&frame).map(|t| t.face.landmarks) else {
                continue;
            };
            if innermouth::teeth::place::normalized_opening(&lm) < 4.0 {
                continue;
            }
            let OpenMouth {
                img,
                seg,
                lmc: l,
                region,
                ..
            } = open_mouth(&frame, &lm);
            let (wu, hu) = (img.width() as usize, img.height() as usize);
            mask::chamfer_distance_into(wu, hu, |k| !region[k], true, &mut depth);
            let (cl, cr) = (l.get(48), l.get(54));
            let (cx, half) = (0.5 * (cl.x + cr.x), (0.5 * (cr.x - cl.x).abs()).max(1.0));
            let mut slots: Vec<Vec<f32>> = vec![Vec::new(); SLOTS];
            let mut reference = Vec::new();
            for (i, p) in img.pixels().enumerate() {
                let teeth = seg.class[i] == MouthClass::Teeth;
                if !region[i] || !(teeth || all_pixels) {
                    continue;
                }
                let d = depth[i] as f32 / 3.0;
                let u = ((i % wu) as f32 - cx).abs() / half;
                let third = ((u * 3.0) as usize).min(2);
                let band = DEPTHS.iter().position(|&b| d < b).unwrap_or(4);
                let y = luma(p.0);
                if teeth && d >= REFERENCE_DEPTH && third == 0 {
                    reference.push(y);
                }
                slots[3 * band + third].push(y);
            }
            if reference.len() < 20 {
                continue;
            }
            let r = median(&mut reference).unwrap_or(1.0).max(1.0);
            frames += 1;
            for (acc, s) in per_frame.iter_mut().zip(&mut slots) {
                if s.len() >= 3 {
                    acc.push(median(s).unwrap_or(0.0) / r);
                }
            }
        }
        let clip: Vec<Option<f32>> = per_frame.iter_mut().map(|s| median(s)).collect();
        println!(
            "{:26} frames {frames:3} | {}",
            Path::new(v)
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy(),
            table(&clip)
        );
        clips.push(clip);
    }
    let all: Vec<Option<f32>> = (0..SLOTS)
        .map(|k| median(&mut clips.iter().filter_map(|c| c[k]).collect::<Vec<_>>()))
        .collect();
    println!("{:26} {:10} | {}", "median over clips", "", table(&all));
    Ok(())
}

/// The slots as `depth band: middle / side / corner`.
fn table(s: &[Option<f32>]) -> String {
    let f = |v: Option<f32>| v.map_or("  - ".into(), |v| format!("{v:.2}"));
    (0..DEPTHS.len())
        .map(|b| format!("{}/{}/{}", f(s[3 * b]), f(s[3 * b + 1]), f(s[3 * b + 2])))
        .collect::<Vec<_>>()
        .join(" | ")
}
