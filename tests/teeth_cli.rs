//! `innermouth teeth build | sheet | place` through the real binary.

mod common;

use assert_cmd::Command;

#[test]
fn build_sheet_and_place_through_the_binary() {
    let (Some(photo), Some(video)) = (
        common::shared("data/teeth/astronaut.png"),
        common::shared("data/talking/sty_noem.mp4"),
    ) else {
        return;
    };
    if common::landmarks().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.imdb");
    let out = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["teeth", "build"])
        .arg(&photo)
        .arg("--reference")
        .arg(&video)
        .arg("--out")
        .arg(&db)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("51 images"), "{err}");
    assert!(
        err.contains("the lower row is made from the upper one"),
        "{err}"
    );
    let back = innermouth::teeth::TeethDb::open(&db).unwrap();
    // The 256x256 clip's face is about half the working scale.
    assert!(
        back.meta.inter_eye < 80.0 && back.meta.width < 241,
        "{:?}",
        back.meta
    );

    let sheet = dir.path().join("s.png");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["teeth", "sheet"])
        .arg(&db)
        .arg("--out")
        .arg(&sheet)
        .assert()
        .success();
    let img = image::open(&sheet).unwrap();
    assert_eq!(img.width(), 8 * (back.meta.width + 4));

    let json = dir.path().join("p.json");
    let mp4 = dir.path().join("p.mp4");
    let out = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["teeth", "place", "--max-frames", "30", "-q", "--video"])
        .arg(&video)
        .arg("--teeth")
        .arg(&db)
        .arg("--out")
        .arg(&mp4)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("median error"));
    assert!(mp4.exists());
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(doc["frames"].as_array().unwrap().len(), 30);

    // A photo without a face: a clear error, no file.
    let blank = dir.path().join("blank.png");
    image::RgbImage::from_pixel(64, 64, image::Rgb([200, 200, 200]))
        .save(&blank)
        .unwrap();
    let bad = dir.path().join("bad.imdb");
    let out = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["teeth", "build"])
        .arg(&blank)
        .arg("--out")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no face found"));
    assert!(!bad.exists());
}
