//! The frame filter of the library API gives `apply`'s frames: a program
//! that feeds it a clip's decoded frames gets what `innermouth apply`
//! writes for that clip, whether the teeth are anchored on the video
//! beforehand or on the frames handed over first.

mod common;

use std::path::Path;

use innermouth::pipeline::apply::{self, ApplyJob};
use innermouth::pipeline::frame_filter::{Anchoring, FilterInputs, FrameFilter};
use innermouth::pipeline::settings::Preset;
use innermouth::raster::RgbImage;
use innermouth::timing::{self, Format};

const FRAMES: usize = 30;

/// The first `frames` frames of `clip`, without audio, as `dir/short.mp4`.
fn first_frames(clip: &Path, frames: usize, dir: &Path) -> std::path::PathBuf {
    let short = dir.join("short.mp4");
    common::ffmpeg(&[
        "-i",
        clip.to_str().unwrap(),
        "-frames:v",
        &frames.to_string(),
        "-an",
        short.to_str().unwrap(),
    ]);
    short
}

fn pngs_of(dir: &Path) -> Vec<RgbImage> {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .expect("output folder")
        .map(|e| e.expect("entry").path())
        .collect();
    names.sort();
    names
        .iter()
        .map(|p| innermouth::raster::read_rgb(p).expect("png"))
        .collect()
}

#[test]
fn the_frame_filter_gives_applys_frames() {
    let (Some(clip), Some(timing_file), Some(teeth), Some(lip_source)) = (
        common::shared("data/talking/sty_li.mp4"),
        common::shared("data/talking/sty_li.phonemes.json"),
        common::shared("data/teeth/lacamoire_smile.jpg"),
        common::shared("data/talking/vr_face1_man_suit.mp4"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let short = first_frames(&clip, FRAMES, dir.path());
    let lips = dir.path().join("lips.imdb");
    common::lip_db(&lip_source, "vr1", &lips);
    let out = dir.path().join("applied");
    let job = ApplyJob::new(&short, &out)
        .teeth(&teeth)
        .lips(&lips)
        .timing(&timing_file)
        .settings(Preset::Improved.settings());
    let report = apply::run(&job, &mut |_| {}).expect("apply");
    assert_eq!(report.frames, FRAMES as u64);
    assert!(
        report.teeth_frames > 0 && report.tongue_frames > 0,
        "{report:?}"
    );
    let applied = pngs_of(&out);
    let input = common::frames(&short);
    assert_eq!(applied.len(), input.len());

    let timeline = timing::load(&timing_file, Format::Auto, 25.0).unwrap();
    let base = FilterInputs::default()
        .teeth(&teeth)
        .lips(&lips)
        .timeline(timeline);
    let settings = Preset::Improved.settings();
    // The stream's frame rate, as apply takes it from the video: the
    // landmark smoothing depends on it.
    let fps = innermouth::video::open(&short, innermouth::video::FrameRate::new(25, 1))
        .unwrap()
        .info()
        .rate
        .fps();

    // Anchored on the video when opened, as apply is.
    let inputs = base.clone().anchoring(Anchoring::Video {
        path: short.clone(),
        reference_frame: None,
    });
    let mut filter = FrameFilter::open(&inputs, &settings, fps, Some(FRAMES as u64)).unwrap();
    // Anchored on frames handed over first (a stream's caller).
    let mut streamed = FrameFilter::open(&base, &settings, fps, Some(FRAMES as u64)).unwrap();
    let how = streamed
        .anchor_on_frames(&input, None, Path::new("the first frames"))
        .unwrap();
    assert!(how.is_some_and(|h| h.contains("teeth reference")));
    let mut changed = 0;
    for (k, (frame, want)) in input.iter().zip(&applied).enumerate() {
        for (name, f) in [
            ("opened on the video", &mut filter),
            ("streamed", &mut streamed),
        ] {
            let mut got = frame.clone();
            f.process(&mut got).unwrap();
            assert!(
                got == *want,
                "frame {k} of the filter {name} differs from apply's"
            );
        }
        changed += usize::from(want != frame);
    }
    assert!(changed > FRAMES / 2, "the filter changed {changed} frames");
    assert_eq!(filter.frames(), FRAMES as u64);
}

#[test]
fn anchors_measured_as_frames_come_settle_on_the_closed_mouth() {
    let (Some(clip), Some(teeth)) = (
        common::shared("data/talking/hdtf_wda_menendez.mp4"),
        common::shared("data/teeth/lacamoire_smile.jpg"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let short = first_frames(&clip, 60, dir.path());
    let frames = common::frames(&short);
    let inputs = FilterInputs::default().teeth(&teeth);
    let settings = Preset::Improved.settings();
    let mut ahead = FrameFilter::open(
        &inputs.clone().anchoring(Anchoring::Video {
            path: short.clone(),
            reference_frame: None,
        }),
        &settings,
        25.0,
        None,
    )
    .unwrap();
    let mut streaming = FrameFilter::open(&inputs, &settings, 25.0, None).unwrap();
    let (mut last_difference, mut teeth) = (f64::NAN, 0);
    for f in &frames {
        let (mut a, mut b) = (f.clone(), f.clone());
        ahead.process(&mut a).unwrap();
        teeth += usize::from(streaming.process(&mut b).unwrap().teeth);
        let sum: u64 = a
            .as_raw()
            .iter()
            .zip(b.as_raw())
            .map(|(&x, &y)| u64::from(x.abs_diff(y)))
            .sum();
        last_difference = sum as f64 / a.as_raw().len() as f64;
    }
    assert!(teeth > 0, "the streaming filter inserted teeth");
    // Once every frame has been seen, both anchor on the same closed-mouth
    // frames; only the light's smoothing over time remembers the earlier
    // placements.
    assert!(
        last_difference < 0.05,
        "the last frames differ by {last_difference} levels on average"
    );
}
