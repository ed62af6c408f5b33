//! Video through `ffmpeg` and `ffprobe` (the Debian package `ffmpeg`, or
//! the programs [`super::tools`] finds).
//!
//! Decoding and encoding run in ffmpeg child processes connected by pipes of
//! raw `rgb24` frames. This keeps every codec and container ffmpeg knows
//! available without linking it, lets decoding, our processing and encoding
//! run on different cores, and holds only one frame in our memory at a time.
//! ffmpeg's stderr is collected by a thread and quoted in errors.

use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use super::{Encoding, FrameRate, FrameSink, FrameSource, VideoInfo};
use crate::error::{Error, Result};
use crate::output::{ensure_not_input, AtomicOutput};
use crate::raster::RgbImage;

/// How many bytes of ffmpeg's stderr are kept for error messages.
const STDERR_KEEP: usize = 2000;

/// Starts an ffmpeg/ffprobe child.
///
/// The child gets its own process group, so a Ctrl-C at the terminal reaches
/// only this process: it decides whether to stop, and removes its partial
/// outputs. A decoder killed by the terminal's signal would otherwise look
/// like the end of the video, and a half-encoded output like a finished one.
pub(super) fn spawn(program: &'static str, cmd: &mut Command) -> Result<Child> {
    use std::os::unix::process::CommandExt;
    cmd.process_group(0)
        .spawn()
        .map_err(|source| Error::FfmpegMissing {
            program,
            tried: PathBuf::from(cmd.get_program()),
            source,
        })
}

/// Collects a child's stderr on a thread, keeping its tail.
pub(super) struct StderrTail {
    text: Arc<Mutex<String>>,
    thread: Option<JoinHandle<()>>,
}

impl StderrTail {
    pub(super) fn start(child: &mut Child) -> Self {
        let text = Arc::new(Mutex::new(String::new()));
        let thread = child.stderr.take().map(|mut err| {
            let text = Arc::clone(&text);
            std::thread::spawn(move || {
                let mut buf = [0u8; 4096];
                while let Ok(n) = err.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    let mut t = text.lock().unwrap_or_else(|e| e.into_inner());
                    t.push_str(&String::from_utf8_lossy(&buf[..n]));
                    if t.len() > 4 * STDERR_KEEP {
                        let cut = t.len() - STDERR_KEEP;
                        let cut = (cut..t.len()).find(|&i| t.is_char_boundary(i)).unwrap_or(0);
                        t.drain(..cut);
                    }
                }
            })
        });
        StderrTail { text, thread }
    }

    /// Waits for the stream to close and returns the tail, trimmed.
    pub(super) fn finish(&mut self) -> String {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.snapshot()
    }

    fn snapshot(&self) -> String {
        let t = self.text.lock().unwrap_or_else(|e| e.into_inner());
        let s = t.trim();
        let start = s.len().saturating_sub(STDERR_KEEP);
        let start = (start..s.len())
            .find(|&i| s.is_char_boundary(i))
            .unwrap_or(0);
        s[start..].to_string()
    }
}

fn video_err(path: &Path, what: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Video {
        path: path.to_path_buf(),
        what: what.into(),
        message: message.into(),
    }
}

/// Why a child that printed nothing failed: its exit code, or the signal
/// that stopped it (a file-size limit, a full disk's SIGXFSZ, a kill).
fn exit_reason(status: std::process::ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(sig) = status.signal() {
            let name = match sig {
                9 => " (SIGKILL: killed, for example out of memory)",
                25 => " (SIGXFSZ: the file grew past the size limit or the disk is full)",
                _ => "",
            };
            return format!("ffmpeg was stopped by signal {sig}{name}");
        }
    }
    format!("ffmpeg exited with {status}")
}

/// Whether a stream's display rotation (its display matrix, or the older
/// `rotate` tag) is a quarter or three-quarter turn.
fn quarter_turned(stream: &serde_json::Value) -> bool {
    let rotation = stream["side_data_list"]
        .as_array()
        .and_then(|l| l.iter().find_map(|d| d["rotation"].as_f64()))
        .or_else(|| stream["tags"]["rotate"].as_str()?.parse::<f64>().ok());
    rotation.is_some_and(|r| (r.abs().round() as i64 / 90) % 2 == 1)
}

/// Reads size, frame rate, frame count and audio codec with `ffprobe`.
pub fn probe(path: &Path) -> Result<VideoInfo> {
    let Some(ffprobe) = super::tools::tools().ffprobe else {
        return probe_with_ffmpeg(path);
    };
    if !path.exists() {
        return Err(Error::io(
            "opening",
            path,
            std::io::Error::from(ErrorKind::NotFound),
        ));
    }
    let out = spawn(
        "ffprobe",
        Command::new(ffprobe)
            .args([
                "-v",
                "error",
                "-print_format",
                "json",
                "-show_streams",
                "-show_format",
            ])
            .arg(path)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )?
    .wait_with_output()
    .map_err(|e| Error::io("running ffprobe on", path, e))?;
    let stderr = String::from_utf8_lossy(&out.stderr).trim().to_string();
    if !out.status.success() {
        return Err(video_err(path, "ffprobe cannot read it", stderr));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| video_err(path, "ffprobe gave unreadable output", e.to_string()))?;
    let streams = v["streams"].as_array().cloned().unwrap_or_default();
    let video = streams
        .iter()
        .find(|s| s["codec_type"] == "video")
        .ok_or_else(|| video_err(path, "no video stream", stderr.clone()))?;
    let width = video["width"].as_u64().unwrap_or(0) as u32;
    let height = video["height"].as_u64().unwrap_or(0) as u32;
    if width == 0 || height == 0 {
        return Err(video_err(path, "video stream has no frame size", stderr));
    }
    // A phone video stores its frames sideways with a display rotation;
    // ffmpeg turns them upright as it decodes, so the frames we read are
    // the displayed size.
    let (width, height) = if quarter_turned(video) {
        (height, width)
    } else {
        (width, height)
    };
    let r = video["r_frame_rate"].as_str().and_then(FrameRate::parse);
    let avg = video["avg_frame_rate"].as_str().and_then(FrameRate::parse);
    // Constant-rate files have both equal; prefer the average when they
    // differ only by rounding, else the container's base rate.
    let rate = match (avg, r) {
        (Some(a), Some(r)) if (a.fps() - r.fps()).abs() < 0.01 * r.fps() => a,
        (_, Some(r)) => r,
        (Some(a), None) => a,
        (None, None) => return Err(video_err(path, "no frame rate", stderr)),
    };
    let frames = video["nb_frames"]
        .as_str()
        .and_then(|s| s.parse::<u64>().ok())
        .filter(|&n| n > 0)
        .or_else(|| {
            let d = video["duration"]
                .as_str()
                .or_else(|| v["format"]["duration"].as_str())?
                .parse::<f64>()
                .ok()?;
            Some((d * rate.fps()).round() as u64)
        });
    let audio_codec = streams
        .iter()
        .find(|s| s["codec_type"] == "audio")
        .and_then(|s| s["codec_name"].as_str().map(str::to_string));
    Ok(VideoInfo {
        path: path.to_path_buf(),
        width,
        height,
        rate,
        frames,
        audio_codec,
    })
}

/// What `ffmpeg -i` prints about `path`: its stream listing (ffmpeg exits
/// with an error without an output; the listing is what came before).
pub(super) fn stream_listing(path: &Path) -> Result<String> {
    if !path.exists() {
        return Err(Error::io(
            "opening",
            path,
            std::io::Error::from(ErrorKind::NotFound),
        ));
    }
    let out = spawn(
        "ffmpeg",
        Command::new(super::tools::ffmpeg())
            .args(["-nostdin", "-hide_banner", "-i"])
            .arg(path)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    )?
    .wait_with_output()
    .map_err(|e| Error::io("running ffmpeg on", path, e))?;
    Ok(String::from_utf8_lossy(&out.stderr).into_owned())
}

/// [`probe`]'s facts from `ffmpeg -i`'s stream listing, for a machine with
/// an `ffmpeg` and no `ffprobe` ([`super::tools`]). The frame count comes
/// from the duration.
pub fn probe_with_ffmpeg(path: &Path) -> Result<VideoInfo> {
    let listing = stream_listing(path)?;
    super::tools::parse_stream_listing(path, &listing).map_err(|why| {
        let tail: Vec<&str> = listing.lines().rev().take(3).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        video_err(
            path,
            format!("ffmpeg cannot read it ({why})"),
            tail.join("\n"),
        )
    })
}

/// Decodes any video ffmpeg reads into RGB frames, one at a time.
pub struct FfmpegSource {
    info: VideoInfo,
    child: Child,
    stdout: Option<ChildStdout>,
    stderr: StderrTail,
    decoded: u64,
    done: bool,
}

impl std::fmt::Debug for FfmpegSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FfmpegSource")
            .field("info", &self.info)
            .field("decoded", &self.decoded)
            .finish_non_exhaustive()
    }
}

impl FfmpegSource {
    /// Probes `path` and starts decoding it.
    pub fn open(path: &Path) -> Result<Self> {
        let info = probe(path)?;
        let mut child = spawn(
            "ffmpeg",
            Command::new(super::tools::ffmpeg())
                .args(["-nostdin", "-hide_banner", "-v", "error", "-i"])
                .arg(path)
                .args([
                    "-map",
                    "0:v:0",
                    "-fps_mode",
                    "passthrough",
                    "-f",
                    "rawvideo",
                    "-pix_fmt",
                    "rgb24",
                    "-",
                ])
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped()),
        )?;
        let stderr = StderrTail::start(&mut child);
        let stdout = child.stdout.take();
        Ok(FfmpegSource {
            info,
            child,
            stdout,
            stderr,
            decoded: 0,
            done: false,
        })
    }

    /// Frames decoded so far.
    #[must_use]
    pub fn decoded(&self) -> u64 {
        self.decoded
    }

    fn end_of_stream(&mut self) -> Result<bool> {
        self.done = true;
        self.stdout = None;
        let status = self
            .child
            .wait()
            .map_err(|e| Error::io("waiting for ffmpeg on", &self.info.path, e))?;
        let msg = self.stderr.finish();
        if !status.success() {
            return Err(video_err(
                &self.info.path,
                format!("decoding failed after {} frames", self.decoded),
                msg,
            ));
        }
        if self.decoded == 0 {
            return Err(video_err(&self.info.path, "no frame could be decoded", msg));
        }
        // ffmpeg keeps going over damaged data; a file that decodes to far
        // fewer frames than its header promises, with errors, is truncated.
        if let Some(expected) = self.info.frames {
            if !msg.is_empty() && self.decoded + 2 < expected * 98 / 100 {
                return Err(video_err(
                    &self.info.path,
                    format!(
                        "damaged or truncated: decoded {} of {expected} frames",
                        self.decoded
                    ),
                    msg,
                ));
            }
        }
        Ok(false)
    }
}

impl FrameSource for FfmpegSource {
    fn info(&self) -> &VideoInfo {
        &self.info
    }

    fn read_frame(&mut self, frame: &mut RgbImage) -> Result<bool> {
        if self.done {
            return Ok(false);
        }
        let (w, h) = (self.info.width, self.info.height);
        if frame.dimensions() != (w, h) {
            *frame = RgbImage::new(w, h);
        }
        let Some(out) = self.stdout.as_mut() else {
            return Ok(false);
        };
        let buf: &mut [u8] = frame;
        let mut filled = 0;
        while filled < buf.len() {
            match out.read(&mut buf[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(Error::io("reading decoded frames of", &self.info.path, e)),
            }
        }
        if filled == 0 {
            return self.end_of_stream();
        }
        if filled < buf.len() {
            let msg = self.stderr.finish();
            self.done = true;
            return Err(video_err(
                &self.info.path,
                format!("frame {} ended after {filled} bytes", self.decoded),
                msg,
            ));
        }
        self.decoded += 1;
        Ok(true)
    }
}

impl Drop for FfmpegSource {
    fn drop(&mut self) {
        if !self.done {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Audio codecs MP4/MOV can carry as they are (stream copy).
const MP4_AUDIO: &[&str] = &["aac", "mp3", "mp2", "alac", "ac3", "eac3", "opus", "flac"];

/// Encodes RGB frames to H.264 (yuv420p, [`Encoding`] settings) in MP4/MKV/MOV, with the
/// audio of another file copied (or re-encoded to AAC where the container
/// cannot carry it).
///
/// H.264 4:2:0 needs even frame sizes: an odd width or height is padded by
/// one black pixel column/row on the right/bottom.
pub struct FfmpegSink {
    output: Option<AtomicOutput>,
    child: Child,
    stdin: Option<ChildStdin>,
    stderr: StderrTail,
    width: u32,
    height: u32,
    written: u64,
    path: PathBuf,
}

impl std::fmt::Debug for FfmpegSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FfmpegSink")
            .field("path", &self.path)
            .field("written", &self.written)
            .finish_non_exhaustive()
    }
}

impl FfmpegSink {
    /// Starts an encoder writing `path` (under a temporary name until
    /// [`FrameSink::finish`]).
    pub fn create(
        path: &Path,
        width: u32,
        height: u32,
        rate: FrameRate,
        audio_from: Option<&VideoInfo>,
        encoding: &Encoding,
    ) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::Invalid {
                what: "frame size",
                value: format!("{width}x{height}"),
                expected: "at least 1x1".into(),
            });
        }
        if let Some(a) = audio_from {
            ensure_not_input(path, &[&a.path])?;
        }
        let output = AtomicOutput::new(path)?;
        let mut cmd = Command::new(super::tools::ffmpeg());
        cmd.args(["-nostdin", "-hide_banner", "-v", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-s", &format!("{width}x{height}")])
            .args(["-framerate", &rate.to_ffmpeg(), "-i", "-"]);
        let audio = audio_from.and_then(|a| a.audio_codec.as_ref().map(|c| (a, c)));
        if let Some((a, codec)) = audio {
            cmd.arg("-i").arg(&a.path);
            cmd.args(["-map", "0:v:0", "-map", "1:a:0"]);
            let ext = path
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase());
            let copy = ext.as_deref() == Some("mkv") || MP4_AUDIO.contains(&codec.as_str());
            if copy {
                cmd.args(["-c:a", "copy"]);
            } else {
                cmd.args(["-c:a", "aac", "-b:a", "160k"]);
            }
        }
        if width % 2 == 1 || height % 2 == 1 {
            cmd.args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"]);
        }
        cmd.args(["-c:v", "libx264", "-preset", &encoding.preset])
            .args(["-crf", &encoding.crf.to_string(), "-pix_fmt", "yuv420p"])
            .args(["-r", &rate.to_ffmpeg()])
            .arg(output.temp_path())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = spawn("ffmpeg", &mut cmd)?;
        let stderr = StderrTail::start(&mut child);
        let stdin = child.stdin.take();
        Ok(FfmpegSink {
            output: Some(output),
            child,
            stdin,
            stderr,
            width,
            height,
            written: 0,
            path: path.to_path_buf(),
        })
    }

    fn failed(&mut self, what: String) -> Error {
        self.stdin = None;
        let _ = self.child.wait();
        video_err(&self.path, what, self.stderr.finish())
    }
}

impl FrameSink for FfmpegSink {
    fn write_frame(&mut self, frame: &RgbImage) -> Result<()> {
        if frame.dimensions() != (self.width, self.height) {
            return Err(Error::Invalid {
                what: "frame size",
                value: format!("{}x{}", frame.width(), frame.height()),
                expected: format!("{}x{} (the output's size)", self.width, self.height),
            });
        }
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(self.failed("encoder already closed".into()));
        };
        if let Err(e) = stdin.write_all(frame.as_raw()) {
            let what = format!("encoder stopped at frame {} ({e})", self.written);
            return Err(self.failed(what));
        }
        self.written += 1;
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<()> {
        self.stdin = None;
        let status = self
            .child
            .wait()
            .map_err(|e| Error::io("waiting for ffmpeg on", &self.path, e))?;
        let mut msg = self.stderr.finish();
        if !status.success() {
            if msg.trim().is_empty() {
                msg = exit_reason(status);
            }
            return Err(video_err(
                &self.path,
                format!("encoding failed after {} frames", self.written),
                msg,
            ));
        }
        match self.output.take() {
            Some(out) => out.commit(),
            None => Ok(()),
        }
    }
}

impl Drop for FfmpegSink {
    fn drop(&mut self) {
        if self.output.is_some() {
            // Not finished: stop the encoder; the AtomicOutput removes the file.
            self.stdin = None;
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
