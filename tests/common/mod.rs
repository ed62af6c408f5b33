//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The `shared/` folder beside the checkout (`../shared`, or `$INNERMOUTH_SHARED`).
pub fn shared_dir() -> PathBuf {
    match std::env::var_os("INNERMOUTH_SHARED") {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"),
    }
}

/// A file under `shared/` (e.g. `data/talking/hdtf_rd_radio2.mp4`), or `None`
/// after printing a clear SKIPPED line when it is absent.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = shared_dir().join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "SKIPPED: {} is absent (real-footage test needs ../shared; set INNERMOUTH_SHARED)",
            p.display()
        );
        None
    }
}

/// Runs ffmpeg quietly with `args` (after `-v error -y`) and asserts that
/// it succeeded.
pub fn ffmpeg(args: &[&str]) {
    let st = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-y"])
        .args(args)
        .status()
        .expect("running ffmpeg");
    assert!(st.success(), "ffmpeg {args:?}");
}

/// Builds a lip database of `person` from the video `source` at `out` with
/// the real binary.
pub fn lip_db(source: &std::path::Path, person: &str, out: &std::path::Path) {
    use assert_cmd::prelude::*;
    std::process::Command::cargo_bin("innermouth")
        .expect("the innermouth binary")
        .args(["db", "lip", "build", "--quiet", "--person", person, "--out"])
        .arg(out)
        .arg(source)
        .assert()
        .success();
}
