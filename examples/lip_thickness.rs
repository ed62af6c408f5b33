//! Lip thickness on real frames and on the evaluation's emptied frames,
//! the measurement behind `pipeline::lip_floor`: per clip, the lips of its
//! closed and open frames (working scale, px), the same tracked on the
//! emptied frames, and how many open frames have thinner lips than the
//! clip's widest opening (the frame a teeth photo stands in for).
//!
//! ```text
//! cargo run --release --example lip_thickness -- VIDEO...
//! ```
use std::path::Path;

use innermouth::eval::protocol::{emptied_region, segment_inner_mouth};
use innermouth::eval::EMPTY_COLOUR;
use innermouth::face::mouth::WORKING_INTER_EYE;
use innermouth::face::{DlibLandmarks, FaceTracker, Landmarks, TrackerConfig};
use innermouth::raster::RgbImage;
use innermouth::video::{self, FrameRate};

fn th(l: &Landmarks) -> [f32; 3] {
    let s = WORKING_INTER_EYE / l.inter_eye_distance();
    let y = |i: usize| l.get(i).y * s;
    // upper (51 -> 62), lower (66 -> 57), opening (62 -> 66)
    [y(62) - y(51), y(57) - y(66), y(66) - y(62)]
}

fn med(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut real_t = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    let mut empty_t = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    for v in std::env::args().skip(1) {
        real_t.reset();
        empty_t.reset();
        let mut src = video::open(Path::new(&v), FrameRate::new(25, 1))?;
        let info = src.info().clone();
        let mut frame = RgbImage::new(info.width, info.height);
        let mut rows = Vec::new();
        let mut n = 0;
        while n < 120 && src.read_frame(&mut frame)? {
            n += 1;
            let Some(lm) = real_t.next_frame(&frame).map(|t| t.face.landmarks) else {
                continue;
            };
            let seg = segment_inner_mouth(&frame, &lm);
            let hole = emptied_region(&frame, &lm, &seg);
            let mut e = frame.clone();
            for (x, y, p) in hole.enumerate_pixels() {
                if p.0[0] >= 128 {
                    e.put_pixel(x, y, EMPTY_COLOUR);
                }
            }
            let Some(le) = empty_t.next_frame(&e).map(|t| t.face.landmarks) else {
                continue;
            };
            rows.push((th(&lm), th(&le)));
        }
        let min_open = rows.iter().map(|r| r.0[2]).fold(f32::MAX, f32::min);
        let closed: Vec<_> = rows.iter().filter(|r| r.0[2] <= min_open + 1.0).collect();
        let cu = med(closed.iter().map(|r| r.0[0]).collect());
        let cl = med(closed.iter().map(|r| r.0[1]).collect());
        let ecu = med(closed.iter().map(|r| r.1[0]).collect());
        let ecl = med(closed.iter().map(|r| r.1[1]).collect());
        let open: Vec<_> = rows.iter().filter(|r| r.0[2] > 6.0).collect();
        let f = |k: usize, w: usize| {
            med(open
                .iter()
                .map(|r| if w == 0 { r.0[k] } else { r.1[k] })
                .collect())
        };
        let lo = |k: usize, w: usize| {
            let mut v: Vec<f32> = open
                .iter()
                .map(|r| if w == 0 { r.0[k] } else { r.1[k] })
                .collect();
            v.sort_by(f32::total_cmp);
            v.get(v.len() / 10).copied().unwrap_or(f32::NAN)
        };
        let widest = rows
            .iter()
            .max_by(|a, b| a.0[2].total_cmp(&b.0[2]))
            .unwrap();
        let share = |k: usize, f: f32| {
            open.iter().filter(|r| r.0[k] < f * widest.0[k]).count() as f32
                / open.len().max(1) as f32
        };
        println!("  widest: up {:5.1} lo {:5.1}; open frames thinner than it: up {:.2} lo {:.2}; than 0.8 of it: up {:.2} lo {:.2}",
            widest.0[0], widest.0[1], share(0, 1.0), share(1, 1.0), share(0, 0.8), share(1, 0.8));
        println!(
            "{:28} closed n={:3} up {:5.1} (e {:5.1}) lo {:5.1} (e {:5.1}) | open n={:3} real up {:5.1} p10 {:5.1} lo {:5.1} p10 {:5.1} open {:5.1} | emptied up {:5.1} lo {:5.1} open {:5.1}",
            Path::new(&v).file_stem().unwrap().to_string_lossy(),
            closed.len(), cu, ecu, cl, ecl, open.len(),
            f(0, 0), lo(0, 0), f(1, 0), lo(1, 0), f(2, 0), f(0, 1), f(1, 1), f(2, 1)
        );
    }
    Ok(())
}
