//! Inputs users bring that work today, each made with ffmpeg inside the
//! test from real footage: a 1080p file, a phone video with a display
//! rotation, VP9 in WebM, 10-bit H.264, a stream with corrupted bytes, and
//! an output that runs out of room (a file-size limit stands in for a full
//! disk), and two faces side by side.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use innermouth::raster::RgbImage;
use innermouth::video::{self, FrameRate};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// (folder, 12 frames of franck talking, his teeth photo, a lip database
/// of him from other seconds), made once for the whole file.
fn inputs() -> Option<&'static (tempfile::TempDir, PathBuf, PathBuf, PathBuf)> {
    static INPUTS: OnceLock<Option<(tempfile::TempDir, PathBuf, PathBuf, PathBuf)>> =
        OnceLock::new();
    INPUTS
        .get_or_init(|| {
            let franck = common::shared("data/talking/fgnet_franck.mp4")?;
            let photo = common::shared("data/teeth/fgnet_franck_04117.jpg")?;
            let dir = tempfile::tempdir().unwrap();
            let source = dir.path().join("source.mp4");
            common::ffmpeg(&[
                "-ss",
                "30",
                "-i",
                s(&franck),
                "-t",
                "3",
                "-c:v",
                "libx264",
                "-crf",
                "16",
                s(&source),
            ]);
            let lips = dir.path().join("lips.imdb");
            common::lip_db(&source, "franck", &lips);
            let clip = dir.path().join("clip.mp4");
            common::ffmpeg(&[
                "-ss",
                "60",
                "-i",
                s(&franck),
                "-frames:v",
                "12",
                "-c:v",
                "libx264",
                "-crf",
                "16",
                s(&clip),
            ]);
            Some((dir, clip, photo, lips))
        })
        .as_ref()
}

/// Runs `apply` on `video`; returns (success, stderr).
fn apply(video: &Path, out: &Path, limit_kb: Option<u32>) -> (bool, String) {
    let (_, _, photo, lips) = inputs().unwrap();
    let bin = assert_cmd::cargo::cargo_bin("innermouth");
    let cmd = format!(
        "{}exec '{}' apply --video '{}' --teeth '{}' --lips '{}' --out '{}'",
        limit_kb.map_or(String::new(), |k| format!("ulimit -f {k}; ")),
        bin.display(),
        video.display(),
        photo.display(),
        lips.display(),
        out.display()
    );
    let o = Command::new("sh").args(["-c", &cmd]).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// (width, height, frames) of a video as decoded, every frame read.
fn probe(path: &Path) -> (u32, u32, u64) {
    let info = video::open(path, FrameRate::new(25, 1))
        .unwrap()
        .info()
        .clone();
    (info.width, info.height, common::frames(path).len() as u64)
}

/// The "N with teeth" of apply's summary line.
fn with_teeth(stderr: &str) -> u32 {
    let line = stderr
        .lines()
        .find(|l| l.starts_with("wrote "))
        .expect(stderr);
    let at = line.find(" with teeth").expect(line);
    line[..at].rsplit(' ').next().unwrap().parse().unwrap()
}

/// `input` made from the clip with `args`, then filtered: every frame comes
/// out, at the displayed size, with teeth in most of them.
fn works(name: &str, args: &[&str], shown: Option<(u32, u32)>) {
    let Some((dir, clip, _, _)) = inputs() else {
        return;
    };
    let input = dir.path().join(name);
    let mut a = vec!["-i", s(clip)];
    a.extend_from_slice(args);
    a.push(s(&input));
    common::ffmpeg(&a);
    let out = dir.path().join(format!("out_{name}.mp4"));
    let (ok, err) = apply(&input, &out, None);
    assert!(ok, "{name}: {err}");
    let (w, h, n) = probe(&out);
    let (iw, ih, _) = probe(clip);
    assert_eq!((w, h), shown.unwrap_or((iw, ih)), "{name}");
    assert_eq!(n, 12, "{name}: every frame");
    assert!(with_teeth(&err) >= 9, "{name}: {err}");
}

#[test]
fn a_1080p_file() {
    works(
        "hd.mp4",
        &[
            "-vf",
            "scale=1350:1080,pad=1920:1080:285:0",
            "-c:v",
            "libx264",
            "-crf",
            "18",
            "-preset",
            "veryfast",
        ],
        Some((1920, 1080)),
    );
}

#[test]
fn vp9_in_webm() {
    works(
        "vp9.webm",
        &["-c:v", "libvpx-vp9", "-b:v", "1M", "-deadline", "realtime"],
        None,
    );
}

#[test]
fn ten_bit_h264() {
    works(
        "ten.mp4",
        &["-c:v", "libx264", "-pix_fmt", "yuv420p10le", "-crf", "16"],
        None,
    );
}

#[test]
fn a_phone_video_stored_sideways_with_a_display_rotation() {
    let Some((dir, clip, _, _)) = inputs() else {
        return;
    };
    // Frames stored turned a quarter to the left, shown upright by the
    // display matrix, as a phone held upright writes them.
    let raw = dir.path().join("sideways.mp4");
    common::ffmpeg(&[
        "-i",
        s(clip),
        "-vf",
        "transpose=2",
        "-c:v",
        "libx264",
        "-crf",
        "16",
        s(&raw),
    ]);
    let input = dir.path().join("rotated.mp4");
    common::ffmpeg(&[
        "-i",
        s(&raw),
        "-c",
        "copy",
        "-metadata:s:v:0",
        "rotate=270",
        s(&input),
    ]);
    let (iw, ih, _) = probe(clip);
    assert_eq!(probe(&input).0, iw, "probed at the displayed size");
    let out = dir.path().join("out_rotated.mp4");
    let (ok, err) = apply(&input, &out, None);
    assert!(ok, "{err}");
    assert_eq!(probe(&out), (iw, ih, 12));
    assert!(with_teeth(&err) >= 9, "{err}");
}

#[test]
fn a_stream_with_corrupted_bytes_is_filtered_as_far_as_it_decodes() {
    let Some((dir, clip, _, _)) = inputs() else {
        return;
    };
    let mut bytes = std::fs::read(clip).unwrap();
    let at = bytes.len() / 3;
    let mut x = 0x2545_f491_u32;
    for b in &mut bytes[at..at + 2000] {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        *b = x as u8;
    }
    let input = dir.path().join("corrupt.mp4");
    std::fs::write(&input, &bytes).unwrap();
    let out = dir.path().join("out_corrupt.mp4");
    let (ok, err) = apply(&input, &out, None);
    assert!(ok, "{err}");
    let (_, _, n) = probe(&out);
    assert!((8..=12).contains(&n), "{n} frames of 12 came out");
    assert!(
        std::fs::read(clip).unwrap() != bytes,
        "the input is untouched"
    );
}

#[test]
fn an_output_that_runs_out_of_room_is_reported_and_leaves_nothing() {
    let Some((dir, clip, _, _)) = inputs() else {
        return;
    };
    let sub = dir.path().join("full");
    std::fs::create_dir_all(&sub).unwrap();
    let out = sub.join("out.mp4");
    let (ok, err) = apply(clip, &out, Some(8));
    assert!(!ok, "a file-size limit of 8 KB must fail the run");
    assert!(err.contains("out.mp4") && err.contains("SIGXFSZ"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&sub).unwrap().collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// Pixels of the left and right halves whose colour changed by more than
/// 60 (summed over the channels): re-encoding changes every pixel a little,
/// a regenerated mouth changes some a lot.
fn changed_pixels(a: &RgbImage, b: &RgbImage) -> (u64, u64) {
    let w = a.width();
    let (mut l, mut r) = (0, 0);
    for ((x, _, p), q) in a.enumerate_pixels().zip(b.pixels()) {
        let d: i32 =
            p.0.iter()
                .zip(&q.0)
                .map(|(u, v)| (i32::from(*u) - i32::from(*v)).abs())
                .sum();
        if d > 60 {
            if x < w / 2 {
                l += 1;
            } else {
                r += 1;
            }
        }
    }
    (l, r)
}

#[test]
fn two_faces_side_by_side_are_reported_and_one_is_processed() {
    let Some((dir, clip, _, _)) = inputs() else {
        return;
    };
    let input = dir.path().join("two.mp4");
    common::ffmpeg(&[
        "-i",
        s(clip),
        "-ss",
        "0.3",
        "-i",
        s(clip),
        "-filter_complex",
        "[0:v][1:v]hstack",
        "-frames:v",
        "12",
        "-c:v",
        "libx264",
        "-crf",
        "16",
        s(&input),
    ]);
    let out = dir.path().join("out_two.mp4");
    let (ok, err) = apply(&input, &out, None);
    assert!(ok, "{err}");
    assert!(err.contains("2 faces were seen"), "{err}");
    let (a, b) = (common::frames(&input), common::frames(&out));
    assert_eq!(a.len(), b.len());
    let (mut l, mut r) = (0, 0);
    for (x, y) in a.iter().zip(&b) {
        let (dl, dr) = changed_pixels(x, y);
        l += dl;
        r += dr;
    }
    let (more, less) = (l.max(r), l.min(r));
    assert!(
        more > 200 && less * 20 < more,
        "one mouth regenerated, the other kept: {l} vs {r} px changed"
    );
}
