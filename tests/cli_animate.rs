//! `innermouth animate`: the built-in speech-animation generator.

mod common;

use std::process::Command;

use assert_cmd::prelude::*;
use innermouth::eval::inner_mouth_mask;
use innermouth::face::DlibLandmarks;
use innermouth::raster::mask;
use innermouth::raster::RgbImage;
use innermouth::video::{self, FrameRate};

/// The paper's sentence's timing file shipped with the crate.
const TIMING: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/examples/timing/i_take_a_yellow_book_and.txt"
);

#[test]
fn animates_the_papers_sentence_with_a_dark_moving_mouth() {
    let Some(photo) = common::shared("data/teeth/fgnet_franck_04117.jpg") else {
        return;
    };
    let timing = TIMING;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("anim.mp4");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["animate", "--quiet", "--photo"])
        .arg(&photo)
        .args(["--timing", timing, "--out"])
        .arg(&out)
        .assert()
        .success();
    let mut src = video::open(&out, FrameRate::new(30, 1)).unwrap();
    assert_eq!(src.info().rate, FrameRate::new(30, 1));
    let mut dlib = DlibLandmarks::new(None).unwrap();
    let mut frame = RgbImage::new(1, 1);
    let mut openings = Vec::new();
    let mut n = 0;
    while src.read_frame(&mut frame).unwrap() {
        if n % 6 == 3 {
            let f = dlib.faces(&frame)[0];
            // The inside of the mouth is dark: the poor animation's cavity.
            let m = inner_mouth_mask(frame.width(), frame.height(), &f.landmarks, -1);
            if f.landmarks.inner_opening() > 8.0 && mask::count(&m) > 30 {
                let lum: f64 = frame
                    .pixels()
                    .zip(m.pixels())
                    .filter(|(_, v)| v.0[0] >= 128)
                    .map(|(p, _)| p.0.iter().map(|&c| c as f64).sum::<f64>() / 3.0)
                    .sum::<f64>()
                    / mask::count(&m) as f64;
                assert!(lum < 90.0, "frame {n}: inner mouth luminance {lum}");
            }
            openings.push(f.landmarks.inner_opening());
        }
        n += 1;
    }
    assert_eq!(n, 81);
    let (lo, hi) = openings
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &o| (a.min(o), b.max(o)));
    assert!(
        hi - lo > 10.0,
        "the mouth opens and closes: openings {openings:?}"
    );
}

/// The widest inner-lip opening of an animation, px.
fn widest_opening(path: &std::path::Path) -> f32 {
    let mut src = video::open(path, FrameRate::new(30, 1)).unwrap();
    let mut dlib = DlibLandmarks::new(None).unwrap();
    let mut frame = RgbImage::new(1, 1);
    let mut widest: f32 = 0.0;
    let mut n = 0;
    while src.read_frame(&mut frame).unwrap() {
        if n % 3 == 0 {
            if let Some(f) = dlib.faces(&frame).first() {
                widest = widest.max(f.landmarks.inner_opening());
            }
        }
        n += 1;
    }
    widest
}

#[test]
fn articulation_scales_the_openings_and_is_checked() {
    let Some(photo) = common::shared("data/teeth/fgnet_franck_04117.jpg") else {
        return;
    };
    let timing = TIMING;
    let dir = tempfile::tempdir().unwrap();
    let run = |a: &str, out: &std::path::Path| {
        let mut c = Command::cargo_bin("innermouth").unwrap();
        c.args(["animate", "--quiet", "--photo"])
            .arg(&photo)
            .args(["--timing", timing, "--articulation", a, "--out"])
            .arg(out);
        c
    };
    let (median, clear) = (dir.path().join("m.mp4"), dir.path().join("c.mp4"));
    run("1", &median).assert().success();
    run("1.6", &clear).assert().success();
    let (m, c) = (widest_opening(&median), widest_opening(&clear));
    assert!(c > 1.3 * m, "1.6x articulation opens {c} px against {m} px");
    let out = run("0", &dir.path().join("z.mp4")).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("articulation"));
}

#[test]
fn a_closed_mouth_from_a_laughing_photo_leaves_the_chin_as_it_is() {
    // The franck photo laughs with a 31 px opening. The closed frames of
    // its animation must not fold the skin below the lips: warped as a
    // photo whose red channel is its row, the rows the warp reads down the
    // middle of the chin only go down.
    use innermouth::animate::{Animator, Viseme};
    let Some(photo) = common::shared("data/teeth/fgnet_franck_04117.jpg") else {
        return;
    };
    let img = innermouth::raster::read_rgb(&photo).unwrap();
    let lm = DlibLandmarks::new(None).unwrap().faces(&img)[0].landmarks;
    let gradient = RgbImage::from_fn(img.width(), img.height(), |_, y| {
        image::Rgb([(y / 3) as u8, 90, 90])
    });
    for v in [
        Viseme::CLOSED,
        innermouth::animate::viseme_for("F").unwrap(),
    ] {
        let anim = Animator::new(gradient.clone(), lm);
        let mut out = RgbImage::new(1, 1);
        let target = anim.render_into(v, &mut out);
        let x = target.get(57).x.round() as u32;
        let (from, to) = (
            target.get(57).y.ceil() as u32 + 2,
            target.get(8).y as u32 - 2,
        );
        let rows: Vec<i32> = (from..to)
            .map(|y| i32::from(out.get_pixel(x, y).0[0]))
            .collect();
        assert!(rows.len() > 20, "{from}..{to}");
        let mut highest = rows[0];
        for &r in &rows {
            assert!(r >= highest - 1, "{v:?}: the chin folds: {rows:?}");
            highest = highest.max(r);
        }
    }
}
