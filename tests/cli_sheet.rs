//! `innermouth sheet`: mouth contact sheets.

mod common;

use std::process::Command;

use assert_cmd::prelude::*;

#[test]
fn cuts_the_same_mouth_box_from_every_panel() {
    let Some(clip) = common::shared("data/talking/hdtf_rd_radio2.mp4") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // Two identical panels: their cuts must be identical too.
    let twin = dir.path().join("twin.mp4");
    let st = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(&clip)
        .args([
            "-frames:v",
            "30",
            "-filter_complex",
            "[0:v]split[a][b];[a][b]hstack",
        ])
        .args(["-c:v", "libx264", "-qp", "0"])
        .arg(&twin)
        .status()
        .unwrap();
    assert!(st.success());
    let out = dir.path().join("sheet.png");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args([
            "sheet", "--quiet", "--panels", "2", "--every", "10", "--out",
        ])
        .arg(&out)
        .arg(&twin)
        .assert()
        .success();
    let sheet = image::open(&out).unwrap().to_rgb8();
    assert_eq!(sheet.height(), 3 * 160 + 2 * 4, "rows for frames 0, 10, 20");
    let pw = (sheet.width() - 4) / 2;
    let left = image::imageops::crop_imm(&sheet, 0, 0, pw, sheet.height()).to_image();
    let right = image::imageops::crop_imm(&sheet, pw + 4, 0, pw, sheet.height()).to_image();
    let diff: f64 = left
        .as_raw()
        .iter()
        .zip(right.as_raw())
        .map(|(&a, &b)| (a as f64 - b as f64).abs())
        .sum::<f64>()
        / left.as_raw().len() as f64;
    assert!(diff < 1.0, "panels differ by {diff}");
    // The cut is around the mouth: lips are redder than the face's mean.
    let row = image::imageops::crop_imm(&left, 0, 0, pw, 160).to_image();
    let centre = row.get_pixel(pw / 2, 80).0;
    assert!(
        centre[0] > centre[2],
        "centre pixel {centre:?} is lip/mouth coloured"
    );
    // A video without a face is an error naming it.
    let blank = dir.path().join("blank.mp4");
    let st = Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-y",
            "-f",
            "lavfi",
            "-i",
            "color=c=gray:s=128x128:d=0.4",
        ])
        .arg(&blank)
        .status()
        .unwrap();
    assert!(st.success());
    let res = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["sheet", "--quiet", "--out"])
        .arg(dir.path().join("b.png"))
        .arg(&blank)
        .output()
        .unwrap();
    assert!(!res.status.success());
    assert!(String::from_utf8_lossy(&res.stderr).contains("blank.mp4"));
}
