//! Video in and out: a stream of RGB frames, never the whole video in memory.
//!
//! [`FrameSource`] and [`FrameSink`] are the seams; each implementation is in
//! its own file:
//! * [`ffmpeg`]: anything the system `ffmpeg` reads (decoded to raw RGB on
//!   a pipe), and H.264 MP4 out (raw RGB in on a pipe), the input's audio
//!   stream-copied where the container allows;
//! * [`frame_dir`]: a folder of PNG/JPEG frames or one still image in, a
//!   folder of PNG frames out.
//!
//! [`open`] picks the source from the path. Frame rate and frame count are
//! kept exactly: sources report the input's rational frame rate and decode
//! every frame (`-fps_mode passthrough`), sinks write at that rate. Every
//! output is written under a temporary name and renamed when complete
//! ([`crate::output`]).

pub mod audio;
pub mod ffmpeg;
pub mod frame_dir;
pub mod tools;

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::raster::RgbImage;

pub use ffmpeg::{FfmpegSink, FfmpegSource};
pub use frame_dir::{ImageSequenceSource, PngSequenceSink};

/// A frame rate as a fraction (e.g. 30000/1001), as the container stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FrameRate {
    /// Frames ...
    pub num: u32,
    /// ... per this many seconds.
    pub den: u32,
}

impl FrameRate {
    /// `num/den` frames per second.
    #[must_use]
    pub const fn new(num: u32, den: u32) -> Self {
        FrameRate { num, den }
    }

    /// Frames per second as a float.
    #[must_use]
    pub fn fps(&self) -> f64 {
        if self.den == 0 {
            0.0
        } else {
            self.num as f64 / self.den as f64
        }
    }

    /// Parses ffmpeg's `"30000/1001"` or `"25"` form.
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        let (n, d) = match s.split_once('/') {
            Some((n, d)) => (n.trim().parse().ok()?, d.trim().parse().ok()?),
            None => {
                let f: f64 = s.trim().parse().ok()?;
                if f.fract() == 0.0 {
                    (f as u32, 1)
                } else {
                    ((f * 1000.0).round() as u32, 1000)
                }
            }
        };
        (n > 0 && d > 0).then_some(FrameRate { num: n, den: d })
    }

    /// The ffmpeg argument form, `num/den`.
    #[must_use]
    pub fn to_ffmpeg(&self) -> String {
        format!("{}/{}", self.num, self.den)
    }
}

impl std::fmt::Display for FrameRate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{:.3}", self.fps())
        }
    }
}

/// What is known about an input before decoding it.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoInfo {
    /// The input path.
    pub path: PathBuf,
    /// Frame width in px.
    pub width: u32,
    /// Frame height in px.
    pub height: u32,
    /// Frame rate.
    pub rate: FrameRate,
    /// Number of frames if the container says (or an estimate from the
    /// duration); `None` when unknown. Used for progress, not trusted.
    pub frames: Option<u64>,
    /// The codec of the first audio stream, if there is one.
    pub audio_codec: Option<String>,
}

/// A stream of RGB frames.
pub trait FrameSource: std::fmt::Debug + Send {
    /// Size, rate and length of the stream.
    fn info(&self) -> &VideoInfo;
    /// Decodes the next frame into `frame` (resized to the stream's size if
    /// needed). Returns `Ok(false)` at the end of the stream.
    fn read_frame(&mut self, frame: &mut RgbImage) -> Result<bool>;
}

/// A consumer of RGB frames that becomes a file (or folder) when finished.
pub trait FrameSink: std::fmt::Debug + Send {
    /// Appends one frame. Every frame must have the size the sink was made for.
    fn write_frame(&mut self, frame: &RgbImage) -> Result<()>;
    /// Completes the output and renames it into place. Dropping a sink
    /// without finishing leaves nothing under the final name.
    fn finish(self: Box<Self>) -> Result<()>;
}

/// Opens `path` as a frame source: a folder of images, a single PNG/JPEG
/// image, or anything ffmpeg decodes. `still_rate` is the frame rate given to
/// image inputs (which have none).
pub fn open(path: &Path, still_rate: FrameRate) -> Result<Box<dyn FrameSource>> {
    if path.is_dir() || frame_dir::is_still_image(path) {
        Ok(Box::new(ImageSequenceSource::open(path, still_rate)?))
    } else {
        Ok(Box::new(FfmpegSource::open(path)?))
    }
}

/// H.264 encoder settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Encoding {
    /// x264 preset. Default: `veryfast`.
    pub preset: String,
    /// x264 constant rate factor (lower = better). Default: 18.
    pub crf: u8,
}

impl Default for Encoding {
    fn default() -> Self {
        Encoding {
            preset: "veryfast".into(),
            crf: 18,
        }
    }
}

impl Encoding {
    /// For inspection videos (overlays): `ultrafast`, CRF 20. About 3x
    /// cheaper than the default at 512x512.
    #[must_use]
    pub fn preview() -> Self {
        Encoding {
            preset: "ultrafast".into(),
            crf: 20,
        }
    }
}

/// Where to write frames: an `.mp4`/`.mkv`/`.mov` file (H.264 through
/// ffmpeg, with the audio of `audio_from` when given), or a folder of PNGs
/// for any path without a video extension. Default [`Encoding`].
pub fn create_sink(
    path: &Path,
    width: u32,
    height: u32,
    rate: FrameRate,
    audio_from: Option<&VideoInfo>,
) -> Result<Box<dyn FrameSink>> {
    create_sink_with(path, width, height, rate, audio_from, &Encoding::default())
}

/// [`create_sink`] with explicit encoder settings.
pub fn create_sink_with(
    path: &Path,
    width: u32,
    height: u32,
    rate: FrameRate,
    audio_from: Option<&VideoInfo>,
    encoding: &Encoding,
) -> Result<Box<dyn FrameSink>> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("mp4" | "mkv" | "mov" | "m4v") => Ok(Box::new(FfmpegSink::create(
            path, width, height, rate, audio_from, encoding,
        )?)),
        _ => Ok(Box::new(PngSequenceSink::create(path)?)),
    }
}
