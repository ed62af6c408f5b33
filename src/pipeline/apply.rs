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
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Instant;

use super::filter::MouthFilter;
use super::render::{FrameRenderer, RenderConfig};
use super::tongue_source::TongueSource;
use super::{check_cancel, debug, CancelFlag, Progress};
use crate::db::{Database, LayerKind};
use crate::error::{Error, Result};
use crate::face::{DlibLandmarks, FaceTracker, Landmarks, TrackerConfig};
use crate::output::ensure_not_input;
use crate::raster::RgbImage;
use crate::synthesis::LipCrops;
use crate::teeth::place::AnchorSource;
use crate::teeth::place::TeethAnchoring;
use crate::teeth::{self, SkullAnchors, TeethDb, TeethPlacer};
use crate::timing::{self, Format};
use crate::tongue::TonguePlan;
use crate::video::{self, frame_dir, FrameRate, FrameSink};

/// What to run.
#[derive(Debug, Clone)]
pub struct ApplyJob {
    /// The input animation.
    pub video: PathBuf,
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
    /// Upper teeth shown below the closed lip line, px at the working scale
    /// (see [`teeth::place::REST_INCISAL_DISPLAY`]; 0 is the paper's setting).
    pub rest_incisal_display: f32,
    /// Where the teeth's skull anchors come from.
    pub teeth_anchoring: TeethAnchoring,
    /// The lip database (None: no re-synthesis).
    pub lips: Option<PathBuf>,
    /// Use only lip entries of other people than this one.
    pub exclude_person: Option<String>,
    /// The tongue database (None: the built-in procedural tongue).
    pub tongue: Option<PathBuf>,
    /// The output video.
    pub out: PathBuf,
    /// Write input | output side by side.
    pub side_by_side: bool,
    /// The landmark model.
    pub model: Option<PathBuf>,
    /// Per-frame render settings.
    pub render: RenderConfig,
    /// Tracking settings.
    pub tracker: TrackerConfig,
    /// Look of the built-in tongue; its brightness also scales a tongue
    /// database's images.
    pub tongue_style: crate::tongue::procedural::TongueStyle,
    /// Hue turn of the tongue in degrees (METHOD 5), built-in or database.
    pub tongue_hue: f32,
    /// Write each frame's layers and landmarks as PNG into this folder.
    pub debug: Option<PathBuf>,
    /// Stops the job between frames when set (see [`CancelFlag`]).
    pub cancel: Option<CancelFlag>,
}

/// Frames searched for the closed-mouth reference (10 s at 25 fps).
pub const REFERENCE_WINDOW: usize = 250;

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
    /// Where the time went.
    pub times: StageTimes,
}

/// Frames in flight between the decoding, rendering and encoding threads.
const PIPELINE_DEPTH: usize = 2;

/// A decoded frame and its landmarks (None: no face).
struct Decoded {
    frame: RgbImage,
    lm: Option<Landmarks>,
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

/// Skull anchors from the closed-mouth frames among the first
/// [`REFERENCE_WINDOW`] frames (the median over every frame within 1 px of
/// the smallest opening), or from the given frame.
///
/// Also returns the landmarks of the frames it tracked, and leaves the
/// tracker where it stopped: the main pass takes those frames' landmarks
/// from here and tracks on from the next frame, with the same result as
/// tracking the clip again from the start (the tracker is deterministic),
/// at none of the cost.
fn teeth_anchors(
    job: &ApplyJob,
    db: &TeethDb,
    tracker: &mut FaceTracker<DlibLandmarks>,
    notes: &mut Vec<String>,
) -> Result<(SkullAnchors, Vec<Option<Landmarks>>)> {
    let mut src = video::open(&job.video, FrameRate::new(25, 1))?;
    let mut frame = RgbImage::new(1, 1);
    let mut lms: Vec<Option<Landmarks>> = Vec::new();
    let limit = job.reference_frame.map_or(REFERENCE_WINDOW, |f| f + 1);
    while lms.len() < limit && src.read_frame(&mut frame)? {
        // Up to 250 frames of tracking: a Ctrl-C must not wait for them.
        check_cancel(job.cancel.as_ref())?;
        lms.push(tracker.next_frame(&frame).map(|t| t.face.landmarks));
    }
    let no_face = || Error::NoFace {
        path: job.video.clone(),
    };
    if let Some(f) = job.reference_frame {
        let lm = lms.get(f).copied().flatten().ok_or_else(no_face)?;
        notes.push(format!("teeth reference: frame {f} (given)"));
        return Ok((SkullAnchors::from_closed_mouth(&lm, db.geometry()), lms));
    }
    match SkullAnchors::from_clip(&lms, db.geometry()) {
        Some((a, AnchorSource::Median(n))) => {
            notes.push(format!(
                "teeth reference: median of {n} closed-mouth frames"
            ));
            Ok((a, lms))
        }
        Some((a, AnchorSource::Frame(f))) => {
            notes.push(format!("teeth reference: frame {f}"));
            Ok((a, lms))
        }
        None => Err(no_face()),
    }
}

/// The frame renderer with the lip database loaded and its search
/// structures made (the longest part of the set-up, run beside the rest),
/// then the search index around the mouth built until `stop` is set (the
/// rest of the set-up runs on one core; this uses the other).
fn renderer_for(job: &ApplyJob, stop: &AtomicBool) -> Result<FrameRenderer> {
    let lips = match &job.lips {
        Some(p) => Some(Arc::new(lip_crops(
            &Database::open(p)?,
            job.exclude_person.as_deref(),
            job.cancel.as_ref(),
        )?)),
        None => None,
    };
    let renderer = FrameRenderer::new(job.render.clone(), lips)?;
    renderer.prebuild_search(stop);
    Ok(renderer)
}

/// The tongue plan of a clip from its timing file: the file in `format`
/// at `fps`, planned over the container's `frames` (0: unknown, the
/// timeline's own end), with what the user should be told (the plan's
/// warnings, replaced groups). `apply` and the evaluation plan alike.
pub fn plan_tongue(
    timing_file: &std::path::Path,
    format: Format,
    fps: f64,
    frames: u32,
    tongue: &TongueSource,
) -> Result<(TonguePlan, Vec<String>)> {
    let timeline = timing::load(timing_file, format, fps)?;
    plan_timeline(&timeline, fps, frames, tongue)
}

/// The tongue plan of a [`Timeline`](crate::timing::Timeline), as
/// [`plan_tongue`] makes it, with a note when the timing is longer than
/// the video or ends well before it (both lengths given).
pub fn plan_timeline(
    timeline: &crate::timing::Timeline,
    fps: f64,
    frames: u32,
    tongue: &TongueSource,
) -> Result<(TonguePlan, Vec<String>)> {
    let mut notes = Vec::new();
    let end = timeline.end_frame();
    if frames > 0 && (end > frames || f64::from(frames - end.min(frames)) / fps > 1.0) {
        notes.push(format!(
            "the timing {} lasts {:.2} s ({end} frames) and the video {:.2} s ({frames} frames){}",
            timeline.source.display(),
            f64::from(end) / fps,
            f64::from(frames) / fps,
            if end > frames {
                ": syllables after the video's end are dropped"
            } else {
                ": the rest of the video has no tongue"
            }
        ));
    }
    let frames = if frames > 0 {
        frames
    } else {
        timeline.end_frame().max(1)
    };
    let plan = TonguePlan::new(timeline, frames, &tongue.catalogue())?;
    notes.extend(plan.warnings.iter().cloned());
    for s in &plan.substitutions {
        notes.push(format!("tongue group {} replaced by {}", s.wanted, s.used));
    }
    Ok((plan, notes))
}

/// The RGB crops of a lip database as a contiguous [`LipCrops`] view,
/// leaving out the entries of `exclude_person`. Stops with
/// [`Error::Cancelled`] between entries once `cancel` is set (a database
/// of the paper's size takes a second or more to check and copy).
pub fn lip_crops(
    db: &Database,
    exclude_person: Option<&str>,
    cancel: Option<&CancelFlag>,
) -> Result<LipCrops> {
    let mut bytes = Vec::new();
    let mut n = 0;
    let (mut w, mut h) = (0, 0);
    for (i, e) in db.entries().iter().enumerate() {
        check_cancel(cancel)?;
        if e.kind != LayerKind::LipRgb || Some(e.person.as_str()) == exclude_person {
            continue;
        }
        if n == 0 {
            (w, h) = (e.width, e.height);
        } else if (e.width, e.height) != (w, h) {
            return Err(Error::DbFormat {
                path: db.path().to_path_buf(),
                what: format!(
                    "entry {i} is {}x{}, the first lip crop {w}x{h}",
                    e.width, e.height
                ),
            });
        }
        bytes.extend_from_slice(db.pixels(i)?);
        n += 1;
    }
    if n == 0 {
        return Err(Error::DbFormat {
            path: db.path().to_path_buf(),
            what: "holds no lip crops (of other people)".into(),
        });
    }
    LipCrops::from_bytes(w as usize, h as usize, n, bytes)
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
    inputs.extend(job.tongue.iter().cloned());
    ensure_not_input(&job.out, &inputs)?;
    let started = Instant::now();
    // The lip database and its search structures load on their own thread
    // while this one probes the video, builds the teeth and tracks the
    // reference frames.
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let renderer = scope.spawn(|| renderer_for(job, &stop));
        let report = run_with(job, progress, started, || {
            stop.store(true, Ordering::Relaxed);
            renderer
                .join()
                .expect("loading the lip database does not panic")
        });
        // An early error must not wait for a whole prebuild.
        stop.store(true, Ordering::Relaxed);
        report
    })
}

/// [`run`] once the lip database's loading has started: `renderer` waits
/// for it.
fn run_with(
    job: &ApplyJob,
    progress: &mut dyn FnMut(Progress),
    started: Instant,
    renderer: impl FnOnce() -> Result<FrameRenderer>,
) -> Result<ApplyReport> {
    let mut source = video::open(&job.video, FrameRate::new(25, 1))?;
    let info = source.info().clone();
    let mut report = ApplyReport::default();
    let frames_hint = info.frames.unwrap_or(0) as u32;
    // Clip level: the tongue plan.
    let tongue = match &job.tongue {
        Some(p) => TongueSource::database(Database::open(p)?)?
            .with_look(job.tongue_style.brightness, job.tongue_hue),
        None => TongueSource::builtin(job.tongue_style.clone())?.with_look(1.0, job.tongue_hue),
    };
    let plan = match &job.timing {
        Some(t) if timing::speech::is_auto(t) => {
            let transcript = job
                .transcript
                .as_deref()
                .map(timing::speech::Transcript::from_arg)
                .transpose()?;
            let auto = timing::speech::timeline_from_audio(
                &job.video,
                transcript.as_ref(),
                info.rate.fps(),
                frames_hint,
                &mut |_, _| {},
            )?;
            report.notes.extend(auto.notes);
            match auto.timeline {
                Some(tl) => {
                    let (plan, notes) = plan_timeline(&tl, info.rate.fps(), frames_hint, &tongue)?;
                    report.notes.extend(notes);
                    Some(plan)
                }
                None => None,
            }
        }
        Some(t) => {
            let (plan, notes) = plan_tongue(t, job.format, info.rate.fps(), frames_hint, &tongue)?;
            report.notes.extend(notes);
            Some(plan)
        }
        None => None,
    };
    let dlib = DlibLandmarks::new(job.model.as_deref())?;
    let mut cfg = job.tracker.clone();
    cfg.fps = info.rate.fps();
    let mut tracker = FaceTracker::new(dlib, cfg);
    let teeth_db = match &job.teeth {
        Some(p) if frame_dir::is_still_image(p) => {
            // Built at the working scale: the render works in the
            // face-aligned crop, which normalises the animation's scale.
            let (db, r) = teeth::build_from_photo(p, tracker.detector_mut(), None)?;
            report.notes.extend(r.warnings);
            Some(db)
        }
        Some(p) => Some(TeethDb::open(p)?),
        None => None,
    };
    let mut tracked = Vec::new();
    let placer = match &teeth_db {
        Some(db) => {
            let (anchors, lms) = teeth_anchors(job, db, &mut tracker, &mut report.notes)?;
            tracked = lms;
            let anchors = job
                .teeth_anchoring
                .anchors(anchors, &db.meta, job.rest_incisal_display);
            report
                .notes
                .extend(job.teeth_anchoring.describe(&db.meta).map(String::from));
            Some(TeethPlacer::with_anchors(db, anchors))
        }
        None => None,
    };
    let renderer = renderer()?;
    let out_w = if job.side_by_side {
        info.width * 2
    } else {
        info.width
    };
    if let Some(d) = &job.debug {
        std::fs::create_dir_all(d).map_err(|e| Error::io("creating", d, e))?;
    }
    let mut filter = MouthFilter::new(renderer, placer, plan, tongue);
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
        let reader = scope.spawn(move || -> Result<(f64, f64, usize)> {
            let (mut decode, mut landmarks) = (0.0, 0.0);
            let mut tracked = tracked.into_iter();
            loop {
                let t0 = Instant::now();
                let mut frame = RgbImage::new(w, h);
                if !source.read_frame(&mut frame)? || check_cancel(cancel.as_ref()).is_err() {
                    break;
                }
                let t1 = Instant::now();
                let lm = match tracked.next() {
                    Some(lm) => lm,
                    None => tracker.next_frame(&frame).map(|t| t.face.landmarks),
                };
                landmarks += t1.elapsed().as_secs_f64();
                decode += (t1 - t0).as_secs_f64();
                if decoded_tx.send(Decoded { frame, lm }).is_err() {
                    break;
                }
            }
            Ok((decode, landmarks, tracker.most_faces_seen()))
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
            for Decoded { mut frame, lm } in decoded_rx {
                check_cancel(job.cancel.as_ref())?;
                let original = keep_original.then(|| frame.clone());
                match lm {
                    None => {
                        report.frames_without_face.push(index);
                        filter.reset();
                    }
                    Some(lm) => {
                        let t0 = Instant::now();
                        let outcome = filter.frame(&mut frame, index, &lm)?;
                        filter_time += t0.elapsed().as_secs_f64();
                        report.teeth_frames += u64::from(outcome.teeth);
                        report.tongue_frames += u64::from(outcome.tongue.is_some());
                        if let (Some(d), Some(o)) = (&job.debug, &original) {
                            let t1 = Instant::now();
                            debug::write_frame(d, index, o, &frame, &lm, &filter)?;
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
        let (decode, landmarks, faces) = read?;
        if faces > 1 {
            report.notes.push(format!(
                "{faces} faces were seen in one frame; one was processed: the largest at the \
                 start, followed from frame to frame; the others are left as they are"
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
        let r = filter.renderer().times();
        spent.composite = r.composite.as_secs_f64();
        spent.synthesis = r.synthesis.as_secs_f64();
        spent.blend = r.blend.as_secs_f64();
        spent.layers = (filter_time - spent.composite - spent.synthesis - spent.blend).max(0.0);
        Ok(())
    })?;
    report.times = spent;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::db::{DbWriter, Entry};

    /// A lip database of three crops, two people.
    fn small_lip_db(dir: &std::path::Path) -> Database {
        let path = dir.join("lips.imdb");
        let mut w = DbWriter::create(&path, "test lips").unwrap();
        for (k, person) in ["a", "b", "a"].into_iter().enumerate() {
            let img = RgbImage::from_pixel(
                crate::db::CROP_WIDTH,
                crate::db::CROP_HEIGHT,
                image::Rgb([k as u8 * 40, 90, 200]),
            );
            w.push_rgb(Entry::new(LayerKind::LipRgb, person), &img)
                .unwrap();
        }
        w.finish().unwrap();
        Database::open(&path).unwrap()
    }

    #[test]
    fn lip_crops_leave_out_a_person_and_stop_when_cancelled() {
        let dir = tempfile::tempdir().unwrap();
        let db = small_lip_db(dir.path());
        assert_eq!(lip_crops(&db, None, None).unwrap().len(), 3);
        let others = lip_crops(&db, Some("a"), None).unwrap();
        assert_eq!(others.len(), 1);
        assert_eq!(others.crop(0)[0], 40, "the crop of person b");
        let flag: CancelFlag = std::sync::Arc::new(AtomicBool::new(false));
        assert_eq!(lip_crops(&db, None, Some(&flag)).unwrap().len(), 3);
        flag.store(true, Ordering::Relaxed);
        assert!(matches!(
            lip_crops(&db, None, Some(&flag)),
            Err(Error::Cancelled)
        ));
    }
}
