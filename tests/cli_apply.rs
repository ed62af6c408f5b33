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
    apply_cmd_with(photo, anim, lips, out, Some(TIMING))
}

/// `apply` on `anim`, with the tongue of `timing` (None: no tongue).
fn apply_cmd_with(
    photo: &Path,
    anim: &Path,
    lips: &Path,
    out: &Path,
    timing: Option<&str>,
) -> Command {
    let mut c = Command::cargo_bin("innermouth").unwrap();
    c.args(["apply", "--quiet", "--video"])
        .arg(anim)
        .arg("--teeth")
        .arg(photo);
    if let Some(t) = timing {
        c.args(["--timing", t]);
    }
    c.arg("--lips").arg(lips).arg("--out").arg(out);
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

/// `apply` through the binary on a real clip with its audio, plain output:
/// every frame comes out, the audio is kept with its codec and length, the
/// mouth changes, and outside the blended mouth region the frames are the
/// input's within the codec's noise.
#[test]
fn a_real_clip_keeps_its_frames_its_audio_and_everything_outside_the_mouth() {
    let (Some(clip), Some(other), Some(teeth), Some(detector)) = (
        common::shared("data/talking/hdtf_wda_ocasiocortez.mp4"),
        common::shared("data/talking/hdtf_wda_markey.mp4"),
        common::shared("data/teeth/lacamoire_smile.jpg"),
        common::landmarks(),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.mp4");
    let s = |p: &Path| p.to_string_lossy().into_owned();
    // 2 s, stored near-losslessly so the comparison sees our changes and
    // the output's own encoding, not the input's.
    common::ffmpeg(&[
        "-i",
        &s(&clip),
        "-t",
        "2",
        "-c:v",
        "libx264",
        "-crf",
        "8",
        "-c:a",
        "copy",
        &s(&input),
    ]);
    let lips = dir.path().join("lips.imdb");
    common::lip_db(&other, "markey", &lips);
    let out = dir.path().join("out.mp4");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["apply", "--quiet", "--video"])
        .arg(&input)
        .arg("--teeth")
        .arg(&teeth)
        .arg("--lips")
        .arg(&lips)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let (a, b) = (
        video::ffmpeg::probe(&input).unwrap(),
        video::ffmpeg::probe(&out).unwrap(),
    );
    assert_eq!(b.audio_codec, a.audio_codec, "the audio codec is kept");
    let duration = |p: &Path| -> f64 {
        let o = Command::new("ffprobe")
            .args([
                "-v",
                "error",
                "-select_streams",
                "a:0",
                "-show_entries",
                "stream=duration",
            ])
            .args(["-of", "csv=p=0"])
            .arg(p)
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
    };
    let (da, db) = (duration(&input), duration(&out));
    assert!((da - db).abs() < 0.05, "audio {da} s in, {db} s out");
    let (fin, fout) = (common::frames(&input), common::frames(&out));
    assert_eq!(fin.len(), fout.len(), "every frame comes out");
    // The codec's noise: the input through the encoder `apply` uses (the
    // output's differs a little more: its mouth changed, and the encoder
    // spends its bits and predicts its blocks around that).
    let plain = dir.path().join("plain.mp4");
    common::ffmpeg(&[
        "-i",
        &s(&input),
        "-c:v",
        "libx264",
        "-preset",
        "veryfast",
        "-crf",
        "18",
        "-pix_fmt",
        "yuv420p",
        &s(&plain),
    ]);
    let fplain = common::frames(&plain);
    let mut tracker =
        innermouth::face::FaceTracker::new(detector, innermouth::face::TrackerConfig::default());
    let (mut outside, mut outside_n, mut inside, mut inside_n) = (0f64, 0f64, 0f64, 0f64);
    let (mut noise, mut worst, mut noise_worst) = (0f64, Vec::new(), Vec::new());
    for ((i, o), n) in fin.iter().zip(&fout).zip(&fplain) {
        let Some(lm) = tracker.next_frame(i).map(|t| t.face.landmarks) else {
            continue;
        };
        // The blend ellipse is the outer lip's half-extent times
        // `ELLIPSE_SCALE` (1.35): well outside it nothing may change.
        let (c, rx, ry) = innermouth::face::mouth::mouth_ellipse(&lm, 2.6, 8.0);
        let inner = inner_mouth_mask(i.width(), i.height(), &lm, 0);
        for (x, y, p) in i.enumerate_pixels() {
            let q = o.get_pixel(x, y);
            let d: f64 = (0..3)
                .map(|k| f64::from(p.0[k].abs_diff(q.0[k])))
                .sum::<f64>()
                / 3.0;
            let (u, v) = ((x as f32 - c.x) / rx, (y as f32 - c.y) / ry);
            if u * u + v * v > 1.0 {
                let r = n.get_pixel(x, y);
                let e: f64 = (0..3)
                    .map(|k| f64::from(p.0[k].abs_diff(r.0[k])))
                    .sum::<f64>()
                    / 3.0;
                outside += d;
                noise += e;
                outside_n += 1.0;
                worst.push(d);
                noise_worst.push(e);
            } else if inner.get_pixel(x, y).0[0] >= 128 {
                inside += d;
                inside_n += 1.0;
            }
        }
    }
    let p999 = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() * 999 / 1000]
    };
    let (p, pn) = (p999(&mut worst), p999(&mut noise_worst));
    let (outside, noise, inside) = (
        outside / outside_n,
        noise / outside_n,
        inside / inside_n.max(1.0),
    );
    eprintln!(
        "outside the mouth: mean {outside:.2} (codec alone {noise:.2}), 99.9th {p:.1} ({pn:.1}); \
         inside the opening: mean {inside:.2}"
    );
    assert!(
        outside < 1.3 * noise + 0.2 && p < 1.2 * pn + 2.0,
        "outside the mouth: mean {outside:.2} (codec alone {noise:.2}), 99.9th {p:.1} ({pn:.1})"
    );
    assert!(
        inside > 8.0 * outside,
        "the mouth changes: {inside:.2} inside vs {outside:.2}"
    );
}

/// Per frame, the pixels (frame px) where two videos of the same frames
/// differ by more than 25 levels in some channel.
fn differing_pixels(a: &Path, b: &Path) -> Vec<usize> {
    let (fa, fb) = (common::frames(a), common::frames(b));
    assert_eq!(fa.len(), fb.len());
    fa.iter()
        .zip(&fb)
        .map(|(x, y)| {
            x.pixels()
                .zip(y.pixels())
                .filter(|(p, q)| p.0.iter().zip(q.0).any(|(&u, v)| u.abs_diff(v) > 25))
                .count()
        })
        .collect()
}

#[test]
fn the_tongue_is_seen_while_its_visible_syllables_are_said_and_nowhere_else() {
    let dir = tempfile::tempdir().unwrap();
    let Some((photo, _, lips)) = inputs(dir.path()) else {
        return;
    };
    // A clearly articulating speaker, as the README's demo has.
    let anim = dir.path().join("clear.mp4");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["animate", "--quiet", "--articulation", "1.6", "--photo"])
        .arg(&photo)
        .args(["--timing", TIMING, "--out"])
        .arg(&anim)
        .assert()
        .success();
    let with = dir.path().join("with.mp4");
    apply_cmd(&photo, &anim, &lips, &with).assert().success();
    let without = dir.path().join("without.mp4");
    apply_cmd_with(&photo, &anim, &lips, &without, None)
        .assert()
        .success();
    // What the tongue adds to each frame.
    let tongue = differing_pixels(&with, &without);
    // The timing's syllables (frames): [ai te ik] [a je lou] [buk e nd] as
    // D A D, D A B, D A D; no group before frame 4 or from 66 on.
    let seen = |r: std::ops::Range<usize>| tongue[r].iter().filter(|&&n| n >= 100).count();
    for (name, r) in [("te", 11..18), ("je", 30..37), ("e", 53..59)] {
        assert!(
            2 * seen(r.clone()) >= r.len(),
            "/{name}/: the tongue is seen in {} of its {} frames: {:?}",
            seen(r.clone()),
            r.len(),
            &tongue[r]
        );
    }
    // The /l/ of "lou" (B: visible, then hidden) shows it as it begins.
    assert!(seen(37..40) >= 2, "{:?}", &tongue[37..45]);
    for (name, r) in [
        ("before", 0..4),
        ("ai", 4..11),
        ("a", 24..30),
        ("buk", 45..53),
        ("after", 66..tongue.len()),
    ] {
        assert!(
            tongue[r.clone()].iter().all(|&n| n <= 20),
            "{name}: the tongue is hidden, yet {:?}",
            &tongue[r]
        );
    }
}
