//! Never worse than the input: a generator's output keeps the teeth it
//! shows, and footage with a colour cast keeps its lips'
//! colour and gets teeth of its own light (that a closed mouth is left as
//! it is, bit for bit, is a unit test in `pipeline::render`). Real footage (an HDTF clip pushed to a purple-blue cast with
//! ffmpeg inside the test), a teeth photo from the same clip before the
//! cast, and a lip database of another person.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use assert_cmd::prelude::*;
use innermouth::face::{DlibLandmarks, FaceTracker, Landmarks, TrackerConfig};
use innermouth::raster::{mask, RgbImage};

/// A cast seen on real footage: colder, bluer, less saturated.
const CAST: &str = "colorchannelmixer=rr=0.75:gg=0.8:bb=1.0:br=0.25,eq=saturation=0.7";

/// (cast clip of 60 frames, teeth photo before the cast, lip database of
/// another person).
fn inputs(dir: &Path) -> Option<(PathBuf, PathBuf, PathBuf)> {
    let markey = common::shared("data/talking/hdtf_wda_markey.mp4")?;
    let other = common::shared("data/talking/vr_face5_woman_glasses.mp4")?;
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let clip = dir.join("cast.mp4");
    common::ffmpeg(&[
        "-i",
        &s(&markey),
        "-t",
        "2.4",
        "-vf",
        CAST,
        "-an",
        "-c:v",
        "libx264",
        "-crf",
        "14",
        &s(&clip),
    ]);
    // Frame 90 shows both rows of his teeth.
    let photo = dir.join("photo.png");
    common::ffmpeg(&[
        "-i",
        &s(&markey),
        "-vf",
        "select=eq(n\\,90)",
        "-frames:v",
        "1",
        &s(&photo),
    ]);
    Some((clip, photo, other_lips(dir, &other)))
}

/// A lip database of another person (in `dir`): the first 4 s of `other`.
fn other_lips(dir: &Path, other: &Path) -> PathBuf {
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let lipsrc = dir.join("other.mp4");
    common::ffmpeg(&[
        "-i",
        &s(other),
        "-t",
        "4",
        "-c:v",
        "libx264",
        "-crf",
        "14",
        &s(&lipsrc),
    ]);
    let lips = dir.join("lips.imdb");
    common::lip_db(&lipsrc, "other", &lips);
    lips
}

/// `innermouth apply` of `clip` with the teeth `photo` and the lip
/// database `lips` (its output in `dir`): the input's and the output's
/// frames.
fn apply(dir: &Path, clip: &Path, photo: &Path, lips: &Path) -> (Vec<RgbImage>, Vec<RgbImage>) {
    let out = dir.join("out.mp4");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["apply", "--quiet", "--video"])
        .arg(clip)
        .arg("--teeth")
        .arg(photo)
        .arg("--lips")
        .arg(lips)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let (input, output) = (common::frames(clip), common::frames(&out));
    assert_eq!(input.len(), output.len());
    (input, output)
}

/// Mean (Cb, Cr) of `img` where `m` is set.
fn chroma(img: &RgbImage, m: &innermouth::raster::GrayImage) -> Option<(f64, f64)> {
    let (mut cb, mut cr, mut n) = (0.0, 0.0, 0.0);
    for (p, v) in img.pixels().zip(m.pixels()) {
        if v.0[0] < 128 {
            continue;
        }
        let [r, g, b] = p.0.map(f64::from);
        let y = 0.299 * r + 0.587 * g + 0.114 * b;
        cb += 0.564 * (b - y);
        cr += 0.713 * (r - y);
        n += 1.0;
    }
    (n > 0.0).then(|| (cb / n, cr / n))
}

fn r_over_b(c: [f32; 3]) -> f32 {
    c[0] / c[2].max(1.0)
}

#[test]
fn a_colour_cast_keeps_the_lips_colour_and_cools_the_teeth() {
    let Some(_) = common::shared("data/talking/hdtf_wda_markey.mp4") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let Some((clip, photo, lips)) = inputs(dir.path()) else {
        return;
    };
    let (input, output) = apply(dir.path(), &clip, &photo, &lips);
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None).unwrap(), TrackerConfig::default());
    let (mut d_lips, mut n_lips) = (0.0f64, 0usize);
    let (mut teeth_rb, mut skin_rb, mut n_open) = (0.0f32, 0.0f32, 0usize);
    for (i, o) in input.iter().zip(&output) {
        let Some(lm): Option<Landmarks> = tracker.next_frame(i).map(|t| t.face.landmarks) else {
            continue;
        };
        let (w, h) = i.dimensions();
        let outer = mask::polygon(w, h, &lm.outer_lip());
        let inner = mask::morph(&mask::polygon(w, h, &lm.inner_lip()), 2);
        let ring = innermouth::raster::GrayImage::from_fn(w, h, |x, y| {
            let on = outer.get_pixel(x, y).0[0] >= 128 && inner.get_pixel(x, y).0[0] < 128;
            image::Luma([if on { 255 } else { 0 }])
        });
        if let (Some(a), Some(b)) = (chroma(i, &ring), chroma(o, &ring)) {
            d_lips += (a.0 - b.0).abs() + (a.1 - b.1).abs();
            n_lips += 1;
        }
        let opening = innermouth::teeth::place::normalized_opening(&lm);
        if opening > 6.0 {
            // The brightest quarter of the opening: the teeth.
            let hole = mask::morph(&mask::polygon(w, h, &lm.inner_lip()), -1);
            let mut px: Vec<[f32; 3]> = o
                .pixels()
                .zip(hole.pixels())
                .filter(|(_, v)| v.0[0] >= 128)
                .map(|(p, _)| p.0.map(f32::from))
                .collect();
            if px.len() < 40 {
                continue;
            }
            px.sort_by(|a, b| (a[0] + a[1] + a[2]).total_cmp(&(b[0] + b[1] + b[2])));
            let top = &px[px.len() * 3 / 4..];
            let mean = |k: usize| top.iter().map(|p| p[k]).sum::<f32>() / top.len() as f32;
            let skin = innermouth::face::mouth::skin_around_mouth(o, &lm).unwrap();
            teeth_rb += r_over_b([mean(0), mean(1), mean(2)]);
            skin_rb += r_over_b(skin);
            n_open += 1;
        }
    }
    assert!(n_lips > 50 && n_open >= 5, "{n_lips} frames, {n_open} open");
    let d_lips = d_lips / n_lips as f64;
    let (teeth_rb, skin_rb) = (teeth_rb / n_open as f32, skin_rb / n_open as f32);
    eprintln!("lip chroma shift {d_lips:.2}, teeth R/B {teeth_rb:.3}, skin R/B {skin_rb:.3}");
    // The lips keep their colour: |dCb| + |dCr| of the lip ring's mean
    // under 3 levels (measured 1.2 here; lips turned to the lip database's
    // colour as a whole would shift it by the two people's difference, over
    // 10 levels between these two. A thin rim along the lips hardly moves
    // the mean: that one is for the contact sheet).
    assert!(d_lips < 3.0, "lip chroma shifted by {d_lips:.2}");
    // Teeth of the footage's light: in this cold face (skin R/B about
    // 0.97) the teeth are no warmer than the skin. The photo's teeth as
    // they were, warm yellow-white, measured R/B 1.28-1.62 here.
    assert!(
        teeth_rb <= skin_rb * 1.05,
        "teeth R/B {teeth_rb:.3} against the skin's {skin_rb:.3}: warm teeth in a cold face"
    );
}

/// A talking-head generator's output keeps its teeth: where its opening
/// shows teeth under the upper lip, the output's does too (SadTalker's
/// painted face, whose skull-placed teeth sit behind the lips).
#[test]
fn a_generators_teeth_are_not_taken_away() {
    let (Some(clip), Some(photo), Some(other)) = (
        common::shared("data/synthetic/sadtalker_art2_RD_Radio31.mp4"),
        common::shared("data/teeth/lacamoire_smile.jpg"),
        common::shared("data/talking/vr_face5_woman_glasses.mp4"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let lips = other_lips(dir.path(), &other);
    let (input, output) = apply(dir.path(), &clip, &photo, &lips);
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None).unwrap(), TrackerConfig::default());
    let (mut shown, mut kept) = (0usize, 0usize);
    let mut lost = Vec::new();
    for (f, (i, o)) in input.iter().zip(&output).enumerate() {
        let Some(lm): Option<Landmarks> = tracker.next_frame(i).map(|t| t.face.landmarks) else {
            continue;
        };
        let crop =
            innermouth::face::MouthCrop::new(&lm, innermouth::face::MouthGeometry::default());
        if innermouth::teeth::place::input_upper_edge(i, &crop, &lm).is_some() {
            shown += 1;
            if innermouth::teeth::place::input_upper_edge(o, &crop, &lm).is_some() {
                kept += 1;
            } else {
                lost.push(f);
            }
        }
    }
    eprintln!("frames whose teeth the output lost: {lost:?}");
    eprintln!("input teeth in {shown} frames, output teeth in {kept} of them");
    assert!(shown >= 20, "the input shows teeth in {shown} frames");
    assert!(
        kept * 10 >= shown * 8,
        "output teeth in {kept} of the input's {shown} frames"
    );
}
