//! Building a tongue database from a capture video and its annotation.

use std::path::{Path, PathBuf};
use std::process::Command;

use innermouth::db::capture::{
    build_tongue_db, parse_annotation, read_annotation, CaptureOptions, CropRect,
};
use innermouth::db::Database;
use innermouth::tongue::procedural::all_group_names;
use innermouth::tongue::segment::{segment, tongue_layer, SegmentParams};
use innermouth::Error;

/// A lossless 241x201 test video: dark cavity, a pink tongue block at the
/// bottom, white teeth at the top, `frames` frames at 30 fps.
fn make_video(dir: &Path, frames: u32) -> PathBuf {
    let path = dir.join("capture.mkv");
    let status = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-f", "lavfi", "-i"])
        .arg(format!(
            "color=c=0x3a1216:s=241x201:r=30,\
             drawbox=x=70:y=100:w=100:h=101:color=0xBE697D:t=fill,\
             drawbox=x=50:y=10:w=140:h=30:color=0xEBE8E1:t=fill,\
             trim=end_frame={frames},format=yuv444p"
        ))
        .args(["-c:v", "ffv1"])
        .arg(&path)
        .status()
        .expect("ffmpeg must be installed for this test");
    assert!(status.success());
    path
}

fn full_annotation(frames_per_group: u32) -> String {
    let mut s = String::from("# group first last\n\n");
    for (k, g) in all_group_names().iter().enumerate() {
        let first = k as u32 * frames_per_group;
        s.push_str(&format!(
            "{g}\t{first} {}  # take {k}\n",
            first + frames_per_group - 1
        ));
    }
    s
}

fn extract(mouth: &innermouth::raster::RgbImage) -> innermouth::raster::RgbaImage {
    tongue_layer(mouth, &segment(mouth, &SegmentParams::default()))
}

#[test]
fn builds_one_layer_per_annotated_frame() {
    let dir = tempfile::tempdir().unwrap();
    let video = make_video(dir.path(), 300);
    let ann = dir.path().join("groups.txt");
    std::fs::write(&ann, full_annotation(2)).unwrap();
    let spans = read_annotation(&ann, &all_group_names()).unwrap();
    assert_eq!(spans.len(), 149);
    let out = dir.path().join("tongue.imdb");
    let mut calls = 0;
    let summary = build_tongue_db(
        &video,
        &spans,
        &out,
        &CaptureOptions {
            person: Some("subject1".into()),
            crop: None,
        },
        extract,
        |_, _| calls += 1,
    )
    .unwrap();
    assert_eq!(summary.entries, 298);
    assert_eq!(calls, 298);
    let db = Database::open(&out).unwrap();
    db.verify().unwrap();
    let stats = db.stats();
    assert_eq!(stats.groups.len(), 149);
    assert_eq!(stats.persons, vec![("subject1".to_string(), 298)]);
    let names = all_group_names();
    for (i, e) in db.entries().iter().enumerate() {
        assert_eq!(e.group.as_deref(), Some(names[i / 2].as_str()));
        assert_eq!(e.group_index, Some(i as u32 % 2));
        assert_eq!(e.source.as_ref().unwrap().frame, i as u32);
        assert_eq!(e.source.as_ref().unwrap().video, "capture.mkv");
    }
    let layer = db.rgba(5).unwrap();
    assert_eq!(layer.get_pixel(120, 160)[3], 255, "tongue kept");
    assert_eq!(layer.get_pixel(120, 25)[3], 0, "teeth removed");
    assert_eq!(layer.get_pixel(10, 60)[3], 0, "cavity removed");
}

#[test]
fn crop_is_checked_and_resized() {
    let dir = tempfile::tempdir().unwrap();
    let video = make_video(dir.path(), 4);
    let names = vec!["D,B(ta)".to_string()];
    let spans = parse_annotation(Path::new("a.txt"), "D,B(ta) 1 2\n", &names).unwrap();
    let out = dir.path().join("t.imdb");
    let opts = CaptureOptions {
        person: None,
        crop: Some(CropRect {
            x: 200,
            y: 0,
            width: 100,
            height: 100,
        }),
    };
    let err = build_tongue_db(&video, &spans, &out, &opts, extract, |_, _| {}).unwrap_err();
    assert!(
        err.to_string().contains("inside the 241x201 frames"),
        "{err}"
    );
    assert!(!out.exists());
    let opts = CaptureOptions {
        person: None,
        crop: Some(CropRect {
            x: 40,
            y: 60,
            width: 160,
            height: 120,
        }),
    };
    build_tongue_db(&video, &spans, &out, &opts, extract, |_, _| {}).unwrap();
    let db = Database::open(&out).unwrap();
    assert_eq!(db.len(), 2);
    assert_eq!(db.entries()[0].person, "capture");
    assert_eq!((db.entries()[0].width, db.entries()[0].height), (241, 201));
}

fn ann_err(text: &str) -> String {
    let err = parse_annotation(Path::new("/x/groups.txt"), text, &all_group_names()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("/x/groups.txt"), "{msg}");
    msg
}

#[test]
fn annotation_errors_name_the_groups() {
    // one group missing
    let full = full_annotation(2);
    let without: String = full
        .lines()
        .filter(|l| !l.starts_with("D,A(je),B(ra)\t"))
        .map(|l| format!("{l}\n"))
        .collect();
    let msg = ann_err(&without);
    assert!(
        msg.contains("1 of the 149 syllable groups are missing: D,A(je),B(ra)"),
        "{msg}"
    );

    // overlap: both groups and ranges named
    let overlapping = full.replace("C(pe),B(ta)\t2 3", "C(pe),B(ta)\t1 3");
    let msg = ann_err(&overlapping);
    assert!(
        msg.contains("C(pe),B(tha)") && msg.contains("C(pe),B(ta)") && msg.contains("overlap"),
        "{msg}"
    );

    // repeated group
    let msg = ann_err(&format!("{full}C(pe),D 900 901\n"));
    assert!(msg.contains("C(pe),D appears twice"), "{msg}");

    // bad lines carry the line number
    let msg = ann_err("\n\nD,A(xe),D 0 3\n");
    assert!(msg.contains("line 3") && msg.contains("D,A(xe),D"), "{msg}");
    let msg = ann_err("D,B(ta) 5\n");
    assert!(msg.contains("line 1") && msg.contains("2 fields"), "{msg}");
    let msg = ann_err("D,B(ta) 5 x\n");
    assert!(msg.contains("\"x\" is not a frame number"), "{msg}");
    let msg = ann_err("D,B(ta) 9 5\n");
    assert!(msg.contains("after last frame"), "{msg}");
    // empty: everything missing, the count says so
    let msg = ann_err("# nothing\n");
    assert!(
        msg.contains("149 of the 149") && msg.contains("and 137 more"),
        "{msg}"
    );
}

#[test]
fn bad_videos_are_clear_errors_and_leave_no_database() {
    let dir = tempfile::tempdir().unwrap();
    let names = vec!["D,B(ta)".to_string()];
    let spans = parse_annotation(Path::new("a.txt"), "D,B(ta) 0 9\n", &names).unwrap();
    let out = dir.path().join("t.imdb");

    let not_video = dir.path().join("notes.mp4");
    std::fs::write(&not_video, "this is not a video").unwrap();
    let err = build_tongue_db(
        &not_video,
        &spans,
        &out,
        &CaptureOptions {
            person: None,
            crop: None,
        },
        extract,
        |_, _| {},
    )
    .unwrap_err();
    assert!(matches!(err, Error::Video { .. }), "{err}");
    assert!(err.to_string().contains("notes.mp4"), "{err}");

    let missing = dir.path().join("missing.mp4");
    let err = build_tongue_db(
        &missing,
        &spans,
        &out,
        &CaptureOptions {
            person: None,
            crop: None,
        },
        extract,
        |_, _| {},
    )
    .unwrap_err();
    assert!(err.to_string().contains("missing.mp4"), "{err}");

    // the annotation runs past the end of a 5-frame video
    let video = make_video(dir.path(), 5);
    let err = build_tongue_db(
        &video,
        &spans,
        &out,
        &CaptureOptions {
            person: None,
            crop: None,
        },
        extract,
        |_, _| {},
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("D,B(ta)") && msg.contains("ends after 5 frames"),
        "{msg}"
    );
    assert!(!out.exists());
    // only the inputs remain: no temporary file either
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}
