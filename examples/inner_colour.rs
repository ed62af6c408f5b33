//! The colour of real inner mouths against their lips, the measurement
//! behind `pipeline::render::CAVITY_PROFILE`: per clip, over its open
//! frames (at most 150), the inside's colour where it shows no teeth
//! (what the teeth segmentation calls tongue or cavity within the inner
//! lip) over the lips' mean colour, per sRGB channel, in six bands from
//! the top of each column of the opening to its bottom (or, with
//! `--depth`, by the distance into the opening, px at the working scale),
//! and the teeth's; then the median over the clips. With `--corners` each
//! of the six bands is split in three by the distance from the mouth's
//! centre toward its corners (landmarks 48 and 54): `|x - centre|` under a
//! third, under two thirds and beyond, of half the corners' distance
//! (`docs/measurements.md`, "Cavity toward the corners").
//!
//! `--opening=LO,HI` takes the frames whose normalised opening
//! (`teeth::place::normalized_opening`) lies in `[LO, HI)` instead of
//! those from 4 on.
//!
//! ```text
//! cargo run --release --example inner_colour -- [--depth | --corners] [--opening=LO,HI] VIDEO...
//! ```
use std::path::Path;

#[path = "common/open_mouth.rs"]
mod common;

use common::{inside_class, open_mouth, OpenMouth};
use innermouth::face::{DlibLandmarks, FaceTracker, TrackerConfig};
use innermouth::raster::{mask, RgbImage};
use innermouth::teeth::segment::MouthClass;
use innermouth::video::{self, FrameRate};

/// Depth bands' upper bounds, px (with `--depth`).
const DEPTHS: [f32; 6] = [2.0, 4.0, 6.0, 9.0, 12.0, f32::MAX];
/// Most slots: 6 x 3 bands of the inside (`--corners`), then the teeth
/// (by the same three bands toward the corners with `--corners`).
const SLOTS: usize = 21;
/// The teeth's first slot.
const TEETH: usize = 18;

fn luma(c: [f64; 3]) -> f64 {
    0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]
}

fn add(sum: &mut [f64; 4], p: [u8; 3]) {
    for (s, v) in sum.iter_mut().zip(p) {
        *s += f64::from(v);
    }
    sum[3] += 1.0;
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let by_depth = args.iter().any(|a| a == "--depth");
    let by_corner = args.iter().any(|a| a == "--corners");
    // `--opening=LO,HI`: the frames whose normalised opening is in
    // [LO, HI) (default: from 4 on, the open frames).
    let (open_lo, open_hi) = args
        .iter()
        .find_map(|a| a.strip_prefix("--opening="))
        .and_then(|v| v.split_once(','))
        .and_then(|(a, b)| Some((a.parse::<f32>().ok()?, b.parse::<f32>().ok()?)))
        .unwrap_or((4.0, f32::INFINITY));
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None)?, TrackerConfig::default());
    // Per clip and slot: the sum over frames of the frame's ratio, and the
    // frames counted.
    let mut clips: Vec<[[f64; 4]; SLOTS]> = Vec::new();
    let mut depth = Vec::new();
    for v in args.iter().filter(|a| !a.starts_with("--")) {
        tracker.reset();
        let mut src = video::open(Path::new(v), FrameRate::new(25, 1))?;
        let info = src.info().clone();
        let mut frame = RgbImage::new(info.width, info.height);
        let mut acc = [[0f64; 4]; SLOTS];
        let mut lumas: [Vec<f64>; SLOTS] = Default::default();
        let (mut read, mut frames) = (0, 0);
        while read < 400 && frames < 150 && src.read_frame(&mut frame)? {
            read += 1;
            let Some(lm) = tracker.next_frame(&frame).map(|t| t.face.landmarks) else {
                continue;
            };
            let opening = innermouth::teeth::place::normalized_opening(&lm);
            if !(open_lo..open_hi).contains(&opening) {
                continue;
            }
            let OpenMouth {
                img,
                seg,
                lmc: l,
                outer,
                inner,
                region,
            } = open_mouth(&frame, &lm);
            let (wu, hu) = (img.width() as usize, img.height() as usize);
            let mut lips = [0f64; 4];
            for (i, p) in img.pixels().enumerate() {
                if outer.as_raw()[i] >= 128
                    && inner.as_raw()[i] < 128
                    && !inside_class(seg.class[i])
                {
                    add(&mut lips, p.0);
                }
            }
            if lips[3] < 50.0 {
                continue;
            }
            let lips: [f64; 3] = std::array::from_fn(|k| lips[k] / lips[3]);
            mask::chamfer_distance_into(wu, hu, |k| !region[k], true, &mut depth);
            let mut span = vec![(usize::MAX, 0usize); wu];
            for (i, _) in region.iter().enumerate().filter(|(_, r)| **r) {
                let s = &mut span[i % wu];
                *s = (s.0.min(i / wu), s.1.max(i / wu));
            }
            let (cl, cr) = (l.get(48), l.get(54));
            let (cx, half) = (0.5 * (cl.x + cr.x), (0.5 * (cr.x - cl.x).abs()).max(1.0));
            let mut sums = [[0f64; 4]; SLOTS];
            for (i, p) in img.pixels().enumerate() {
                if !region[i] {
                    continue;
                }
                let slot = match seg.class[i] {
                    MouthClass::Teeth if by_corner => {
                        let u = ((i % wu) as f32 - cx).abs() / half;
                        TEETH + ((u * 3.0) as usize).min(2)
                    }
                    MouthClass::Teeth => TEETH,
                    MouthClass::Tongue | MouthClass::Cavity if by_depth => {
                        let d = depth[i] as f32 / 3.0;
                        DEPTHS.iter().position(|&b| d < b).unwrap_or(5)
                    }
                    MouthClass::Tongue | MouthClass::Cavity => {
                        let (top, bottom) = span[i % wu];
                        let t = if bottom > top {
                            (i / wu - top) as f32 / (bottom - top) as f32
                        } else {
                            0.5
                        };
                        let band = ((t * 6.0) as usize).min(5);
                        if by_corner {
                            let u = ((i % wu) as f32 - cx).abs() / half;
                            3 * band + ((u * 3.0) as usize).min(2)
                        } else {
                            band
                        }
                    }
                    _ => continue,
                };
                add(&mut sums[slot], p.0);
                let c = p.0.map(f64::from);
                lumas[slot].push(luma(c) / luma(lips));
            }
            frames += 1;
            for (a, s) in acc.iter_mut().zip(&sums) {
                if s[3] >= 3.0 {
                    for k in 0..3 {
                        a[k] += s[k] / s[3] / lips[k];
                    }
                    a[3] += 1.0;
                }
            }
        }
        let name = |b: usize| {
            if b >= TEETH {
                format!("teeth {}", b - TEETH)
            } else {
                format!("band {b}")
            }
        };
        print!(
            "{:24} frames {frames:3}",
            Path::new(v)
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
        );
        for (b, a) in acc.iter().enumerate().filter(|(_, a)| a[3] > 0.0) {
            let m: [f64; 3] = std::array::from_fn(|k| a[k] / a[3]);
            print!(" | {} {:.2} {:.2} {:.2}", name(b), m[0], m[1], m[2]);
        }
        println!();
        print!("{:24} luma over lips, quartiles:", "");
        for (b, l) in lumas.iter_mut().enumerate().filter(|(_, l)| !l.is_empty()) {
            l.sort_by(f64::total_cmp);
            let q = |f: f64| l[((l.len() - 1) as f64 * f) as usize];
            print!(" {} {:.2}/{:.2}/{:.2}", name(b), q(0.25), q(0.5), q(0.75));
        }
        println!();
        clips.push(acc);
    }
    print!("median over {} clips:", clips.len());
    // Only the slots this mode fills (without --corners, the six bands
    // and the teeth).
    for b in (0..SLOTS).filter(|&b| clips.iter().any(|a| a[b][3] > 0.0)) {
        let m: [f64; 3] = std::array::from_fn(|k| {
            let mut v: Vec<f64> = clips
                .iter()
                .filter(|a| a[b][3] > 0.0)
                .map(|a| a[b][k] / a[b][3])
                .collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        });
        print!(" [{:.2}, {:.2}, {:.2}]", m[0], m[1], m[2]);
    }
    println!();
    Ok(())
}
