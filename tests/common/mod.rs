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

/// Whether a missing input must fail the run instead of skipping the test:
/// under CI (`CI=true`) or with `INNERMOUTH_REQUIRE_SHARED=1`.
pub fn skips_fail() -> bool {
    let set = |k: &str, v: &[&str]| std::env::var(k).is_ok_and(|x| v.contains(&x.as_str()));
    set("CI", &["true", "1"]) || set("INNERMOUTH_REQUIRE_SHARED", &["1", "true"])
}

/// The file the skips of a run are counted in (`scripts/test.sh` prints
/// the count).
pub fn skip_log() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("skipped.log")
}

/// Skips the calling test for `reason`: prints a SKIPPED line and records
/// it in [`skip_log`]; under [`skips_fail`] panics instead, so a run that
/// lacks its inputs cannot pass.
pub fn skip(reason: &str) {
    assert!(
        !skips_fail(),
        "{reason}: a missing input fails the run under CI / INNERMOUTH_REQUIRE_SHARED=1"
    );
    eprintln!("SKIPPED: {reason}");
    let test = std::thread::current()
        .name()
        .unwrap_or("a test")
        .to_string();
    let line = format!("{test}: {reason}\n");
    let _ = std::fs::create_dir_all(env!("CARGO_TARGET_TMPDIR"));
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(skip_log())
    {
        use std::io::Write;
        let _ = f.write_all(line.as_bytes());
    }
}

/// A file under `shared/` (e.g. `data/talking/hdtf_rd_radio2.mp4`), or `None`
/// after [`skip`] when it is absent.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = shared_dir().join(rel);
    if p.exists() {
        Some(p)
    } else {
        skip(&format!(
            "{} is absent (real-footage test needs ../shared; set INNERMOUTH_SHARED)",
            p.display()
        ));
        None
    }
}

/// The landmark model, or `None` after [`skip`] when it cannot be loaded.
pub fn landmarks() -> Option<innermouth::face::DlibLandmarks> {
    match innermouth::face::DlibLandmarks::new(None) {
        Ok(d) => Some(d),
        Err(e) => {
            skip(&format!("no landmark model ({e})"));
            None
        }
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

/// Every frame of a video as the library decodes it, each checked to have
/// the stream's size.
pub fn frames(path: &std::path::Path) -> Vec<innermouth::raster::RgbImage> {
    let mut src = innermouth::video::open(path, innermouth::video::FrameRate::new(25, 1))
        .unwrap_or_else(|e| panic!("opening {}: {e}", path.display()));
    let (w, h) = (src.info().width, src.info().height);
    let mut frame = innermouth::raster::RgbImage::new(w, h);
    let mut out = Vec::new();
    while src.read_frame(&mut frame).unwrap() {
        assert_eq!(frame.dimensions(), (w, h));
        out.push(frame.clone());
    }
    out
}
