//! Building a lip database from real speech video (shared/data/talking).

mod common;

use std::process::Command;

use innermouth::db::lips::{build_lip_db, LipBuildOptions, LipSource};
use innermouth::db::{Database, LayerKind};
use innermouth::face::DlibLandmarks;

fn detector() -> Option<DlibLandmarks> {
    common::landmarks()
}

#[test]
fn lip_database_from_two_people() {
    let (Some(a), Some(b)) = (
        common::shared("data/talking/hdtf_wda_ocasiocortez.mp4"),
        common::shared("data/talking/vr_face5_woman_glasses.mp4"),
    ) else {
        return;
    };
    let Some(det) = detector() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lips.imdb");
    let sources = vec![
        LipSource {
            video: a,
            person: "ocasio-cortez".into(),
        },
        LipSource {
            video: b,
            person: "mcguinness".into(),
        },
    ];
    let opts = LipBuildOptions::default();
    let mut calls = 0u64;
    let report = build_lip_db(&sources, &out, &opts, det, |_, _, _| calls += 1).unwrap();
    assert_eq!(report.videos.len(), 2);
    for r in &report.videos {
        assert_eq!(
            r.frames,
            r.kept + r.no_face + r.blurred + r.duplicates,
            "{r:?}"
        );
        assert!(r.kept as f64 > 0.5 * r.frames as f64, "{r:?}");
    }
    assert_eq!(calls, report.videos.iter().map(|r| r.frames).sum::<u64>());
    let db = Database::open(&out).unwrap();
    db.verify().unwrap();
    assert_eq!(
        db.len() as u64,
        report.videos.iter().map(|r| r.kept).sum::<u64>()
    );
    let stats = db.stats();
    assert_eq!(stats.persons.len(), 2);
    for e in db.entries() {
        assert_eq!(e.kind, LayerKind::LipRgb);
        assert_eq!((e.width, e.height), (241, 201));
        assert_eq!(e.landmarks.len(), 68);
        // normalised: eye line level, eye distance at the working scale,
        // mouth centred
        let eye = |r: std::ops::Range<usize>| {
            let n = r.len() as f32;
            let (x, y) = e.landmarks[r]
                .iter()
                .fold((0.0, 0.0), |(x, y), p| (x + p.x, y + p.y));
            (x / n, y / n)
        };
        let (re, le) = (eye(36..42), eye(42..48));
        assert!((re.1 - le.1).abs() < 0.05, "{re:?} {le:?}");
        let d = (le.0 - re.0).hypot(le.1 - re.1);
        assert!((d - opts.eye_distance).abs() < 0.05, "{d}");
        // the mouth corners' midpoint at the crop centre
        let (l, r) = (e.landmarks[48], e.landmarks[54]);
        let (mx, my) = ((l.x + r.x) / 2.0, (l.y + r.y) / 2.0);
        assert!(
            (mx - 120.0).abs() < 0.05 && (my - 100.0).abs() < 0.05,
            "{mx} {my}"
        );
        assert!(e.source.as_ref().unwrap().video.ends_with(".mp4"));
    }
}

#[test]
fn person_without_frames_and_bad_videos_leave_no_database() {
    let Some(good) = common::shared("data/talking/vr_face5_woman_glasses.mp4") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // a video with no face at all
    let blank = dir.path().join("blank.mkv");
    let ok = Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-y",
            "-f",
            "lavfi",
            "-i",
            "testsrc=s=320x240:r=25:d=1",
            "-c:v",
            "ffv1",
        ])
        .arg(&blank)
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let out = dir.path().join("lips.imdb");
    let Some(det) = detector() else { return };
    let sources = vec![
        LipSource {
            video: good.clone(),
            person: "mcguinness".into(),
        },
        LipSource {
            video: blank.clone(),
            person: "nobody".into(),
        },
    ];
    let err = build_lip_db(
        &sources,
        &out,
        &LipBuildOptions::default(),
        det,
        |_, _, _| {},
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("person \"nobody\" has no usable frame") && msg.contains("25 without a face"),
        "{msg}"
    );
    assert!(!out.exists());

    // an unreadable video fails before any work
    let junk = dir.path().join("junk.mp4");
    std::fs::write(&junk, b"not a video").unwrap();
    let sources = vec![LipSource {
        video: junk,
        person: "x".into(),
    }];
    let err = build_lip_db(
        &sources,
        &out,
        &LipBuildOptions::default(),
        detector().unwrap(),
        |_, _, _| {},
    )
    .unwrap_err();
    assert!(err.to_string().contains("junk.mp4"), "{err}");
    assert!(!out.exists());
    // nothing but the inputs is left
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}
