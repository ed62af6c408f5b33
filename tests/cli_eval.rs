//! `innermouth eval`: the evaluation protocol on a short real clip.

mod common;

use std::process::Command;

use assert_cmd::prelude::*;

const METHODS: [&str; 5] = ["emptied", "harmonic", "telea", "paper", "default"];

/// Runs `innermouth eval` on the first 20 frames of `clip` with `lips` and
/// the `extra` options, into `out`; returns its `eval.json`.
fn eval_json(
    clip: &std::path::Path,
    lips: &std::path::Path,
    extra: &[&str],
    out: &std::path::Path,
) -> serde_json::Value {
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["eval", "--quiet", "--frames", "20"])
        .args(extra)
        .arg("--lips")
        .arg(lips)
        .arg(clip)
        .arg("--out")
        .arg(out)
        .assert()
        .success();
    serde_json::from_slice(&std::fs::read(out.join("eval.json")).unwrap()).unwrap()
}

/// A small lip database of another person (`video`), in `dir`.
fn other_lips(dir: &std::path::Path, video: &std::path::Path) -> std::path::PathBuf {
    let lips = dir.join("lips.imdb");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["db", "lip", "build", "--quiet"])
        .arg(video)
        .args(["--person", "woman", "--out"])
        .arg(&lips)
        .assert()
        .success();
    lips
}

#[test]
fn eval_measures_every_method_on_a_real_clip() {
    let (Some(clip), Some(other)) = (
        common::shared("data/talking/hdtf_wda_markey.mp4"),
        common::shared("data/talking/vr_face5_woman_glasses.mp4"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let lips = other_lips(dir.path(), &other);
    let out = dir.path().join("eval");
    let json = eval_json(&clip, &lips, &[], &out);
    let clips = json["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 1);
    let c = &clips[0];
    assert_eq!(c["clip"], "hdtf_wda_markey.mp4");
    assert_eq!(c["frames"], 20);
    // No timing: no tongue.
    assert_eq!(c["tongue_frames"], 0);
    let methods = c["methods"].as_object().unwrap();
    let names: Vec<&str> = methods.keys().map(String::as_str).collect();
    for m in METHODS {
        assert!(names.contains(&m), "method {m} missing from {names:?}");
        let v = &methods[m];
        for key in [
            "psnr",
            "ssim",
            "psnr_ellipse",
            "sharpness_ratio",
            "temporal_error",
            "teeth_edge_px",
            "teeth_edge_median_px",
            "c2st_accuracy",
        ] {
            let x = v[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{m}.{key} is {}", v[key]));
            assert!(x.is_finite() && x >= 0.0, "{m}.{key} = {x}");
        }
        assert!(v["ssim"].as_f64().unwrap() <= 1.0);
    }
    let p = |m: &str| methods[m]["psnr"].as_f64().unwrap();
    // On this clip the default's teeth show where the real mouth is dark
    // (it beats the emptied mouth by 0.30 dB), and the sharper they are
    // the more that costs: with bilinear resampling it beat it by 0.46 dB
    // at a sharpness ratio of 0.14, with the cubic kernel by 0.30 at 0.26.
    assert!(
        p("default") > p("emptied") + 0.2,
        "default {:.2} dB vs emptied {:.2} dB",
        p("default"),
        p("emptied")
    );
    let sharp = methods["default"]["sharpness_ratio"].as_f64().unwrap();
    assert!(sharp > 0.2, "the default's sharpness ratio is {sharp:.2}");
    // The emptied mouth is flat: no sharpness, and the fills restore some
    // of the real mouth's colour.
    assert!(methods["emptied"]["sharpness_ratio"].as_f64().unwrap() < 0.01);
    assert!(p("harmonic") > p("emptied"));
    assert!(p("telea") > p("emptied"));
    // A flat dark hole is told from a real mouth almost always.
    let c2st = methods["emptied"]["c2st_accuracy"].as_f64().unwrap();
    assert!(c2st > 0.9, "emptied c2st {c2st}");
    // Its scale: the real frames against themselves a little changed are
    // told apart less often than from a flat hole, but not at chance.
    let references = json["clips"][0]["c2st_references"].as_object().unwrap();
    assert_eq!(references.len(), 3, "{references:?}");
    for (name, v) in references {
        let v = v.as_f64().unwrap();
        assert!(v < c2st && v > 0.3, "{name}: {v} (emptied {c2st})");
    }
    // The means over the clips: one clip, so its own scores.
    for m in METHODS {
        let mean = &json["means"][m];
        assert_eq!(mean["clips"], 1, "{mean}");
        for key in ["psnr", "temporal_error", "c2st_accuracy"] {
            let (a, b) = (
                mean[key].as_f64().unwrap(),
                methods[m][key].as_f64().unwrap(),
            );
            assert!((a - b).abs() < 1e-9, "{m}.{key}: mean {a}, clip {b}");
        }
    }
    let md = std::fs::read_to_string(out.join("eval.md")).unwrap();
    assert!(
        md.contains("| hdtf_wda_markey.mp4 | 20 | default |"),
        "{md}"
    );
    assert!(md.contains("Mean over clips"), "{md}");
    assert!(
        md.contains("| real moved 1 px down | real moved 2 px down | real 10 % darker |"),
        "{md}"
    );
    assert!(md.contains("| default | 1 |"), "{md}");
    // The skull anchors come from the closed-mouth frames of the clip's
    // first 250 frames (all its 200), as `apply` finds them, not only of
    // the 20 evaluated.
    assert!(md.contains("closed-mouth frames of the first 200"), "{md}");
    let sheet = image::open(out.join("sheet.png")).unwrap();
    // Two sampled frames, real + five methods.
    assert_eq!(sheet.width(), 6 * (161 + 3) + 3);
    assert_eq!(sheet.height(), 2 * (111 + 3) + 3);

    // Leaving out the only person in the database leaves nothing to use.
    let err = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["eval", "--quiet", "--frames", "3", "--person", "woman"])
        .args(["--methods", "default", "--lips"])
        .arg(&lips)
        .arg(&clip)
        .arg("--out")
        .arg(dir.path().join("none"))
        .assert()
        .failure();
    let msg = String::from_utf8_lossy(&err.get_output().stderr).into_owned();
    assert!(msg.contains("no lip crops"), "{msg}");

    // The deflicker: on a mouth that hardly moves, the re-generated one
    // changes less from frame to frame, and more like the real one.
    let Some(still) = common::shared("data/talking/vr_face1_man_suit.mp4") else {
        return;
    };
    let default_scores = |extra: &[&str], name: &str| {
        eval_json(&still, &lips, extra, &dir.path().join(name))["clips"][0]["methods"]["default"]
            .clone()
    };
    let (on, off) = (
        default_scores(&["--methods", "default"], "deflicker"),
        default_scores(&["--methods", "default", "--no-deflicker"], "no_deflicker"),
    );
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert!(
        f(&on, "temporal_error") < 0.95 * f(&off, "temporal_error"),
        "temporal error {on} with the deflicker, {off} without"
    );
    assert!(f(&on, "motion") < f(&off, "motion"), "{on} / {off}");
    assert!(f(&on, "psnr") > f(&off, "psnr") - 0.2, "{on} / {off}");
}

#[test]
fn a_clip_without_a_face_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let blank = dir.path().join("blank.png");
    image::RgbImage::from_pixel(64, 48, image::Rgb([90, 120, 150]))
        .save(&blank)
        .unwrap();
    let err = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["eval", "--quiet", "--methods", "emptied,harmonic,telea"])
        .args(["--lips", "unused.imdb", "--out"])
        .arg(dir.path().join("out"))
        .arg(&blank)
        .assert()
        .failure();
    let msg = String::from_utf8_lossy(&err.get_output().stderr).into_owned();
    assert!(msg.contains("blank.png"), "{msg}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn bad_method_names_are_refused() {
    let err = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["eval", "clip.mp4", "--lips", "l.imdb", "--out", "x"])
        .args(["--methods", "emptied,inpaint"])
        .assert()
        .failure();
    let msg = String::from_utf8_lossy(&err.get_output().stderr).into_owned();
    assert!(msg.contains("inpaint"), "{msg}");
}

#[test]
fn frames_without_a_face_are_skipped_and_counted() {
    let Some(clip) = common::shared("data/talking/hdtf_wda_markey.mp4") else {
        return;
    };
    use innermouth::video::{self, FrameRate};
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    let mut src = video::open(&clip, FrameRate::new(25, 1)).unwrap();
    let mut f = image::RgbImage::new(1, 1);
    for i in 0..6 {
        assert!(src.read_frame(&mut f).unwrap());
        if i == 0 {
            // A frame without a face. (At the start: the tracker follows a
            // face from the previous frame's box without re-detecting, so a
            // blank frame in the middle would be fitted, not skipped.)
            f = image::RgbImage::from_pixel(f.width(), f.height(), image::Rgb([70, 70, 70]));
        }
        f.save(frames.join(format!("f{i}.png"))).unwrap();
    }
    let out = dir.path().join("eval");
    let dump = dir.path().join("dump");
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["eval", "--quiet", "--methods", "emptied,harmonic"])
        .args(["--lips", "unused.imdb", "--sheet-rows", "1", "--out"])
        .arg(&out)
        .arg("--dump")
        .arg(&dump)
        .arg(&frames)
        .assert()
        .success();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("eval.json")).unwrap()).unwrap();
    let c = &json["clips"][0];
    assert_eq!(c["frames"], 5, "{c}");
    assert_eq!(c["frames_without_face"], 1, "{c}");
    let h = &c["methods"]["harmonic"];
    assert!(h["temporal_error"].as_f64().unwrap().is_finite(), "{h}");
    assert!(h["psnr"].as_f64().unwrap() > c["methods"]["emptied"]["psnr"].as_f64().unwrap());

    // The dump holds the frames that were scored: the faceless frame 0 is
    // not there, and the harmonic fill's PSNR over the dumped hole, from
    // the dumped images, is the reported one.
    let clip_dir = dump.join("00_frames");
    let png = |i: usize, what: &str| clip_dir.join(format!("{i:05}_{what}.png"));
    assert!(!png(0, "real").exists());
    let mut psnrs = Vec::new();
    for i in 1..6 {
        let rgb = |what: &str| image::open(png(i, what)).unwrap().to_rgb8();
        let (real, emptied, harmonic) = (rgb("real"), rgb("emptied"), rgb("harmonic"));
        let hole = image::open(png(i, "hole")).unwrap().to_luma8();
        assert_eq!(real.dimensions(), hole.dimensions());
        let mut inside = 0;
        for (x, y, m) in hole.enumerate_pixels() {
            if m.0[0] >= 128 {
                inside += 1;
                assert_eq!(*emptied.get_pixel(x, y), innermouth::eval::EMPTY_COLOUR);
            } else {
                assert_eq!(emptied.get_pixel(x, y), real.get_pixel(x, y));
                assert_eq!(harmonic.get_pixel(x, y), real.get_pixel(x, y));
            }
        }
        assert!(inside > 50, "frame {i}: {inside} hole px");
        psnrs.push(innermouth::eval::metrics::psnr(&harmonic, &real, &hole));
    }
    let mean = psnrs.iter().sum::<f64>() / psnrs.len() as f64;
    assert!(
        (mean - h["psnr"].as_f64().unwrap()).abs() < 1e-9,
        "{mean} vs {h}"
    );
}

/// One scored frame's hole, as the evaluation makes it, in frame
/// coordinates.
struct HoleFrame {
    index: usize,
    lm: innermouth::face::Landmarks,
    seg: innermouth::teeth::MouthSegmentation,
    hole: image::GrayImage,
    outer: image::GrayImage,
    polygon: image::GrayImage,
}

/// The holes of the frames `i < frames` of `clip` with `i % every ==
/// offset` (the landmarks tracked through every frame).
fn hole_frames(
    clip: &std::path::Path,
    frames: usize,
    every: usize,
    offset: usize,
) -> Vec<HoleFrame> {
    use innermouth::eval::protocol::{emptied_region, segment_inner_mouth};
    use innermouth::face::{DlibLandmarks, FaceTracker, TrackerConfig};
    use innermouth::raster::mask;
    use innermouth::video::{self, FrameRate};
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None).unwrap(), TrackerConfig::default());
    let mut src = video::open(clip, FrameRate::new(25, 1)).unwrap();
    let mut frame = image::RgbImage::new(1, 1);
    let mut out = Vec::new();
    for index in 0..frames {
        assert!(src.read_frame(&mut frame).unwrap());
        let lm = tracker.next_frame(&frame).map(|t| t.face.landmarks);
        if index % every != offset {
            continue;
        }
        let lm = lm.expect("a face");
        let (w, h) = frame.dimensions();
        let seg = segment_inner_mouth(&frame, &lm);
        out.push(HoleFrame {
            index,
            hole: emptied_region(&frame, &lm, &seg),
            outer: mask::polygon(w, h, &lm.outer_lip()),
            polygon: innermouth::eval::inner_mouth_mask(
                w,
                h,
                &lm,
                innermouth::eval::EMPTY_DILATION,
            ),
            lm,
            seg,
        });
    }
    out
}

#[test]
fn the_hole_covers_the_real_teeth_and_stays_in_the_lips() {
    let Some(clip) = common::shared("data/talking/hdtf_wda_ocasiocortez.mp4") else {
        return;
    };
    use innermouth::face::{MouthCrop, MouthGeometry};
    use innermouth::raster::{mask, Point};
    use innermouth::teeth::MouthClass;
    let (mut checked, mut outside_polygon) = (0, 0);
    for f in hole_frames(&clip, 36, 6, 0) {
        let i = f.index;
        let to_frame = MouthCrop::new(&f.lm, MouthGeometry::default()).to_frame();
        let on = |m: &image::GrayImage, x: u32, y: u32| m.get_pixel(x, y).0[0] >= 128;
        for (k, c) in f.seg.class.iter().enumerate() {
            if *c != MouthClass::Teeth {
                continue;
            }
            let (u, v) = (k as u32 % f.seg.width, k as u32 / f.seg.width);
            let p = to_frame.apply(Point::new(u as f32, v as f32));
            let (x, y) = (p.x.round() as u32, p.y.round() as u32);
            if !on(&f.outer, x, y) {
                continue;
            }
            assert!(
                on(&f.hole, x, y),
                "frame {i}: real teeth at ({x}, {y}) outside the hole"
            );
            checked += 1;
            outside_polygon += usize::from(!on(&f.polygon, x, y));
        }
        // Never beyond the outer lip, but for its anti-aliased edge.
        let lips = mask::morph(&f.outer, innermouth::eval::EMPTY_DILATION);
        for (x, y, v) in f.hole.enumerate_pixels() {
            assert!(
                v.0[0] < 128 || on(&lips, x, y),
                "frame {i}: hole at ({x}, {y})"
            );
        }
    }
    assert!(checked > 500, "{checked} teeth px checked");
    // The dilated inner-lip polygon alone would leave some of them out.
    assert!(
        outside_polygon > 20,
        "{outside_polygon} of {checked} teeth px"
    );
}

/// Of the lip band (inside the outer lip, outside the dilated inner-lip
/// polygon) of `hole_frames(clip, frames, every, offset)`, the pixels the
/// hole takes in, and all of them.
fn lip_band_emptied(
    clip: &std::path::Path,
    frames: usize,
    every: usize,
    offset: usize,
) -> (usize, usize) {
    let (mut band, mut taken) = (0usize, 0usize);
    for f in hole_frames(clip, frames, every, offset) {
        for ((o, p), v) in f.outer.iter().zip(f.polygon.iter()).zip(f.hole.iter()) {
            if *o >= 128 && *p < 128 {
                band += 1;
                taken += usize::from(*v >= 128);
            }
        }
    }
    (taken, band)
}

/// On a nearly closed real mouth (hdtf_wda_markey's first 40 frames, lips
/// a slit apart) the hole takes in little of the lips beyond the dilated
/// inner-lip polygon: the lower lip's lit body, which the segmentation of a
/// search polygon holding only lips calls tongue, is not emptied.
#[test]
fn the_hole_of_a_nearly_closed_mouth_leaves_the_lips_alone() {
    let Some(clip) = common::shared("data/talking/hdtf_wda_markey.mp4") else {
        return;
    };
    let (taken, band) = lip_band_emptied(&clip, 40, 4, 3);
    // With the segmentation's tongue class taken in, about half of the lip
    // band was emptied; its real dark inside and teeth past the landmarks
    // take about a sixth.
    assert!(
        (taken as f64) < 0.25 * band as f64,
        "{taken} of {band} lip px emptied"
    );
}

/// On dark lipstick (hdtf_wda_ocasiocortez) the segmentation's cavity
/// class past the inner lip takes in the lips' own shade next to bright
/// teeth; the hole leaves a lip darker than the teeth but lit alone. With
/// every cavity-class pixel taken in, 27 % of the lip band of these frames
/// was emptied (most of the upper lip of the closed ones); with the lit
/// ones left out, 18 %: the real teeth past the landmarks, and the lower
/// lip's gloss, which the segmentation calls teeth.
#[test]
fn the_hole_leaves_a_dark_lip_alone() {
    let Some(clip) = common::shared("data/talking/hdtf_wda_ocasiocortez.mp4") else {
        return;
    };
    let (taken, band) = lip_band_emptied(&clip, 40, 2, 0);
    assert!(
        (taken as f64) < 0.22 * band as f64,
        "{taken} of {band} lip px emptied"
    );
}

#[test]
fn a_timing_file_puts_the_tongue_into_the_measured_frames() {
    let (Some(clip), Some(timing), Some(other)) = (
        common::shared("data/talking/sty_noem.mp4"),
        common::shared("data/talking/sty_noem.phonemes.json"),
        common::shared("data/talking/vr_face5_woman_glasses.mp4"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let lips = other_lips(dir.path(), &other);
    let out = dir.path().join("eval");
    // The per-frame phoneme ids, their id table (sty_phindex.json) beside
    // them.
    Command::cargo_bin("innermouth")
        .unwrap()
        .args(["eval", "--quiet", "--frames", "30", "--teeth-every", "10"])
        .args(["--methods", "emptied,default", "--timing"])
        .arg(&timing)
        .arg("--lips")
        .arg(&lips)
        .arg(&clip)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("eval.json")).unwrap()).unwrap();
    let c = &json["clips"][0];
    assert_eq!(c["frames"], 30, "{c}");
    // Kristi Noem's first words show the tongue for most of a second.
    let tongue = c["tongue_frames"].as_u64().unwrap();
    assert!((10..=30).contains(&tongue), "{tongue} tongue frames");
    let notes = c["notes"].as_array().unwrap();
    assert!(
        notes
            .iter()
            .any(|n| n.as_str().unwrap().starts_with("tongue planned from")),
        "{notes:?}"
    );
    let d = &c["methods"]["default"];
    assert!(d["psnr"].as_f64().unwrap().is_finite(), "{d}");
    // The tongue is measured: the real frames show one in some frames and
    // not in all (her open vowels show it), the emptied mouth in none.
    let real = c["real_tongue_frames"].as_u64().unwrap();
    assert!((1..30).contains(&real), "{real} real tongue frames");
    let e = &c["methods"]["emptied"]["tongue"];
    assert_eq!(e["visible_frames"], 0, "{e}");
    let acc = e["accuracy"].as_f64().unwrap();
    assert!((acc - (30 - real) as f64 / 30.0).abs() < 1e-9, "{e}");
    assert!(e["delta_e"].is_null(), "{e}");
    let t = &d["tongue"];
    assert_eq!(t["frames"], 30, "{t}");
    assert!(t["accuracy"].as_f64().unwrap() >= 0.0, "{t}");
    assert!(out.join("tongue_sheet.png").is_file());
    let md = std::fs::read_to_string(out.join("eval.md")).unwrap();
    assert!(md.contains("| tongue accuracy |"), "{md}");

    // One timing file per clip, or none.
    let err = Command::cargo_bin("innermouth")
        .unwrap()
        .args(["eval", "--quiet", "--lips", "l.imdb", "--out", "x"])
        .arg("--timing")
        .arg(&timing)
        .arg("--timing")
        .arg(&timing)
        .arg(&clip)
        .assert()
        .failure();
    let msg = String::from_utf8_lossy(&err.get_output().stderr).into_owned();
    assert!(msg.contains("--timing"), "{msg}");
}

/// `--face` in `eval`: two people side by side; `all` scores each as an
/// entry of its own, named by face, and the same face chosen alone scores
/// the same; the default scores one.
#[test]
fn eval_scores_the_face_chosen_and_every_face_with_all() {
    let (Some(a), Some(b)) = (
        common::shared("data/talking/hdtf_rd_radio2.mp4"),
        common::shared("data/talking/hdtf_wda_markey.mp4"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let two = dir.path().join("two.mp4");
    let s = |p: &std::path::Path| p.to_string_lossy().into_owned();
    common::ffmpeg(&[
        "-i",
        &s(&a),
        "-i",
        &s(&b),
        "-filter_complex",
        "[0:v][1:v]hstack",
        "-t",
        "1",
        "-c:v",
        "libx264",
        "-crf",
        "14",
        &s(&two),
    ]);
    // The fills need no lip database.
    let lips = dir.path().join("unused.imdb");
    let run = |face: &str, out: &str| {
        eval_json(
            &two,
            &lips,
            &["--methods", "telea", "--face", face],
            &dir.path().join(out),
        )
    };
    let names = |j: &serde_json::Value| -> Vec<String> {
        j["clips"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["clip"].as_str().unwrap().to_string())
            .collect()
    };
    let psnr = |j: &serde_json::Value, i: usize| {
        j["clips"][i]["methods"]["telea"]["psnr"].as_f64().unwrap()
    };
    let all = run("all", "all");
    assert_eq!(names(&all), ["two.mp4 (face 0)", "two.mp4 (face 1)"]);
    assert!(
        (psnr(&all, 0) - psnr(&all, 1)).abs() > 0.05,
        "two different mouths scored"
    );
    let one = run("1", "one");
    assert_eq!(names(&one), ["two.mp4 (face 1)"]);
    assert_eq!(
        psnr(&one, 0),
        psnr(&all, 1),
        "face 1 alone scores as within all"
    );
    let largest = run("largest", "largest");
    assert_eq!(names(&largest), ["two.mp4"]);
}
