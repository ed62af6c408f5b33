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
    apply_with(video, out, limit_kb, &[])
}

/// Runs `apply` on `video` with franck's teeth and lips and `more`
/// arguments; returns (success, stderr).
fn apply_with(video: &Path, out: &Path, limit_kb: Option<u32>, more: &[&str]) -> (bool, String) {
    let (_, _, photo, lips) = inputs().unwrap();
    let bin = assert_cmd::cargo::cargo_bin("innermouth");
    let cmd = format!(
        "{}exec '{}' apply --video '{}' --teeth '{}' --lips '{}' --out '{}' {}",
        limit_kb.map_or(String::new(), |k| format!("ulimit -f {k}; ")),
        bin.display(),
        video.display(),
        photo.display(),
        lips.display(),
        out.display(),
        more.iter()
            .map(|a| format!("'{a}'"))
            .collect::<Vec<_>>()
            .join(" ")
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

/// The franck clip beside itself 0.3 s later (two talking faces of the
/// same size), made once.
fn two_faces() -> Option<&'static Path> {
    static TWO: OnceLock<Option<PathBuf>> = OnceLock::new();
    TWO.get_or_init(|| {
        let (dir, clip, _, _) = inputs()?;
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
        Some(input)
    })
    .as_deref()
}

/// `apply` on the two faces with `more` arguments: (stderr, pixels changed
/// in the left half, in the right half), the run asserted to succeed.
fn apply_two(name: &str, more: &[&str]) -> Option<(String, u64, u64)> {
    let input = two_faces()?;
    let (dir, _, _, _) = inputs()?;
    let out = dir.path().join(format!("out_two_{name}.mp4"));
    let (ok, err) = apply_with(input, &out, None, more);
    assert!(ok, "{name}: {err}");
    let (a, b) = (common::frames(input), common::frames(&out));
    assert_eq!(a.len(), b.len(), "{name}: every frame");
    let (mut l, mut r) = (0, 0);
    for (x, y) in a.iter().zip(&b) {
        let (dl, dr) = changed_pixels(x, y);
        l += dl;
        r += dr;
    }
    eprintln!("{name}: {l} px changed left, {r} right");
    Some((err, l, r))
}

#[test]
fn two_faces_by_default_the_largest_is_processed_and_both_are_reported() {
    let Some((err, l, r)) = apply_two("largest", &[]) else {
        return;
    };
    assert!(err.contains("2 faces were seen"), "{err}");
    assert!(err.contains("faces: 2 seen"), "{err}");
    let (more, less) = (l.max(r), l.min(r));
    assert!(
        more > 200 && less * 20 < more,
        "one mouth regenerated, the other kept: {l} vs {r} px changed"
    );
    // The summary names the one face processed, in all 12 frames.
    assert!(
        err.contains("processed: face 0 in 12 frames")
            || err.contains("processed: face 1 in 12 frames"),
        "{err}"
    );
}

#[test]
fn two_faces_all_with_the_same_teeth_changes_both_mouths() {
    let Some((err, l, r)) = apply_two("all", &["--face", "all", "--same-teeth"]) else {
        return;
    };
    assert!(
        l > 200 && r > 200,
        "both mouths regenerated: {l} vs {r} px changed"
    );
    assert!(
        err.contains("processed: face 0 in 12 frames, face 1 in 12 frames"),
        "{err}"
    );
    assert!(!err.contains("faces were seen in one frame"), "{err}");
}

#[test]
fn two_faces_left_and_right_change_only_their_half() {
    let Some((_, ll, lr)) = apply_two("left", &["--face", "left"]) else {
        return;
    };
    assert!(
        ll > 200 && lr * 20 < ll,
        "--face left: {ll} left vs {lr} right"
    );
    let Some((err, rl, rr)) = apply_two("right", &["--face", "right"]) else {
        return;
    };
    assert!(
        rr > 200 && rl * 20 < rr,
        "--face right: {rl} left vs {rr} right"
    );
    // Face 1 is the right one (numbered left to right).
    assert!(err.contains("processed: face 1 in 12 frames"), "{err}");
    let Some((_, nl, nr)) = apply_two("n1", &["--face", "1"]) else {
        return;
    };
    assert!(
        nr > 200 && nl * 20 < nr,
        "--face 1: {nl} left vs {nr} right"
    );
}

#[test]
fn two_faces_all_with_one_photo_and_no_same_teeth_is_refused() {
    let (Some(input), Some((dir, _, _, _))) = (two_faces(), inputs()) else {
        return;
    };
    let out = dir.path().join("out_two_refused.mp4");
    let (ok, err) = apply_with(input, &out, None, &["--face", "all"]);
    assert!(!ok, "one photo for two faces must be refused");
    assert!(
        err.contains("one teeth photo or database for 2 faces") && err.contains("--same-teeth"),
        "{err}"
    );
    assert!(!out.exists(), "no output written");
    // A face number or name that is none is refused too, naming it.
    let (ok, err) = apply_with(input, &out, None, &["--face", "middle"]);
    assert!(
        !ok && err.contains("middle") && err.contains("largest, left, right, all"),
        "{err}"
    );
}

#[test]
fn two_faces_have_distinct_stable_face_ids_in_the_landmarks() {
    let (Some(input), Some((dir, _, _, _))) = (two_faces(), inputs()) else {
        return;
    };
    let json = dir.path().join("two.json");
    let o = std::process::Command::new(assert_cmd::cargo::cargo_bin("innermouth"))
        .args([
            "landmarks",
            s(input),
            "--quiet",
            "--face",
            "all",
            "--out",
            s(&json),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 12);
    let half = v["width"].as_i64().unwrap() / 2;
    for f in frames {
        let faces = f["faces"].as_array().unwrap();
        let ids: Vec<i64> = faces
            .iter()
            .map(|x| x["face_id"].as_i64().unwrap())
            .collect();
        assert_eq!(ids, [0, 1], "frame {}: {ids:?}", f["index"]);
        // Face 0 stays the left one, face 1 the right one.
        let right_edge_0 = faces[0]["box"][2].as_i64().unwrap();
        let left_edge_1 = faces[1]["box"][0].as_i64().unwrap();
        assert!(
            right_edge_0 < half && left_edge_1 >= half,
            "frame {}",
            f["index"]
        );
    }
    // By default one face per frame, with its id.
    let o = std::process::Command::new(assert_cmd::cargo::cargo_bin("innermouth"))
        .args(["landmarks", s(input), "--quiet", "--out", s(&json)])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let ids: Vec<i64> = v["frames"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|f| {
            f["faces"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x["face_id"].as_i64().unwrap())
        })
        .collect();
    assert_eq!(ids.len(), 12);
    assert!(ids.iter().all(|i| *i == ids[0]), "{ids:?}");
}
