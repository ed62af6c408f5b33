//! How a tongue inside the mouth looks on video against its lips: the
//! measurement behind `pipeline::render::TONGUE_OF_LIPS`.
//!
//! Per clip, over the frames where the evaluation's tongue finder
//! ([`innermouth::eval::tongue::find_tongue`]) sees a tongue: the mean sRGB
//! colour of the tongue pixels over the mean of the lip band (inside the
//! outer lip, outside the inner lip grown by 3 px), per channel, and its
//! luma ratio; the median over the frames, then over the clips.
//!
//! ```text
//! cargo run --release --example tongue_in_video -- VIDEO...
//! ```
use std::path::Path;

use innermouth::eval::tongue::find_tongue;
use innermouth::face::{DlibLandmarks, FaceTracker, MouthCrop, MouthGeometry, TrackerConfig};
use innermouth::raster::{mask, RgbImage};
use innermouth::video::{self, FrameRate};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    let mut per_clip: Vec<[f64; 3]> = Vec::new();
    for v in &args {
        tracker.reset();
        let mut src = video::open(Path::new(v), FrameRate::new(25, 1))?;
        let info = src.info().clone();
        let mut frame = RgbImage::new(info.width, info.height);
        let mut ratios: [Vec<f64>; 3] = Default::default();
        let mut read = 0;
        while read < 1500 && src.read_frame(&mut frame)? {
            read += 1;
            let Some(lm) = tracker.next_frame(&frame).map(|t| t.face.landmarks) else {
                continue;
            };
            let found = find_tongue(&frame, &lm);
            if !found.visible() {
                continue;
            }
            let crop = MouthCrop::new(&lm, MouthGeometry::default());
            let l = crop.landmarks_in_crop(&lm);
            let (w, h) = found.crop.dimensions();
            let outer = mask::polygon(w, h, &l.outer_lip());
            let inner = mask::morph(&mask::polygon(w, h, &l.inner_lip()), 3);
            let (mut t, mut lips) = ([0f64; 4], [0f64; 4]);
            for (i, p) in found.crop.pixels().enumerate() {
                let acc = if found.mask.as_raw()[i] >= 128 {
                    &mut t
                } else if outer.as_raw()[i] >= 128 && inner.as_raw()[i] < 128 {
                    &mut lips
                } else {
                    continue;
                };
                for (a, &v) in acc.iter_mut().zip(&p.0) {
                    *a += f64::from(v);
                }
                acc[3] += 1.0;
            }
            if t[3] < 1.0 || lips[3] < 1.0 {
                continue;
            }
            for (k, r) in ratios.iter_mut().enumerate() {
                r.push((t[k] / t[3]) / (lips[k] / lips[3]).max(1.0));
            }
        }
        let m = [
            median(&mut ratios[0]),
            median(&mut ratios[1]),
            median(&mut ratios[2]),
        ];
        let luma = 0.299 * m[0] + 0.587 * m[1] + 0.114 * m[2];
        println!(
            "{v}: {} frames with a tongue; tongue over lips R {:.3} G {:.3} B {:.3} (luma about {luma:.3})",
            ratios[0].len(),
            m[0],
            m[1],
            m[2]
        );
        if !ratios[0].is_empty() {
            per_clip.push(m);
        }
    }
    let mut med = [0f64; 3];
    for (k, m) in med.iter_mut().enumerate() {
        let mut v: Vec<f64> = per_clip.iter().map(|c| c[k]).collect();
        *m = median(&mut v);
    }
    println!(
        "median over {} clips: R {:.3} G {:.3} B {:.3}",
        per_clip.len(),
        med[0],
        med[1],
        med[2]
    );
    Ok(())
}
