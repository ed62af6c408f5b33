//! Video in and out through the real ffmpeg.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use innermouth::raster::RgbImage;
use innermouth::video::{self, ffmpeg::probe, FrameRate};

/// A test clip made by ffmpeg's own test source (no shared data needed).
fn make_clip(dir: &Path, name: &str, size: &str, rate: &str, frames: u32, audio: bool) -> PathBuf {
    let out = dir.join(name);
    let mut cmd = Command::new("ffmpeg");
    cmd.args(["-v", "error", "-y", "-f", "lavfi", "-i"])
        .arg(format!("testsrc=size={size}:rate={rate}"));
    if audio {
        cmd.args(["-f", "lavfi", "-i", "sine=frequency=440:sample_rate=16000"]);
        cmd.args(["-c:a", "aac", "-shortest"]);
    }
    // Odd sizes cannot be 4:2:0: store those losslessly in 4:4:4.
    let odd = size.split('x').any(|n| n.parse::<u32>().unwrap() % 2 == 1);
    let codec: &[&str] = if odd {
        &["-c:v", "ffv1", "-pix_fmt", "yuv444p"]
    } else {
        &["-pix_fmt", "yuv420p"]
    };
    let st = cmd
        .args(["-frames:v", &frames.to_string()])
        .args(codec)
        .arg(&out)
        .status()
        .expect("ffmpeg is installed (apt-get install ffmpeg)");
    assert!(st.success());
    out
}

fn count_frames(path: &Path) -> u64 {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
        .arg(path)
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
}

fn decode_all(path: &Path) -> (video::VideoInfo, Vec<RgbImage>) {
    let mut src = video::open(path, FrameRate::new(25, 1)).unwrap();
    let info = src.info().clone();
    let mut frames = Vec::new();
    let mut f = RgbImage::new(1, 1);
    while src.read_frame(&mut f).unwrap() {
        frames.push(f.clone());
    }
    (info, frames)
}

#[test]
fn round_trip_keeps_rate_count_and_audio() {
    let dir = tempfile::tempdir().unwrap();
    let clip = make_clip(dir.path(), "in.mp4", "64x48", "30000/1001", 37, true);
    let (info, frames) = decode_all(&clip);
    assert_eq!((info.width, info.height), (64, 48));
    assert_eq!(info.rate, FrameRate::new(30000, 1001));
    assert_eq!(frames.len(), 37);
    assert_eq!(info.audio_codec.as_deref(), Some("aac"));

    let out = dir.path().join("out.mp4");
    let mut sink = video::create_sink(&out, 64, 48, info.rate, Some(&info)).unwrap();
    for f in &frames {
        sink.write_frame(f).unwrap();
    }
    sink.finish().unwrap();
    let o = probe(&out).unwrap();
    assert_eq!(o.rate, FrameRate::new(30000, 1001));
    assert_eq!(o.audio_codec.as_deref(), Some("aac"));
    assert_eq!(count_frames(&out), 37);
    // Pixels survive H.264 at CRF 18 closely.
    let (_, back) = decode_all(&out);
    let diff: f64 = frames[10]
        .as_raw()
        .iter()
        .zip(back[10].as_raw())
        .map(|(a, b)| (*a as f64 - *b as f64).abs())
        .sum::<f64>()
        / frames[10].as_raw().len() as f64;
    assert!(diff < 6.0, "mean abs difference after re-encoding {diff}");
}

#[test]
fn odd_sizes_and_png_sequences() {
    let dir = tempfile::tempdir().unwrap();
    let clip = make_clip(dir.path(), "odd.mkv", "241x201", "25", 5, false);
    let (info, frames) = decode_all(&clip);
    assert_eq!((info.width, info.height, frames.len()), (241, 201, 5));
    // PNG sequence out, and back in as a folder: pixel exact.
    let seq = dir.path().join("seq");
    let mut sink = video::create_sink(&seq, 241, 201, info.rate, None).unwrap();
    for f in &frames {
        sink.write_frame(f).unwrap();
    }
    sink.finish().unwrap();
    let (sinfo, back) = decode_all(&seq);
    assert_eq!(sinfo.frames, Some(5));
    assert_eq!(back, frames);
    // H.264 of an odd size is padded to even, every frame kept.
    let mp4 = dir.path().join("odd.mp4");
    let mut sink = video::create_sink(&mp4, 241, 201, info.rate, None).unwrap();
    for f in &frames {
        sink.write_frame(f).unwrap();
    }
    sink.finish().unwrap();
    assert_eq!(count_frames(&mp4), 5);
}

#[test]
fn unfinished_output_leaves_nothing_under_the_final_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never.mp4");
    {
        let mut sink = video::create_sink(&out, 32, 32, FrameRate::new(25, 1), None).unwrap();
        sink.write_frame(&RgbImage::new(32, 32)).unwrap();
        // dropped without finish(): as on an error or Ctrl-C
    }
    assert!(!out.exists());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    // A wrong-size frame is an error, not a corrupt file.
    let mut sink = video::create_sink(&out, 32, 32, FrameRate::new(25, 1), None).unwrap();
    let err = sink.write_frame(&RgbImage::new(30, 32)).unwrap_err();
    assert!(err.to_string().contains("30x32"), "{err}");
}

#[test]
fn corrupt_and_truncated_inputs_name_the_file_and_quote_ffmpeg() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.mp4");
    std::fs::write(&junk, b"this is not a video at all, just some bytes").unwrap();
    let err = video::open(&junk, FrameRate::new(25, 1))
        .unwrap_err()
        .to_string();
    assert!(err.contains("junk.mp4"), "{err}");
    assert!(
        err.contains("Invalid data") || err.contains("invalid"),
        "{err}"
    );

    let clip = make_clip(dir.path(), "whole.mp4", "64x48", "25", 50, false);
    let bytes = std::fs::read(&clip).unwrap();
    let cut = dir.path().join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let result = (|| -> innermouth::Result<u64> {
        let mut src = video::open(&cut, FrameRate::new(25, 1))?;
        let mut f = RgbImage::new(1, 1);
        let mut n = 0;
        while src.read_frame(&mut f)? {
            n += 1;
        }
        Ok(n)
    })();
    let err = result
        .expect_err("a half file must not decode silently")
        .to_string();
    assert!(err.contains("cut.mp4"), "{err}");

    let missing = video::open(Path::new("/nonexistent/clip.mp4"), FrameRate::new(25, 1));
    assert!(missing
        .unwrap_err()
        .to_string()
        .contains("/nonexistent/clip.mp4"));
}

#[test]
fn real_clip_decodes_every_frame() {
    let Some(clip) = common::shared("data/talking/hdtf_rd_radio2.mp4") else {
        return;
    };
    let mut src = video::open(&clip, FrameRate::new(25, 1)).unwrap();
    let info = src.info().clone();
    assert_eq!(
        (info.width, info.height, info.rate),
        (512, 512, FrameRate::new(25, 1))
    );
    let mut f = RgbImage::new(1, 1);
    let mut n = 0;
    while src.read_frame(&mut f).unwrap() {
        n += 1;
    }
    assert_eq!(n, 200);
    // GRID: MPEG-1 with MP2 audio, stream-copied into MP4.
    let Some(grid) = common::shared("data/talking/grid_s2_swwp2s.mpg") else {
        return;
    };
    let (ginfo, frames) = decode_all(&grid);
    assert_eq!(ginfo.audio_codec.as_deref(), Some("mp2"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grid.mp4");
    let mut sink =
        video::create_sink(&out, ginfo.width, ginfo.height, ginfo.rate, Some(&ginfo)).unwrap();
    for fr in &frames {
        sink.write_frame(fr).unwrap();
    }
    sink.finish().unwrap();
    assert_eq!(count_frames(&out), frames.len() as u64);
    assert!(probe(&out).unwrap().audio_codec.is_some());
}

/// Without ffprobe (pip's `imageio-ffmpeg` ships only ffmpeg), files are
/// probed from `ffmpeg -i`'s listing: it must agree with ffprobe on every
/// kind of input, and a whole `apply` must run with `$INNERMOUTH_FFMPEG`
/// naming an ffmpeg that has no ffprobe beside it.
#[test]
fn ffmpeg_alone_probes_as_ffprobe_does_and_runs_the_filter() {
    use innermouth::video::ffmpeg::probe_with_ffmpeg;
    let dir = tempfile::tempdir().unwrap();
    let mut clips = vec![
        make_clip(dir.path(), "ntsc.mp4", "64x48", "30000/1001", 45, true),
        make_clip(dir.path(), "odd.mkv", "33x17", "24", 10, false),
        make_clip(dir.path(), "pal.mp4", "96x64", "25", 30, false),
    ];
    // A quarter turn in the display matrix.
    let turned = dir.path().join("turned.mp4");
    common::ffmpeg(&[
        "-i",
        &clips[2].to_string_lossy(),
        "-c",
        "copy",
        "-metadata:s:v:0",
        "rotate=90",
        &turned.to_string_lossy(),
    ]);
    clips.push(turned);
    for name in [
        "hdtf_rd_radio2.mp4",
        "vr_face2_man_map.mp4",
        "fgnet_franck.mp4",
    ] {
        if let Some(p) = common::shared(&format!("data/talking/{name}")) {
            clips.push(p);
        }
    }
    for clip in &clips {
        let a = probe(clip).unwrap();
        let b = probe_with_ffmpeg(clip).unwrap();
        let name = clip.display();
        assert_eq!((a.width, a.height), (b.width, b.height), "{name}");
        assert_eq!(a.rate, b.rate, "{name}");
        assert_eq!(a.audio_codec, b.audio_codec, "{name}");
        let (fa, fb) = (a.frames.unwrap() as i64, b.frames.unwrap() as i64);
        assert!(
            (fa - fb).abs() <= 2,
            "{name}: {fa} frames by ffprobe, {fb} from the listing"
        );
    }
    let bad = dir.path().join("bad.mp4");
    std::fs::write(&bad, b"not a video at all").unwrap();
    let e = probe_with_ffmpeg(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.mp4") && e.contains("ffmpeg cannot read it"),
        "{e}"
    );

    // The whole filter with that ffmpeg alone.
    let (Some(clip), Some(teeth)) = (
        common::shared("data/talking/hdtf_rd_radio2.mp4"),
        common::shared("data/teeth/lacamoire_smile.jpg"),
    ) else {
        return;
    };
    let lone = dir.path().join("lone");
    std::fs::create_dir(&lone).unwrap();
    let system =
        String::from_utf8(Command::new("which").arg("ffmpeg").output().unwrap().stdout).unwrap();
    std::os::unix::fs::symlink(system.trim(), lone.join("ffmpeg")).unwrap();
    let short = dir.path().join("short.mp4");
    common::ffmpeg(&[
        "-i",
        &clip.to_string_lossy(),
        "-t",
        "1",
        &short.to_string_lossy(),
    ]);
    let out = dir.path().join("out.mp4");
    let run = {
        use assert_cmd::prelude::*;
        Command::cargo_bin("innermouth")
            .unwrap()
            .env("INNERMOUTH_FFMPEG", lone.join("ffmpeg"))
            .args(["apply", "--video"])
            .arg(&short)
            .arg("--teeth")
            .arg(&teeth)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("wrote") && err.contains("25 frames"), "{err}");
    let info = probe(&out).unwrap();
    assert_eq!((info.width, info.height, info.frames), (512, 512, Some(25)));
    assert_eq!(
        info.audio_codec.as_deref(),
        Some("aac"),
        "the audio is kept"
    );
}
