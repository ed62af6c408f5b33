//! `innermouth apply` through the binary: the paper's setting on a short
//! generated animation (teeth from a photo, the built-in tongue, lips from
//! a small real database), its outputs, `--debug`, Ctrl-C and bad input.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::prelude::*;
use innermouth::eval::inner_mouth_mask;
use innermouth::face::DlibLandmarks;
use innermouth::raster::RgbImage;
use innermouth::video::{self, FrameRate};

const TIMING: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/examples/timing/i_take_a_yellow_book_and.txt"
);

/// The poor animation of the paper's sentence (81 frames at 30 fps) and a
/// lip database from 4 s of real video of the same man.
fn inputs(dir: &Path) -> Option<(PathBuf, PathBuf, PathBuf)> {
    let photo = common::shared("data/teeth/fgnet_franck_04117.jpg")?;
    let franck = common::shared("data/talking/fgnet_franck.mp4")?;
    let anim = dir.join("anim.mp4");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["animate", "--quiet", "--photo"])
        .arg(&photo)
        .args(["--timing", TIMING, "--out"])
        .arg(&anim)
        .assert()
        .success();
    let clip = dir.join("lipsource.mp4");
    let st = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-ss", "30", "-i"])
        .arg(&franck)
        .args(["-t", "4", "-c:v", "libx264", "-crf", "16"])
        .arg(&clip)
        .status()
        .unwrap();
    assert!(st.success());
    let lips = dir.join("lips.imdb");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args([
            "db", "lip", "build", "--quiet", "--person", "franck", "--out",
        ])
        .arg(&lips)
        .arg(&clip)
        .assert()
        .success();
    Some((photo, anim, lips))
}

fn apply_cmd(photo: &Path, anim: &Path, lips: &Path, out: &Path) -> Command {
    let mut c = Command::cargo_bin("innermouth").unwrap();
    c.args(["apply", "--quiet", "--video"])
        .arg(anim)
        .arg("--teeth")
        .arg(photo)
        .args(["--timing", TIMING, "--lips"])
        .arg(lips)
        .arg("--out")
        .arg(out);
    c
}

/// Mean luminance inside the inner-lip polygon of frames whose mouth is
/// open, for the left (input) and right (output) halves of a side-by-side.
fn inner_mouth_luminance(side: &Path) -> (usize, f64, f64) {
    let mut src = video::open(side, FrameRate::new(30, 1)).unwrap();
    let mut dlib = DlibLandmarks::new(None).unwrap();
    let mut frame = RgbImage::new(1, 1);
    let (mut n, mut open, mut lin, mut lout) = (0, 0, 0.0, 0.0);
    while src.read_frame(&mut frame).unwrap() {
        let w = frame.width() / 2;
        let left = image::imageops::crop_imm(&frame, 0, 0, w, frame.height()).to_image();
        let right = image::imageops::crop_imm(&frame, w, 0, w, frame.height()).to_image();
        if n % 4 == 0 {
            if let Some(f) = dlib.faces(&left).first() {
                if f.landmarks.inner_opening() > 10.0 {
                    let m = inner_mouth_mask(w, frame.height(), &f.landmarks, -2);
                    let mean = |img: &RgbImage| {
                        let (mut s, mut c) = (0.0f64, 0.0f64);
                        for (p, v) in img.pixels().zip(m.pixels()) {
                            if v.0[0] >= 128 {
                                s += p.0.iter().map(|&c| c as f64).sum::<f64>() / 3.0;
                                c += 1.0;
                            }
                        }
                        s / c.max(1.0)
                    };
                    lin += mean(&left);
                    lout += mean(&right);
                    open += 1;
                }
            }
        }
        n += 1;
    }
    (n, lin / open.max(1) as f64, lout / open.max(1) as f64)
}

#[test]
fn fills_the_papers_animation_and_writes_debug_layers() {
    let dir = tempfile::tempdir().unwrap();
    let Some((photo, anim, lips)) = inputs(dir.path()) else {
        return;
    };
    let out = dir.path().join("side.mp4");
    let debug = dir.path().join("debug");
    apply_cmd(&photo, &anim, &lips, &out)
        .arg("--side-by-side")
        .arg("--debug")
        .arg(&debug)
        .assert()
        .success();
    let info = video::ffmpeg::probe(&out).unwrap();
    let input = video::ffmpeg::probe(&anim).unwrap();
    assert_eq!(info.width, 2 * input.width);
    assert_eq!(info.rate, input.rate);
    let (frames, lum_in, lum_out) = inner_mouth_luminance(&out);
    assert_eq!(frames, 81);
    // The dark empty mouth gets teeth and a tongue: it becomes much brighter.
    assert!(
        lum_out > lum_in + 25.0,
        "inner mouth luminance: input {lum_in:.1}, output {lum_out:.1}"
    );
    let pngs = std::fs::read_dir(&debug).unwrap().count();
    assert_eq!(pngs, 2 * 81, "two debug PNGs per frame");
    let strip = image::open(debug.join("000040_layers.png")).unwrap();
    assert_eq!(strip.height(), 201);
    // Nothing but the outputs is left in the folder (no temporary files).
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "anim.mp4",
            "debug",
            "lips.imdb",
            "lipsource.mp4",
            "side.mp4"
        ]
    );
}

#[test]
fn ctrl_c_stops_and_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let Some((photo, anim, lips)) = inputs(dir.path()) else {
        return;
    };
    let out = dir.path().join("out.mp4");
    let debug = dir.path().join("debug");
    let names = || -> std::collections::BTreeSet<String> {
        std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    };
    let before = names();
    let child = apply_cmd(&photo, &anim, &lips, &out)
        .arg("--debug")
        .arg(&debug)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until frames are being rendered, then interrupt.
    let t0 = Instant::now();
    while std::fs::read_dir(&debug).map_or(0, |d| d.count()) < 4 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no frame rendered");
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let res = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(130), "stderr: {err}");
    assert!(err.contains("cancelled"), "stderr: {err}");
    // Whatever the job wrote beside its inputs (the output's temporary
    // `.out.innermouth-PID-N.mp4` included), apart from the debug folder.
    let left: Vec<String> = names()
        .difference(&before)
        .filter(|n| *n != "debug")
        .cloned()
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_teeth_photo_without_a_face_is_named_in_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let Some(anim_photo) = common::shared("data/teeth/fgnet_franck_04117.jpg") else {
        return;
    };
    let blank = dir.path().join("wall.png");
    RgbImage::from_pixel(320, 240, image::Rgb([120, 130, 140]))
        .save(&blank)
        .unwrap();
    let anim = dir.path().join("anim.mp4");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["animate", "--quiet", "--photo"])
        .arg(&anim_photo)
        .args(["--timing", TIMING, "--out"])
        .arg(&anim)
        .assert()
        .success();
    let out = dir.path().join("out.mp4");
    let res = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["apply", "--quiet", "--video"])
        .arg(&anim)
        .arg("--teeth")
        .arg(&blank)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!res.status.success());
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(err.contains("wall.png"), "stderr: {err}");
    assert!(!out.exists());
}
