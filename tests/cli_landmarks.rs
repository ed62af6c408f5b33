//! `innermouth landmarks` through the real binary.

mod common;

use std::process::Command;

use assert_cmd::prelude::*;

fn bin() -> Command {
    Command::cargo_bin("innermouth").unwrap()
}

#[test]
fn image_input_writes_the_documented_json_and_an_overlay() {
    let Some(photo) = common::shared("data/teeth/astronaut.png") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("a.json");
    let overlay = dir.path().join("a.png");
    bin()
        .args(["landmarks", "--quiet", "--out"])
        .arg(&json)
        .arg("--overlay")
        .arg(&overlay)
        .arg(&photo)
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["width"], 512);
    assert_eq!(v["height"], 512);
    assert!(v["fps"].as_f64().unwrap() > 0.0);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 1);
    assert_eq!(frames[0]["index"], 0);
    let face = &frames[0]["faces"][0];
    // dlib C++: box [179, 83, 266, 170] on this photo.
    let b: Vec<i64> = face["box"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_i64().unwrap())
        .collect();
    assert_eq!(b, [179, 83, 266, 170]);
    assert_eq!(face["landmarks"].as_array().unwrap().len(), 68);
    let img = image::open(&overlay).unwrap();
    assert_eq!((img.width(), img.height()), (512, 512));
}

#[test]
fn frames_without_a_face_are_reported_and_passed_through() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("noface.mp4");
    let st = Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-f",
            "lavfi",
            "-i",
            "testsrc=size=160x120:rate=25",
        ])
        .args(["-frames:v", "6", "-pix_fmt", "yuv420p"])
        .arg(&clip)
        .status()
        .unwrap();
    assert!(st.success());
    let json = dir.path().join("n.json");
    let overlay = dir.path().join("n.mp4");
    let out = bin()
        .args(["landmarks", "--quiet", "--out"])
        .arg(&json)
        .arg("--overlay")
        .arg(&overlay)
        .arg(&clip)
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no face in 6 of 6 frames"), "{err}");
    assert!(err.contains("0-5"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["frames_without_face"].as_array().unwrap().len(), 6);
    assert!(overlay.exists());
}

#[test]
fn model_problems_say_how_to_install_it() {
    let Some(photo) = common::shared("data/teeth/astronaut.png") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.dat");
    std::fs::write(&junk, vec![7u8; 1000]).unwrap();
    for model in [dir.path().join("missing.dat"), junk] {
        let out = bin()
            .args(["landmarks", "--quiet", "--model"])
            .arg(&model)
            .arg(&photo)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&*model.to_string_lossy()), "{err}");
        assert!(err.contains("apt-get install libdlib-data"), "{err}");
    }
    // The environment variable is honoured too.
    let out = bin()
        .env("INNERMOUTH_LANDMARK_MODEL", dir.path().join("env.dat"))
        .args(["landmarks", "--quiet"])
        .arg(&photo)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("env.dat") && err.contains("apt-get install libdlib-data"),
        "{err}"
    );
}

#[test]
fn a_missing_ffmpeg_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("clip.mp4");
    std::fs::write(&fake, b"x").unwrap();
    let out = bin()
        .env("PATH", dir.path())
        .args(["landmarks", "--quiet"])
        .arg(&fake)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("ffmpeg could not be started as ffmpeg")
            && err.contains("apt-get install ffmpeg")
            && err.contains("pip install imageio-ffmpeg"),
        "{err}"
    );
    assert_eq!(
        err.matches("os error 2").count(),
        1,
        "the cause once: {err}"
    );
}

#[test]
fn refuses_to_overwrite_its_input() {
    let Some(photo) = common::shared("data/teeth/astronaut.png") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("in.png");
    std::fs::copy(&photo, &copy).unwrap();
    let before = std::fs::read(&copy).unwrap();
    let out = bin()
        .args(["landmarks", "--quiet", "--overlay"])
        .arg(&copy)
        .arg(&copy)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("in.png") && err.contains("output path"),
        "{err}"
    );
    assert_eq!(std::fs::read(&copy).unwrap(), before);
}
