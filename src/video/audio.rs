//! Audio in: the sound track of a video, or an audio file, decoded by the
//! system `ffmpeg` to 16 kHz mono 16-bit samples, the speech engine's input
//! ([`crate::timing::speech`]).
//!
//! ffmpeg resamples and mixes down, so every container and codec it knows
//! works. The whole track is read into memory: 16 kHz mono is 1.9 MB per
//! minute. A file without an audio stream is not an error here
//! ([`Audio::has_audio`] is false), so a caller can say so and go on.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::ffmpeg::{spawn, StderrTail};
use crate::error::{Error, Result};

/// The sample rate audio is decoded at.
pub const SAMPLE_RATE: u32 = 16_000;

/// A decoded sound track.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Audio {
    /// The file it was read from.
    pub path: PathBuf,
    /// Whether the file has an audio stream at all.
    pub has_audio: bool,
    /// Mono samples at [`SAMPLE_RATE`].
    pub samples: Vec<i16>,
}

impl Audio {
    /// Length in seconds.
    #[must_use]
    pub fn seconds(&self) -> f64 {
        self.samples.len() as f64 / f64::from(SAMPLE_RATE)
    }

    /// The peak absolute sample (0 for silence).
    #[must_use]
    pub fn peak(&self) -> u16 {
        self.samples
            .iter()
            .map(|s| s.unsigned_abs())
            .max()
            .unwrap_or(0)
    }
}

fn audio_err(path: &Path, what: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Audio {
        path: path.to_path_buf(),
        what: what.into(),
        message: message.into(),
    }
}

/// Whether `path` has an audio stream (asks `ffprobe`).
pub fn has_audio_stream(path: &Path) -> Result<bool> {
    if !path.exists() {
        return Err(Error::io(
            "opening",
            path,
            std::io::Error::from(std::io::ErrorKind::NotFound),
        ));
    }
    let Some(ffprobe) = super::tools::tools().ffprobe else {
        let listing = super::ffmpeg::stream_listing(path)?;
        if !listing.lines().any(|l| l.starts_with("Input #")) {
            return Err(audio_err(
                path,
                "not a readable audio or video file",
                listing.trim().to_string(),
            ));
        }
        return Ok(super::tools::audio_codec_in(&listing).is_some());
    };
    let out = Command::new(&ffprobe)
        .args([
            "-v",
            "error",
            "-select_streams",
            "a",
            "-show_entries",
            "stream=index",
        ])
        .args(["-of", "csv=p=0"])
        .arg(path)
        .output()
        .map_err(|source| Error::FfmpegMissing {
            program: "ffprobe",
            tried: ffprobe.clone(),
            source,
        })?;
    if !out.status.success() {
        return Err(audio_err(
            path,
            "not a readable audio or video file",
            String::from_utf8_lossy(&out.stderr).trim().to_string(),
        ));
    }
    Ok(!String::from_utf8_lossy(&out.stdout).trim().is_empty())
}

/// Decodes the first audio stream of `path` to 16 kHz mono.
pub fn read(path: &Path) -> Result<Audio> {
    if !has_audio_stream(path)? {
        return Ok(Audio {
            path: path.to_path_buf(),
            has_audio: false,
            samples: Vec::new(),
        });
    }
    let mut child = spawn(
        "ffmpeg",
        Command::new(super::tools::ffmpeg())
            .args(["-nostdin", "-v", "error", "-i"])
            .arg(path)
            .args(["-map", "0:a:0", "-vn", "-ac", "1", "-ar"])
            .arg(SAMPLE_RATE.to_string())
            .args(["-f", "s16le", "-acodec", "pcm_s16le", "-"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )?;
    let mut tail = StderrTail::start(&mut child);
    let mut bytes = Vec::new();
    if let Some(mut out) = child.stdout.take() {
        out.read_to_end(&mut bytes)
            .map_err(|e| Error::io("reading audio from ffmpeg for", path, e))?;
    }
    let status = child
        .wait()
        .map_err(|e| Error::io("waiting for ffmpeg on", path, e))?;
    let message = tail.finish();
    if !status.success() {
        return Err(audio_err(
            path,
            "ffmpeg could not decode the audio",
            message,
        ));
    }
    let samples = bytes
        .chunks_exact(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]))
        .collect();
    Ok(Audio {
        path: path.to_path_buf(),
        has_audio: true,
        samples,
    })
}
