//! The command line's error messages: the file named, each cause once.

use std::process::Command;

use assert_cmd::prelude::*;

#[test]
fn a_missing_input_is_named_and_its_cause_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_clip.mp4");
    let out = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["sheet"])
        .arg(&missing)
        .arg("--out")
        .arg(dir.path().join("sheet.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let line = err.lines().last().unwrap();
    assert!(line.contains("no_such_clip.mp4"), "{line}");
    let cause = "entity not found";
    assert_eq!(line.matches(cause).count(), 1, "{line}");
    assert!(!dir.path().join("sheet.png").exists());
}
