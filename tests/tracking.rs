//! Tracking a real clip: the tracked landmarks must agree with a fresh
//! detection + fit on every frame, while the detector runs rarely.

mod common;

use innermouth::face::{DlibLandmarks, FaceTracker, FitSource, LandmarkDetector, TrackerConfig};
use innermouth::raster::RgbImage;
use innermouth::video::{self, FrameRate};

#[test]
fn tracked_landmarks_match_per_frame_detection() {
    let Some(clip) = common::shared("data/talking/hdtf_wda_markey.mp4") else {
        return;
    };
    let mut reference = DlibLandmarks::new(None).unwrap();
    let mut tracker = FaceTracker::new(DlibLandmarks::new(None).unwrap(), TrackerConfig::default());
    let mut src = video::open(&clip, FrameRate::new(25, 1)).unwrap();
    let mut frame = RgbImage::new(1, 1);
    let (mut n, mut detected, mut sum, mut worst) = (0, 0, 0.0f64, 0.0f64);
    while n < 120 && src.read_frame(&mut frame).unwrap() {
        let t = tracker.next_frame(&frame).expect("face in every frame");
        if t.source == FitSource::Detected {
            detected += 1;
        }
        let b = reference.detect(&frame)[0];
        let r = reference.fit(&frame, &b);
        // Mouth points: what the filter depends on.
        let d: f64 = (48..68)
            .map(|i| t.face.landmarks.get(i).distance(r.get(i)) as f64)
            .sum::<f64>()
            / 20.0;
        sum += d;
        worst = worst.max(d);
        n += 1;
    }
    let mean = sum / n as f64;
    eprintln!(
        "{n} frames, {detected} detected, mouth deviation mean {mean:.2} px, worst {worst:.2} px"
    );
    assert_eq!(n, 120);
    assert!(detected <= 4, "detector ran on {detected} frames");
    assert!(mean < 1.5 && worst < 4.0, "mean {mean}, worst {worst}");
}

#[test]
fn smoothing_reduces_jitter_without_lagging() {
    let Some(clip) = common::shared("data/talking/hdtf_rd_radio2.mp4") else {
        return;
    };
    let run = |smooth: bool| {
        let cfg = TrackerConfig {
            smoothing: smooth.then(Default::default),
            ..TrackerConfig::default()
        };
        let mut tracker = FaceTracker::new(DlibLandmarks::new(None).unwrap(), cfg);
        let mut src = video::open(&clip, FrameRate::new(25, 1)).unwrap();
        let mut frame = RgbImage::new(1, 1);
        let mut tracks = Vec::new();
        while tracks.len() < 100 && src.read_frame(&mut frame).unwrap() {
            tracks.push(tracker.next_frame(&frame).unwrap().face.landmarks);
        }
        tracks
    };
    let raw = run(false);
    let smooth = run(true);
    // Jitter: second difference of the stable nose-bridge points.
    let jitter = |t: &[innermouth::face::Landmarks]| {
        t.windows(3)
            .map(|w| {
                (27..31)
                    .map(|i| {
                        let a = w[0].get(i);
                        let b = w[1].get(i);
                        let c = w[2].get(i);
                        ((a.x - 2.0 * b.x + c.x).abs() + (a.y - 2.0 * b.y + c.y).abs()) as f64
                    })
                    .sum::<f64>()
            })
            .sum::<f64>()
    };
    let (jr, js) = (jitter(&raw), jitter(&smooth));
    // Lag: the mouth opening follows the raw one closely.
    let lag: f64 = raw
        .iter()
        .zip(&smooth)
        .map(|(r, s)| (r.inner_opening() - s.inner_opening()).abs() as f64)
        .sum::<f64>()
        / raw.len() as f64;
    eprintln!("jitter raw {jr:.1} smoothed {js:.1}; mean opening difference {lag:.2} px");
    assert!(js < 0.85 * jr, "smoothing removed too little jitter");
    assert!(lag < 2.0, "smoothing lags the mouth opening");
}

#[test]
fn the_many_face_tracker_follows_one_face_as_the_one_face_tracker_does() {
    use innermouth::face::MultiFaceTracker;
    let Some(clip) = common::shared("data/talking/hdtf_wda_markey.mp4") else {
        return;
    };
    let config = TrackerConfig {
        redetect_every: 25,
        ..TrackerConfig::default()
    };
    let mut one = FaceTracker::new(DlibLandmarks::new(None).unwrap(), config.clone());
    let mut many = MultiFaceTracker::new(DlibLandmarks::new(None).unwrap(), config);
    let mut src = video::open(&clip, FrameRate::new(25, 1)).unwrap();
    let mut frame = RgbImage::new(1, 1);
    let mut n = 0;
    while n < 80 && src.read_frame(&mut frame).unwrap() {
        let a = one.next_frame(&frame);
        let faces = many.next_frame(&frame);
        assert_eq!(faces.len(), 1, "frame {n}");
        assert_eq!(faces[0].id.0, 0, "frame {n}");
        assert_eq!(a, Some(faces[0].tracked), "frame {n}");
        n += 1;
    }
    assert_eq!(n, 80);
}
