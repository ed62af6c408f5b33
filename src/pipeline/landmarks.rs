//! The landmarks job: every frame's face box and 68 landmarks as JSON, and
//! an overlay to look at them.
//!
//! # JSON schema
//!
//! ```json
//! {
//!   "width": 512, "height": 512,
//!   "fps": 25.0, "fps_fraction": "25/1",
//!   "model": "/usr/share/dlib/shape_predictor_68_face_landmarks.dat",
//!   "smoothing": false,
//!   "frames": [
//!     {"index": 0, "faces": [{
//!        "face_id": 0,
//!        "box": [l, t, r, b],
//!        "source": "detected",
//!        "landmarks": [[x, y], ... 68 points in dlib's order]}]},
//!     {"index": 1, "faces": []}
//!   ],
//!   "frame_count": 200,
//!   "frames_without_face": [1]
//! }
//! ```
//!
//! Coordinates are pixels of the input frame (numbers; whole numbers unless
//! smoothing is on). `box` is dlib's box with inclusive right and bottom, the
//! box the landmarks were fitted in; `source` says whether the detector
//! (`"detected"`) or the previous frame's landmarks (`"tracked"`) gave it.
//! `face_id` names a face for the whole video: 0, 1, ... left to right at
//! the first frame where each is seen, kept while it moves, crosses another
//! face or leaves for a while (see [`crate::face::multi`]). A video lists
//! the faces [`LandmarksJob::face`] chooses (by default the largest at the
//! first detection, followed), in the order of their ids; a single image
//! lists every face the detector finds, largest first, its `face_id` its
//! rank from the left.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::Progress;
use crate::error::{Error, Result};
use crate::face::{
    DlibLandmarks, Face, FaceChoice, FaceId, FaceSelector, FitSource, IdentifiedFace,
    MultiFaceTracker, TrackedFace, TrackerConfig,
};
use crate::output::{ensure_not_input, AtomicOutput};
use crate::raster::{draw, write_png, Rgb, RgbImage};
use crate::video::{self, frame_dir, Encoding, FrameRate, FrameSink};

/// What to run.
#[derive(Debug, Clone)]
pub struct LandmarksJob {
    /// A video, an image, or a folder of frames.
    pub input: PathBuf,
    /// Where to write the JSON, if anywhere.
    pub json: Option<PathBuf>,
    /// Where to write the overlay: a video file (`.mp4`...), a folder of
    /// PNGs, or for a single-image input a `.png` file.
    pub overlay: Option<PathBuf>,
    /// The landmark model (default: see [`crate::face::predictor::resolve_model_path`]).
    pub model: Option<PathBuf>,
    /// Tracking options.
    pub tracker: TrackerConfig,
    /// Frame rate given to image inputs. Default: 25.
    pub still_rate: FrameRate,
    /// The faces listed (None: the largest in a video, every face in an
    /// image).
    pub face: Option<FaceChoice>,
}

impl LandmarksJob {
    /// A job on `input` with default options and no outputs.
    #[must_use]
    pub fn new(input: impl Into<PathBuf>) -> Self {
        LandmarksJob {
            input: input.into(),
            json: None,
            overlay: None,
            model: None,
            tracker: TrackerConfig::default(),
            still_rate: FrameRate::new(25, 1),
            face: None,
        }
    }
}

/// What a job found.
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarksReport {
    /// Frames processed.
    pub frames: u64,
    /// Indices of frames where no face was found (passed through untouched).
    pub frames_without_face: Vec<u64>,
    /// Frames whose box came from the detector.
    pub detected_frames: u64,
    /// Frame size.
    pub width: u32,
    /// Frame size.
    pub height: u32,
    /// Faces named in the video (listed or not).
    pub faces_seen: u32,
}

/// Landmark colours by facial part, for overlays.
fn part_colour(i: usize) -> Rgb<u8> {
    match i {
        0..=16 => Rgb([255, 220, 0]),
        17..=26 => Rgb([255, 140, 0]),
        27..=35 => Rgb([0, 220, 255]),
        36..=47 => Rgb([0, 255, 80]),
        48..=59 => Rgb([255, 40, 60]),
        _ => Rgb([255, 80, 255]),
    }
}

/// Draws a face's box, contours and points onto `img`.
pub fn draw_face(img: &mut RgbImage, face: &Face, source: Option<FitSource>) {
    let b = face.face_box;
    let box_colour = match source {
        Some(FitSource::Tracked) => Rgb([120, 160, 255]),
        _ => Rgb([255, 255, 255]),
    };
    draw::rect(img, b.left, b.top, b.right, b.bottom, box_colour);
    let lm = &face.landmarks.0;
    for (range, closed) in [
        (0..17, false),
        (17..22, false),
        (22..27, false),
        (27..31, false),
        (31..36, false),
        (36..42, true),
        (42..48, true),
        (48..60, true),
        (60..68, true),
    ] {
        let c = part_colour(range.start);
        draw::polyline(img, &lm[range], closed, c);
    }
    let r = if img.width() >= 400 { 1 } else { 0 };
    for (i, p) in lm.iter().enumerate() {
        draw::dot(img, *p, r, part_colour(i));
    }
}

struct JsonStream {
    out: AtomicOutput,
    w: BufWriter<std::fs::File>,
    first: bool,
}

impl JsonStream {
    fn io(&self, e: std::io::Error) -> Error {
        Error::io("writing", self.out.temp_path(), e)
    }

    fn create(path: &Path, header: serde_json::Value) -> Result<Self> {
        let out = AtomicOutput::new(path)?;
        let w = BufWriter::new(out.create_file()?);
        let mut s = JsonStream {
            out,
            w,
            first: true,
        };
        let head = header.to_string();
        // `{...}` without its closing brace, then the frames array.
        let r = write!(s.w, "{},\"frames\":[", &head[..head.len() - 1]);
        r.map_err(|e| s.io(e))?;
        Ok(s)
    }

    fn frame(&mut self, index: u64, faces: &[(FaceId, Face, Option<FitSource>)]) -> Result<()> {
        let faces: Vec<serde_json::Value> = faces
            .iter()
            .map(|(id, f, src)| {
                let mut v = serde_json::json!({
                    "face_id": id,
                    "box": f.face_box.ltrb(),
                    "landmarks": f.landmarks.to_xy(),
                });
                if let Some(s) = src {
                    v["source"] = serde_json::to_value(s).unwrap_or_default();
                }
                v
            })
            .collect();
        let v = serde_json::json!({"index": index, "faces": faces});
        let sep = if self.first { "\n" } else { ",\n" };
        self.first = false;
        let r = write!(self.w, "{sep}{v}");
        r.map_err(|e| self.io(e))
    }

    fn finish(mut self, frame_count: u64, without: &[u64]) -> Result<()> {
        let tail = serde_json::json!({"frame_count": frame_count, "frames_without_face": without});
        let t = tail.to_string();
        let r = write!(self.w, "\n],{}\n", &t[1..]);
        r.map_err(|e| self.io(e))?;
        let f = self
            .w
            .into_inner()
            .map_err(|e| Error::io("writing", self.out.temp_path(), e.into_error()))?;
        f.sync_all()
            .map_err(|e| Error::io("syncing", self.out.temp_path(), e))?;
        drop(f);
        self.out.commit()
    }
}

enum Finder {
    Image(Box<DlibLandmarks>),
    Video(Box<MultiFaceTracker<DlibLandmarks>>),
}

/// The faces of an image (largest first) named by their rank from the
/// left, in the same order.
fn name_left_to_right(faces: &[Face]) -> Vec<IdentifiedFace> {
    let mut lefts: Vec<i64> = faces.iter().map(|f| f.face_box.left).collect();
    lefts.sort_unstable();
    faces
        .iter()
        .map(|f| IdentifiedFace {
            id: FaceId(
                lefts
                    .iter()
                    .position(|l| *l == f.face_box.left)
                    .unwrap_or(0) as u32,
            ),
            tracked: TrackedFace {
                face: *f,
                source: FitSource::Detected,
            },
        })
        .collect()
}

/// Runs the job, calling `progress` after every frame. Loads the model
/// named by the job; see [`run_with`] to reuse a loaded one.
pub fn run(job: &LandmarksJob, progress: &mut dyn FnMut(Progress)) -> Result<LandmarksReport> {
    for out in [&job.json, &job.overlay].into_iter().flatten() {
        ensure_not_input(out, &[&job.input])?;
    }
    let dlib = DlibLandmarks::new(job.model.as_deref())?;
    run_with(job, dlib, progress)
}

/// [`run`] with an already loaded landmark model (`job.model` is ignored).
pub fn run_with(
    job: &LandmarksJob,
    dlib: DlibLandmarks,
    progress: &mut dyn FnMut(Progress),
) -> Result<LandmarksReport> {
    for out in [&job.json, &job.overlay].into_iter().flatten() {
        ensure_not_input(out, &[&job.input])?;
    }
    let single_image = job.input.is_file() && frame_dir::is_still_image(&job.input);
    let mut source = video::open(&job.input, job.still_rate)?;
    let info = source.info().clone();
    let header = serde_json::json!({
        "width": info.width,
        "height": info.height,
        "fps": info.rate.fps(),
        "fps_fraction": info.rate.to_ffmpeg(),
        "model": dlib.model().path(),
        "smoothing": job.tracker.smoothing.is_some(),
    });
    let mut json = match &job.json {
        Some(p) => Some(JsonStream::create(p, header)?),
        None => None,
    };
    let image_overlay = single_image
        && job
            .overlay
            .as_deref()
            .is_some_and(frame_dir::is_still_image);
    let mut sink: Option<Box<dyn FrameSink>> = match &job.overlay {
        Some(p) if !image_overlay => Some(video::create_sink_with(
            p,
            info.width,
            info.height,
            info.rate,
            Some(&info),
            &Encoding::preview(),
        )?),
        _ => None,
    };
    let mut finder = if single_image {
        Finder::Image(Box::new(dlib))
    } else {
        let mut cfg = job.tracker.clone();
        cfg.fps = info.rate.fps();
        Finder::Video(Box::new(MultiFaceTracker::new(dlib, cfg)))
    };
    let default_choice = if single_image {
        FaceChoice::All
    } else {
        FaceChoice::Largest
    };
    let mut selector = FaceSelector::new(job.face.unwrap_or(default_choice));
    let mut frame = RgbImage::new(info.width, info.height);
    let mut report = LandmarksReport {
        frames: 0,
        frames_without_face: Vec::new(),
        detected_frames: 0,
        width: info.width,
        height: info.height,
        faces_seen: 0,
    };
    while source.read_frame(&mut frame)? {
        let index = report.frames;
        let faces: Vec<(FaceId, Face, Option<FitSource>)> = match &mut finder {
            Finder::Image(d) => {
                let found = d.faces(&frame);
                let named = name_left_to_right(&found);
                report.faces_seen = report.faces_seen.max(found.len() as u32);
                let chosen: Vec<FaceId> = selector.select(&named).iter().map(|f| f.id).collect();
                named
                    .iter()
                    .filter(|f| chosen.contains(&f.id))
                    .map(|f| (f.id, f.tracked.face, None))
                    .collect()
            }
            Finder::Video(t) => {
                let found = t.next_frame(&frame);
                let chosen = selector.select(found);
                let listed = chosen
                    .iter()
                    .map(|f| (f.id, f.tracked.face, Some(f.tracked.source)))
                    .collect();
                report.faces_seen = t.faces_named();
                listed
            }
        };
        if faces.is_empty() {
            report.frames_without_face.push(index);
        }
        if faces
            .iter()
            .any(|(_, _, s)| matches!(s, Some(FitSource::Detected) | None))
        {
            report.detected_frames += 1;
        }
        if let Some(j) = &mut json {
            j.frame(index, &faces)?;
        }
        if sink.is_some() || image_overlay {
            for (_, f, s) in &faces {
                draw_face(&mut frame, f, *s);
            }
        }
        if let Some(s) = &mut sink {
            s.write_frame(&frame)?;
        }
        if image_overlay {
            if let Some(p) = &job.overlay {
                write_png(p, &frame)?;
            }
        }
        report.frames += 1;
        progress(Progress {
            done: report.frames,
            total: info.frames,
        });
    }
    if let Some(s) = sink {
        s.finish()?;
    }
    if let Some(j) = json {
        j.finish(report.frames, &report.frames_without_face)?;
    }
    Ok(report)
}
