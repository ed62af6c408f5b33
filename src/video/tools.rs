//! Where `ffmpeg` and `ffprobe` come from, and probing with `ffmpeg` alone.
//!
//! Video goes through ffmpeg child processes ([`super::ffmpeg`]). A machine
//! with the Debian package has both programs on the `PATH`. A machine where
//! only pip ran has neither: the PyPI package `imageio-ffmpeg` ships one
//! `ffmpeg` binary and no `ffprobe`. So the programs are looked up in this
//! order, at each use (a few file checks, next to starting a process):
//!
//! 1. the path given to [`set_ffmpeg`] (the command line's `--ffmpeg`);
//! 2. the environment variable [`FFMPEG_ENV`] (the Python package sets it
//!    to `imageio-ffmpeg`'s binary when the system has no ffmpeg);
//! 3. `ffmpeg` and `ffprobe` on the `PATH`.
//!
//! With 1 or 2, `ffprobe` is the one beside that `ffmpeg` when there is one
//! (never the system's: the two come from one build). Without an `ffprobe`,
//! [`probe_with_ffmpeg`] reads the same facts from `ffmpeg -i`'s stream
//! listing.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::RwLock;

use super::{FrameRate, VideoInfo};

/// The environment variable naming the `ffmpeg` binary to use.
pub const FFMPEG_ENV: &str = "INNERMOUTH_FFMPEG";

static CHOSEN: RwLock<Option<PathBuf>> = RwLock::new(None);

/// Uses the `ffmpeg` binary at `path` from now on, before the environment
/// and the `PATH` (None: back to those).
pub fn set_ffmpeg(path: Option<PathBuf>) {
    *CHOSEN.write().unwrap_or_else(|e| e.into_inner()) = path;
}

/// The two programs, and where they were found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tools {
    /// The `ffmpeg` to run (the bare name when none was found, so that
    /// starting it fails with the missing-program error).
    pub ffmpeg: PathBuf,
    /// The `ffprobe` to run, if there is one.
    pub ffprobe: Option<PathBuf>,
}

/// The programs in use now (see the module docs for the order).
#[must_use]
pub fn tools() -> Tools {
    let chosen = CHOSEN.read().unwrap_or_else(|e| e.into_inner()).clone();
    resolve(
        chosen,
        std::env::var_os(FFMPEG_ENV),
        std::env::var_os("PATH"),
    )
}

/// The `ffmpeg` in use now.
#[must_use]
pub fn ffmpeg() -> PathBuf {
    tools().ffmpeg
}

/// The lookup itself, on given values of the setting, the environment
/// variable and `PATH`.
fn resolve(chosen: Option<PathBuf>, env: Option<OsString>, path: Option<OsString>) -> Tools {
    let explicit = chosen.or_else(|| env.filter(|v| !v.is_empty()).map(PathBuf::from));
    if let Some(ffmpeg) = explicit {
        let name = if ffmpeg.extension().is_some_and(|e| e == "exe") {
            "ffprobe.exe"
        } else {
            "ffprobe"
        };
        let ffprobe = ffmpeg
            .parent()
            .map(|d| d.join(name))
            .filter(|p| p.is_file());
        return Tools { ffmpeg, ffprobe };
    }
    let on_path = |name: &str| -> Option<PathBuf> {
        std::env::split_paths(path.as_ref()?)
            .map(|d| d.join(name))
            .find(|p| p.is_file())
    };
    Tools {
        ffmpeg: on_path("ffmpeg").unwrap_or_else(|| PathBuf::from("ffmpeg")),
        ffprobe: on_path("ffprobe"),
    }
}

/// What `ffmpeg -i` said about a file, read from its stream listing: the
/// first video stream's size (turned for a quarter-turn display rotation),
/// frame rate and the frame count from the duration, and the first audio
/// stream's codec. `Err` with a reason when the listing has no video
/// stream or no usable size or rate.
pub fn parse_stream_listing(path: &Path, listing: &str) -> Result<VideoInfo, String> {
    let mut lines = listing.lines().peekable();
    let mut duration: Option<f64> = None;
    let mut video: Option<(u32, u32, Option<FrameRate>)> = None;
    let mut turned = false;
    while let Some(line) = lines.next() {
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("Duration: ") {
            duration = rest.split(',').next().and_then(parse_clock);
        } else if t.starts_with("Stream #") {
            if let Some(v) = t.split_once(": Video: ").map(|x| x.1) {
                if video.is_some() {
                    continue;
                }
                video = Some(video_line(v));
                // The stream's own lines (metadata, side data) follow it.
                while let Some(next) = lines.peek() {
                    let n = next.trim();
                    if n.starts_with("Stream #") || !next.starts_with("    ") {
                        break;
                    }
                    if let Some(deg) = n
                        .strip_prefix("displaymatrix: rotation of ")
                        .and_then(|r| r.split_whitespace().next())
                        .and_then(|d| d.parse::<f64>().ok())
                        .or_else(|| {
                            let (k, v) = n.split_once(':')?;
                            (k.trim() == "rotate").then(|| v.trim().parse().ok())?
                        })
                    {
                        turned = (deg.abs().round() as i64 / 90) % 2 == 1;
                    }
                    lines.next();
                }
            }
        }
    }
    let audio_codec = audio_codec_in(listing);
    let Some((width, height, rate)) = video else {
        return Err("no video stream".into());
    };
    if width == 0 || height == 0 {
        return Err("video stream has no frame size".into());
    }
    let rate = rate.ok_or("no frame rate")?;
    let (width, height) = if turned {
        (height, width)
    } else {
        (width, height)
    };
    Ok(VideoInfo {
        path: path.to_path_buf(),
        width,
        height,
        rate,
        frames: duration
            .map(|d| (d * rate.fps()).round() as u64)
            .filter(|&n| n > 0),
        audio_codec,
    })
}

/// The codec of the first audio stream of an `ffmpeg -i` listing (None:
/// the file has no audio stream).
pub(super) fn audio_codec_in(listing: &str) -> Option<String> {
    listing.lines().find_map(|l| {
        let t = l.trim();
        let a = t.strip_prefix("Stream #")?.split_once(": Audio: ")?.1;
        Some(
            a.split_whitespace()
                .next()?
                .trim_end_matches(',')
                .to_string(),
        )
    })
}

/// `HH:MM:SS.ss` in seconds (`N/A`: None).
fn parse_clock(s: &str) -> Option<f64> {
    let mut parts = s.trim().split(':');
    let h: f64 = parts.next()?.parse().ok()?;
    let m: f64 = parts.next()?.parse().ok()?;
    let sec: f64 = parts.next()?.parse().ok()?;
    Some(h * 3600.0 + m * 60.0 + sec)
}

/// Size and rate from the part of a stream line after `Video: `. Its
/// comma-separated fields hold `WxH [SAR ..]` and `N fps`.
fn video_line(v: &str) -> (u32, u32, Option<FrameRate>) {
    let mut size = (0, 0);
    let mut rate = None;
    for field in v.split(", ") {
        let field = field.trim();
        let first = field.split_whitespace().next().unwrap_or("");
        if size == (0, 0) {
            if let Some((w, h)) = first.split_once('x') {
                if let (Ok(w), Ok(h)) = (w.parse::<u32>(), h.parse::<u32>()) {
                    if w > 0 {
                        size = (w, h);
                        continue;
                    }
                }
            }
        }
        if let Some(fps) = field.strip_suffix(" fps") {
            rate = listed_rate(fps.trim());
        }
    }
    (size.0, size.1, rate)
}

/// ffmpeg lists rates rounded to two decimals: the NTSC rates come back
/// as their exact fractions.
fn listed_rate(s: &str) -> Option<FrameRate> {
    let f: f64 = s.parse().ok()?;
    for base in [24u32, 30, 48, 60, 120] {
        let ntsc = f64::from(base * 1000) / 1001.0;
        if (f - ntsc).abs() < 0.006 {
            return Some(FrameRate::new(base * 1000, 1001));
        }
    }
    if f <= 0.0 {
        None
    } else {
        FrameRate::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HDTF: &str = "Input #0, mov,mp4,m4a,3gp,3g2,mj2, from 'hdtf_rd_radio2.mp4':
  Metadata:
    major_brand     : isom
    encoder         : Lavf58.29.100
  Duration: 00:00:08.06, start: 0.000000, bitrate: 3336 kb/s
  Stream #0:0[0x1](und): Video: mpeg4 (Simple Profile) (mp4v / 0x7634706D), yuv420p, 512x512 [SAR 1:1 DAR 1:1], 3270 kb/s, 25 fps, 25 tbr, 12800 tbn (default)
    Metadata:
      handler_name    : VideoHandler
  Stream #0:1[0x2](und): Audio: aac (LC) (mp4a / 0x6134706D), 16000 Hz, stereo, fltp, 87 kb/s (default)
    Metadata:
      handler_name    : SoundHandler
At least one output file must be specified";

    const ROTATED: &str = "Input #0, mov,mp4,m4a,3gp,3g2,mj2, from 'rot.mp4':
  Duration: 00:00:01.00, start: 0.000000, bitrate: 90 kb/s
  Stream #0:0[0x1](und): Video: h264 (High 4:4:4 Predictive) (avc1 / 0x31637661), yuv444p(progressive), 64x48 [SAR 1:1 DAR 4:3], 82 kb/s, 29.97 fps, 29.97 tbr, 30k tbn (default)
    Metadata:
      vendor_id       : [0][0][0][0]
    Side data:
      displaymatrix: rotation of -90.00 degrees
At least one output file must be specified";

    #[test]
    fn the_listing_gives_size_rate_frames_and_audio() {
        let i = parse_stream_listing(Path::new("a.mp4"), HDTF).unwrap();
        assert_eq!((i.width, i.height), (512, 512));
        assert_eq!(i.rate, FrameRate::new(25, 1));
        assert_eq!(i.frames, Some(202));
        assert_eq!(i.audio_codec.as_deref(), Some("aac"));
        let r = parse_stream_listing(Path::new("r.mp4"), ROTATED).unwrap();
        assert_eq!((r.width, r.height), (48, 64), "turned upright");
        assert_eq!(r.rate, FrameRate::new(30000, 1001));
        assert_eq!(r.frames, Some(30));
        assert_eq!(r.audio_codec, None);
    }

    #[test]
    fn a_listing_without_video_is_refused() {
        let audio_only = "Input #0, wav, from 'a.wav':
  Duration: 00:00:02.00, bitrate: 256 kb/s
  Stream #0:0: Audio: pcm_s16le ([1][0][0][0] / 0x0001), 16000 Hz, 1 channels, s16, 256 kb/s";
        assert_eq!(
            parse_stream_listing(Path::new("a.wav"), audio_only).unwrap_err(),
            "no video stream"
        );
        let garbage = "x.mp4: Invalid data found when processing input";
        assert!(parse_stream_listing(Path::new("x.mp4"), garbage).is_err());
    }

    #[test]
    fn the_programs_come_from_the_setting_then_the_environment_then_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let mk = |sub: &str, names: &[&str]| {
            let d = dir.path().join(sub);
            std::fs::create_dir_all(&d).unwrap();
            for n in names {
                std::fs::write(d.join(n), b"").unwrap();
            }
            d
        };
        let system = mk("usr", &["ffmpeg", "ffprobe"]);
        let pip = mk("pip", &["ffmpeg-linux64-v4.2.2"]);
        let pair = mk("pair", &["ffmpeg", "ffprobe"]);
        let path = Some(OsString::from(system.as_os_str()));
        let t = resolve(None, None, path.clone());
        assert_eq!(t.ffmpeg, system.join("ffmpeg"));
        assert_eq!(t.ffprobe, Some(system.join("ffprobe")));
        // The environment's binary, with no ffprobe beside it: none, not
        // the system's.
        let env = Some(pip.join("ffmpeg-linux64-v4.2.2").into_os_string());
        let t = resolve(None, env.clone(), path.clone());
        assert_eq!(t.ffmpeg, pip.join("ffmpeg-linux64-v4.2.2"));
        assert_eq!(t.ffprobe, None);
        // The setting before the environment, with its own ffprobe.
        let t = resolve(Some(pair.join("ffmpeg")), env, path);
        assert_eq!(t.ffprobe, Some(pair.join("ffprobe")));
        // Nothing anywhere: the bare name, so that starting it says so.
        let t = resolve(None, Some(OsString::new()), None);
        assert_eq!((t.ffmpeg, t.ffprobe), (PathBuf::from("ffmpeg"), None));
    }
}
