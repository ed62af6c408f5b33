//! `innermouth apply`: the whole filter over a video (METHOD 4).
//!
//! Two phases, as the method has them:
//! 1. clip level: the timing file becomes a [`Timeline`](crate::timing::Timeline)
//!    and then a [`TonguePlan`] over the video's frames (which tongue group
//!    plays when, eq. 2);
//!    The teeth database is built from the photo (or opened), and the
//!    skull anchors are measured on the closed-mouth frames, while the lip
//!    database loads on another thread; the landmarks of the frames tracked
//!    for the anchors serve the second phase too;
//! 2. per frame, streaming: decode -> landmarks (tracked) -> layers (teeth
//!    placed by the skull's constant distances, tongue from the plan) ->
//!    [`FrameRenderer`] (composite, re-synthesise, Poisson) -> encode with
//!    the input's audio.
//!
//! Frames without a face pass through untouched and are counted.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Instant;

pub use super::frame_filter::REFERENCE_WINDOW;
use super::frame_filter::{Anchoring, FilterInputs, FrameFilter, LipsInput, TeethInput};
use super::settings::FilterSettings;
use super::{check_cancel, debug, CancelFlag, Progress};
use crate::error::{Error, Result};
use crate::face::{FaceChoice, FaceId, Landmarks};
use crate::output::ensure_not_input;
use crate::raster::RgbImage;
use crate::timing::{self, Format};
use crate::video::{self, FrameRate, FrameSink};

/// What to run: [`ApplyJob::new`] with the input and output, then the
/// inputs and settings wanted.
///
/// ```no_run
/// use innermouth::pipeline::apply::{self, ApplyJob};
/// use innermouth::pipeline::settings::Preset;
/// # fn main() -> innermouth::Result<()> {
/// let job = ApplyJob::new("talk.mp4", "fixed.mp4")
///     .teeth("smile.jpg")
///     .lips("lips.imdb")
///     .timing("talk.TextGrid")
///     .settings(Preset::Improved.settings());
/// let report = apply::run(&job, &mut |p| eprint!("\r{} frames", p.done))?;
/// println!("{} frames, {} with a tongue", report.frames, report.tongue_frames);
/// # Ok(()) }
/// ```
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct ApplyJob {
    /// The input animation.
    pub video: PathBuf,
    /// The output video.
    pub out: PathBuf,
    /// The timing file (None: no tongue; [`timing::speech::AUTO`]: found
    /// in the video's own audio track).
    pub timing: Option<PathBuf>,
    /// Its format.
    pub format: Format,
    /// The words spoken, or a file holding them: guides the timing found
    /// in the audio (`timing` = `auto`); unused otherwise.
    pub transcript: Option<String>,
    /// The teeth: a frontal photo showing them (PNG/JPEG) or a teeth
    /// database built from one (None: no teeth inserted).
    pub teeth: Option<PathBuf>,
    /// The closed-mouth reference frame for the teeth (None: found
    /// automatically over the first [`REFERENCE_WINDOW`] frames).
    pub reference_frame: Option<usize>,
    /// The lip database (None: no re-synthesis).
    pub lips: Option<PathBuf>,
    /// Use only lip entries of other people than this one.
    pub exclude_person: Option<String>,
    /// The tongue database (None: the built-in tongue).
    pub tongue: Option<PathBuf>,
    /// Write input | output side by side.
    pub side_by_side: bool,
    /// The landmark model.
    pub model: Option<PathBuf>,
    /// Everything the filter's look depends on (a [`Preset`]'s settings
    /// with the user's overrides).
    ///
    /// [`Preset`]: super::settings::Preset
    pub settings: FilterSettings,
    /// Write each frame's layers and landmarks as PNG into this folder.
    pub debug: Option<PathBuf>,
    /// Stops the job between frames when set (see [`CancelFlag`]).
    pub cancel: Option<CancelFlag>,
    /// Which faces are processed. Default: [`FaceChoice::Largest`].
    pub face: FaceChoice,
    /// With [`FaceChoice::All`], the teeth of the second, third... face,
    /// left to right at the first frame showing them all (`teeth` is the
    /// first's).
    pub more_teeth: Vec<PathBuf>,
    /// With [`FaceChoice::All`] and one `teeth`, every face gets those
    /// teeth (without it, one photo for several faces is refused).
    pub same_teeth: bool,
}

impl ApplyJob {
    /// The filter from `video` into `out` with the default settings and no
    /// teeth, lip database or timing yet.
    #[must_use]
    pub fn new(video: impl Into<PathBuf>, out: impl Into<PathBuf>) -> Self {
        ApplyJob {
            video: video.into(),
            out: out.into(),
            timing: None,
            format: Format::Auto,
            transcript: None,
            teeth: None,
            reference_frame: None,
            lips: None,
            exclude_person: None,
            tongue: None,
            side_by_side: false,
            model: None,
            settings: FilterSettings::default(),
            debug: None,
            cancel: None,
            face: FaceChoice::Largest,
            more_teeth: Vec::new(),
            same_teeth: false,
        }
    }

    /// Processing the faces `choice` names.
    #[must_use]
    pub fn face(mut self, choice: FaceChoice) -> Self {
        self.face = choice;
        self
    }

    /// With the teeth of this photo or database for the next face, left to
    /// right, after those given.
    #[must_use]
    pub fn more_teeth(mut self, path: impl Into<PathBuf>) -> Self {
        self.more_teeth.push(path.into());
        self
    }

    /// Giving every face the one `teeth` (`true`).
    #[must_use]
    pub fn same_teeth(mut self, yes: bool) -> Self {
        self.same_teeth = yes;
        self
    }

    /// With this timing file, or [`timing::speech::AUTO`].
    #[must_use]
    pub fn timing(mut self, path: impl Into<PathBuf>) -> Self {
        self.timing = Some(path.into());
        self
    }

    /// With the timing file read as `format`.
    #[must_use]
    pub fn format(mut self, format: Format) -> Self {
        self.format = format;
        self
    }

    /// With the words spoken (or a file holding them) for `auto` timing.
    #[must_use]
    pub fn transcript(mut self, text_or_file: impl Into<String>) -> Self {
        self.transcript = Some(text_or_file.into());
        self
    }

    /// With the teeth of this photo or teeth database.
    #[must_use]
    pub fn teeth(mut self, path: impl Into<PathBuf>) -> Self {
        self.teeth = Some(path.into());
        self
    }

    /// With the teeth anchored at this closed-mouth frame.
    #[must_use]
    pub fn reference_frame(mut self, frame: usize) -> Self {
        self.reference_frame = Some(frame);
        self
    }

    /// With this lip database.
    #[must_use]
    pub fn lips(mut self, path: impl Into<PathBuf>) -> Self {
        self.lips = Some(path.into());
        self
    }

    /// Leaving this person's lip entries out.
    #[must_use]
    pub fn exclude_person(mut self, person: impl Into<String>) -> Self {
        self.exclude_person = Some(person.into());
        self
    }

    /// With this tongue database.
    #[must_use]
    pub fn tongue(mut self, path: impl Into<PathBuf>) -> Self {
        self.tongue = Some(path.into());
        self
    }

    /// Writing input | output side by side (`true`).
    #[must_use]
    pub fn side_by_side(mut self, yes: bool) -> Self {
        self.side_by_side = yes;
        self
    }

    /// With this landmark model.
    #[must_use]
    pub fn model(mut self, path: impl Into<PathBuf>) -> Self {
        self.model = Some(path.into());
        self
    }

    /// With these settings.
    #[must_use]
    pub fn settings(mut self, settings: FilterSettings) -> Self {
        self.settings = settings;
        self
    }

    /// Writing each frame's layers into this folder.
    #[must_use]
    pub fn debug(mut self, dir: impl Into<PathBuf>) -> Self {
        self.debug = Some(dir.into());
        self
    }

    /// Stopping between frames once `flag` is set.
    #[must_use]
    pub fn cancel(mut self, flag: CancelFlag) -> Self {
        self.cancel = Some(flag);
        self
    }
}

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ApplyReport {
    /// Frames written.
    pub frames: u64,
    /// Frames without a face (passed through).
    pub frames_without_face: Vec<u64>,
    /// Frames that showed a tongue.
    pub tongue_frames: u64,
    /// Plan warnings and substitutions, for the user.
    pub notes: Vec<String>,
    /// Frames that showed teeth.
    pub teeth_frames: u64,
    /// Frames that could not be rendered and passed through as they were,
    /// with why (see [`FrameOutcome::failed`](super::filter::FrameOutcome::failed)).
    pub frames_failed: Vec<(u64, String)>,
    /// Where the time went.
    pub times: StageTimes,
    /// Faces seen (named by the tracker), processed or not.
    pub faces_seen: u32,
    /// The most faces one detection found in a frame.
    pub most_faces_in_a_frame: usize,
    /// Frames each face processed was processed in, by face.
    pub frames_by_face: Vec<(FaceId, u64)>,
}

/// Frames in flight between the decoding, rendering and encoding threads.
const PIPELINE_DEPTH: usize = 2;

/// A decoded frame and the faces processed in it (none: passed through).
struct Decoded {
    frame: RgbImage,
    faces: Vec<(FaceId, Landmarks)>,
}

/// A rendered frame, with the input beside it for `--side-by-side`.
struct Rendered {
    frame: RgbImage,
    original: Option<RgbImage>,
}

/// Seconds spent per stage over the whole run (busy time of each stage;
/// decoding, rendering and encoding run on their own threads, so the
/// stages overlap and their sum exceeds the run's wall time).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Clip-level preparation: the plan, databases, teeth, skull anchors
    /// (with the tracking of the first [`REFERENCE_WINDOW`] frames), the
    /// patch index cells built meanwhile.
    pub setup: f64,
    /// Reading decoded frames from ffmpeg.
    pub decode: f64,
    /// Face tracking and landmarks of the frames not tracked in the set-up.
    pub landmarks: f64,
    /// Teeth placement and the tongue layer.
    pub layers: f64,
    /// The crop and the layer composite.
    pub composite: f64,
    /// Re-synthesis from the lip database.
    pub synthesis: f64,
    /// Sampling back and the Poisson blend.
    pub blend: f64,
    /// Side-by-side assembly, handing frames to the encoder, and its finish.
    pub encode: f64,
    /// Writing the `--debug` PNGs.
    pub debug: f64,
}

impl StageTimes {
    /// `(name, seconds)` of every stage, in pipeline order.
    #[must_use]
    pub fn stages(&self) -> [(&'static str, f64); 9] {
        [
            ("setup", self.setup),
            ("decode", self.decode),
            ("landmarks", self.landmarks),
            ("layers", self.layers),
            ("composite", self.composite),
            ("synthesis", self.synthesis),
            ("blend", self.blend),
            ("encode", self.encode),
            ("debug", self.debug),
        ]
    }
}

/// Runs the filter.
pub fn run(job: &ApplyJob, progress: &mut dyn FnMut(Progress)) -> Result<ApplyReport> {
    let mut inputs = vec![job.video.clone()];
    inputs.extend(
        job.timing
            .iter()
            .filter(|t| !timing::speech::is_auto(t))
            .cloned(),
    );
    inputs.extend(job.lips.iter().cloned());
    inputs.extend(job.teeth.iter().cloned());
    inputs.extend(job.more_teeth.iter().cloned());
    inputs.extend(job.tongue.iter().cloned());
    ensure_not_input(&job.out, &inputs)?;
    let started = Instant::now();
    let mut source = video::open(&job.video, FrameRate::new(25, 1))?;
    let info = source.info().clone();
    let mut report = ApplyReport::default();
    let fps = info.rate.fps();
    let frames_hint = info.frames.unwrap_or(0) as u32;
    // Clip level: the timing, then every input opened (the lip database on
    // another thread while the teeth are built and anchored).
    let timeline = match &job.timing {
        Some(t) if timing::speech::is_auto(t) => {
            let transcript = job
                .transcript
                .as_deref()
                .map(timing::speech::Transcript::from_arg)
                .transpose()?;
            let auto = timing::speech::timeline_from_audio(
                &job.video,
                transcript.as_ref(),
                fps,
                frames_hint,
                &mut |_, _| {},
            )?;
            report.notes.extend(auto.notes);
            auto.timeline
        }
        Some(t) => Some(timing::load(t, job.format, fps)?),
        None => None,
    };
    let filter_inputs = FilterInputs {
        teeth: job.teeth.clone().map(TeethInput::from_path),
        lips: job.lips.clone().map(LipsInput::Database),
        exclude_person: job.exclude_person.clone(),
        tongue: job.tongue.clone(),
        timeline,
        anchoring: Anchoring::Video {
            path: job.video.clone(),
            reference_frame: job.reference_frame,
        },
        model: job.model.clone(),
        face: job.face,
        more_teeth: job
            .more_teeth
            .iter()
            .cloned()
            .map(TeethInput::from_path)
            .collect(),
        same_teeth: job.same_teeth,
    };
    let filter = FrameFilter::open_cancellable(
        &filter_inputs,
        &job.settings,
        fps,
        info.frames,
        job.cancel.as_ref(),
    )?;
    report.notes.extend(filter.notes().iter().cloned());
    let (mut tracker, tracked, mut filter) = filter.into_parts();
    let out_w = if job.side_by_side {
        info.width * 2
    } else {
        info.width
    };
    if let Some(d) = &job.debug {
        std::fs::create_dir_all(d).map_err(|e| Error::io("creating", d, e))?;
    }
    let mut sink = video::create_sink(&job.out, out_w, info.height, info.rate, Some(&info))?;
    let mut spent = StageTimes {
        setup: started.elapsed().as_secs_f64(),
        ..StageTimes::default()
    };
    let keep_original = job.side_by_side || job.debug.is_some();
    // Three threads joined by short queues, so decoding and tracking the
    // next frame and encoding the previous one overlap the render.
    let (decoded_tx, decoded_rx) = mpsc::sync_channel::<Decoded>(PIPELINE_DEPTH);
    let (render_tx, render_rx) = mpsc::sync_channel::<Rendered>(PIPELINE_DEPTH);
    let (w, h) = (info.width, info.height);
    let cancel = job.cancel.clone();
    std::thread::scope(|scope| -> Result<()> {
        let reader = scope.spawn(move || -> Result<(f64, f64, usize, u32)> {
            let (mut decode, mut landmarks) = (0.0, 0.0);
            let mut tracked = tracked.into_iter();
            loop {
                let t0 = Instant::now();
                let mut frame = RgbImage::new(w, h);
                if !source.read_frame(&mut frame)? || check_cancel(cancel.as_ref()).is_err() {
                    break;
                }
                let t1 = Instant::now();
                let faces = match tracked.next() {
                    Some(faces) => faces,
                    None => tracker.next_frame(&frame),
                };
                landmarks += t1.elapsed().as_secs_f64();
                decode += (t1 - t0).as_secs_f64();
                if decoded_tx.send(Decoded { frame, faces }).is_err() {
                    break;
                }
            }
            Ok((
                decode,
                landmarks,
                tracker.tracker.most_faces_seen(),
                tracker.tracker.faces_named(),
            ))
        });
        let writer = scope.spawn(move || -> Result<(Box<dyn FrameSink>, f64)> {
            let mut encode = 0.0;
            let mut side = RgbImage::new(out_w, h);
            for r in render_rx {
                let t0 = Instant::now();
                match r.original {
                    Some(original) if out_w != w => {
                        image::imageops::replace(&mut side, &original, 0, 0);
                        image::imageops::replace(&mut side, &r.frame, i64::from(w), 0);
                        sink.write_frame(&side)?;
                    }
                    _ => sink.write_frame(&r.frame)?,
                }
                encode += t0.elapsed().as_secs_f64();
            }
            Ok((sink, encode))
        });
        let mut index: u64 = 0;
        let mut filter_time = 0.0;
        let rendered: Result<()> = (|| {
            for Decoded { mut frame, faces } in decoded_rx {
                check_cancel(job.cancel.as_ref())?;
                let original = keep_original.then(|| frame.clone());
                let t0 = Instant::now();
                let outcome = filter.frame(&mut frame, index, &faces)?;
                filter_time += t0.elapsed().as_secs_f64();
                match faces.first() {
                    None => report.frames_without_face.push(index),
                    Some((_, lm)) => {
                        report.teeth_frames += u64::from(outcome.teeth);
                        if let Some(why) = outcome.failed {
                            report.frames_failed.push((index, why));
                        }
                        report.tongue_frames += u64::from(outcome.tongue.is_some());
                        if let (Some(d), Some(o), Some(m)) = (&job.debug, &original, filter.first())
                        {
                            let t1 = Instant::now();
                            debug::write_frame(d, index, o, &frame, lm, m)?;
                            spent.debug += t1.elapsed().as_secs_f64();
                        }
                    }
                }
                let original = if job.side_by_side { original } else { None };
                if render_tx.send(Rendered { frame, original }).is_err() {
                    // The writer stopped: its error is reported below.
                    break;
                }
                index += 1;
                report.frames = index;
                progress(Progress {
                    done: index,
                    total: info.frames,
                });
            }
            Ok(())
        })();
        drop(render_tx);
        let read = reader.join().expect("the decoding thread does not panic");
        let written = writer.join().expect("the encoding thread does not panic");
        rendered?;
        let (decode, landmarks, most, named) = read?;
        report.faces_seen = named;
        report.most_faces_in_a_frame = most;
        report.frames_by_face = filter.processed();
        if most > 1 && !job.face.is_all() {
            report.notes.push(format!(
                "{most} faces were seen in one frame; --face {} processed one, the others are \
                 left as they are (--face all processes every face)",
                job.face
            ));
        }
        let (finished_sink, encode) = written?;
        // A decoder that stopped early because of the cancel must not make a
        // finished-looking output.
        check_cancel(job.cancel.as_ref())?;
        let t0 = Instant::now();
        finished_sink.finish()?;
        spent.decode = decode;
        spent.landmarks = landmarks;
        spent.encode = encode + t0.elapsed().as_secs_f64();
        let r = filter.times();
        spent.composite = r.composite.as_secs_f64();
        spent.synthesis = r.synthesis.as_secs_f64();
        spent.blend = r.blend.as_secs_f64();
        spent.layers = (filter_time - spent.composite - spent.synthesis - spent.blend).max(0.0);
        Ok(())
    })?;
    if let Some((first, why)) = report.frames_failed.first() {
        report.notes.push(format!(
            "{} frames could not be rendered and passed through as they were (first: frame {first}: {why})",
            report.frames_failed.len()
        ));
    }
    report.times = spent;
    Ok(report)
}
