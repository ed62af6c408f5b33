//! The first pass over a clip: its faces followed frame by frame, the
//! closed-mouth frames the skull anchors come from, the widest openings
//! the stand-in teeth photo is chosen among; and what the run sets up from
//! it for the clip (the teeth database, the anchors, the tongue plan).

use std::path::Path;

use super::job::EvalClip;
use crate::error::{Error, Result};
use crate::face::{
    DlibLandmarks, FaceChoice, FaceId, FaceSelector, Landmarks, MultiFaceTracker, TrackerConfig,
};
use crate::pipeline::frame_filter::{plan_tongue, REFERENCE_WINDOW};
use crate::pipeline::tongue_source::TongueSource;
use crate::pipeline::{check_cancel, CancelFlag};
use crate::raster::RgbImage;
use crate::teeth::place::AnchorSource;
use crate::teeth::{self, place, SkullAnchors, TeethDb, TeethDbConfig};
use crate::timing::Format;
use crate::tongue::TonguePlan;
use crate::video::{self, FrameRate};

/// Frames of a clip in which `--face all` counts the faces.
pub const FACES_SCANNED: u64 = 50;

/// Frames with the widest openings tried as the teeth photo; the one whose
/// segmentation finds the most teeth (showing both rows, if any does) is
/// used. A user's photo shows the teeth plainly; among only the 6 widest
/// openings a StyleTalk clip's best showed 67 px of teeth (sty_noem) where
/// its 24 widest hold a frame with 312, and the teeth edges of the four
/// StyleTalk clips came 5.0 px from the real ones (median) against 8.9.
pub const TEETH_PHOTO_CANDIDATES: usize = 24;

/// Frames after the evaluated ones scanned for the teeth photo (so that it
/// is not one of the frames it is measured on; within the evaluated frames
/// only when the clip has no more).
pub const TEETH_PHOTO_SCAN: u64 = 500;

/// The face a run scores, frame after frame: every face followed by name,
/// as `apply` follows them, and the one `--face` names picked.
pub(super) struct FaceFollower {
    tracker: MultiFaceTracker<DlibLandmarks>,
    selector: FaceSelector,
}

impl FaceFollower {
    pub(super) fn new(detector: DlibLandmarks, config: TrackerConfig, choice: FaceChoice) -> Self {
        FaceFollower {
            tracker: MultiFaceTracker::new(detector, config),
            selector: FaceSelector::new(choice),
        }
    }

    /// Starts on another clip, following `choice` (None: the same as
    /// before): its faces are named afresh.
    pub(super) fn restart(&mut self, choice: Option<FaceChoice>) {
        self.tracker.restart();
        self.selector = FaceSelector::new(choice.unwrap_or(self.selector.choice()));
    }

    /// Forgets the faces within a clip (a frame without one): the names
    /// given stay, as the one followed does.
    pub(super) fn reset(&mut self) {
        self.tracker.reset();
    }

    pub(super) fn next_frame(&mut self, img: &RgbImage) -> Option<Landmarks> {
        let faces = self.tracker.next_frame(img);
        self.selector.select(faces).first().map(|f| *f.landmarks())
    }

    fn detector_mut(&mut self) -> &mut DlibLandmarks {
        self.tracker.detector_mut()
    }
}

/// The names of the faces in the first `frames` frames of `clip` (for
/// `--face all`), 0, 1, ... as [`MultiFaceTracker`] gives them; an error
/// naming the clip when they show none.
pub(super) fn faces_of(
    clip: &EvalClip,
    frames: u64,
    detector: DlibLandmarks,
) -> Result<Vec<FaceId>> {
    let mut src = video::open(&clip.video, FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let mut frame = RgbImage::new(info.width, info.height);
    let mut t = MultiFaceTracker::new(detector, TrackerConfig::default());
    let mut n = 0;
    while n < frames && src.read_frame(&mut frame)? {
        t.next_frame(&frame);
        n += 1;
    }
    if t.faces_named() == 0 {
        return Err(Error::NoFace {
            path: clip.video.clone(),
        });
    }
    Ok((0..t.faces_named()).map(FaceId).collect())
}

/// What the first pass learns about a clip.
pub(super) struct Scan {
    pub(super) lms: Vec<Option<Landmarks>>,
    /// The first [`REFERENCE_WINDOW`] frames' landmarks, held-out frames
    /// included: where `apply` looks for the closed-mouth frames.
    pub(super) reference: Vec<Option<Landmarks>>,
    pub(super) width: u32,
    pub(super) height: u32,
    /// The video's frame rate.
    fps: f64,
    /// The container's frame count, if it gives one.
    container_frames: Option<u64>,
    /// The widest-opening frames (index, image, landmarks), widest first:
    /// after the evaluated frames when the clip has more.
    widest: Vec<(usize, RgbImage, Landmarks)>,
}

pub(super) fn scan(
    clip: &EvalClip,
    max_frames: Option<u64>,
    tracker: &mut FaceFollower,
    cancel: Option<&CancelFlag>,
) -> Result<Scan> {
    let mut src = video::open(&clip.video, FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let mut frame = RgbImage::new(info.width, info.height);
    let (mut lms, mut reference) = (Vec::new(), Vec::new());
    // Candidates among the evaluated frames and after them.
    let mut widest: [Vec<(usize, f32, RgbImage, Landmarks)>; 2] = [Vec::new(), Vec::new()];
    let mut index = 0u64;
    while max_frames.map_or(true, |m| index < m + TEETH_PHOTO_SCAN) && src.read_frame(&mut frame)? {
        check_cancel(cancel)?;
        let held_out = max_frames.is_some_and(|m| index >= m);
        let lm = tracker.next_frame(&frame);
        if let Some(l) = &lm {
            let o = place::normalized_opening(l);
            let group = &mut widest[usize::from(held_out)];
            if group.len() < TEETH_PHOTO_CANDIDATES || o > group[group.len() - 1].1 {
                group.push((index as usize, o, frame.clone(), *l));
                group.sort_by(|a, b| b.1.total_cmp(&a.1));
                group.truncate(TEETH_PHOTO_CANDIDATES);
            }
        }
        if reference.len() < REFERENCE_WINDOW {
            reference.push(lm);
        }
        if !held_out {
            lms.push(lm);
        }
        index += 1;
    }
    let [inside, outside] = widest;
    let widest = if outside.is_empty() { inside } else { outside };
    tracker.restart(None);
    if lms.iter().all(Option::is_none) {
        return Err(Error::NoFace {
            path: clip.video.clone(),
        });
    }
    Ok(Scan {
        lms,
        reference,
        width: info.width,
        height: info.height,
        fps: info.rate.fps(),
        container_frames: info.frames.filter(|&f| f > 0),
        widest: widest.into_iter().map(|(f, _, i, l)| (f, i, l)).collect(),
    })
}

/// The skull anchors as `apply` measures them: the median over the
/// closed-mouth frames among `lms`, the clip's first [`REFERENCE_WINDOW`]
/// frames (also those after the evaluated ones: `apply` sees a whole video).
pub(super) fn anchors(
    lms: &[Option<Landmarks>],
    db: &TeethDb,
    notes: &mut Vec<String>,
) -> Option<SkullAnchors> {
    let (a, source) = SkullAnchors::from_clip(lms, db.geometry())?;
    let of = lms.len();
    notes.push(match source {
        AnchorSource::Median(n) => {
            format!("teeth anchored at the median of {n} closed-mouth frames of the first {of}")
        }
        AnchorSource::Frame(f) => format!("teeth anchored at frame {f} of the first {of}"),
    });
    Some(a)
}

/// The clip's teeth database and, when it comes from one of the clip's
/// frames, that frame's index.
pub(super) fn teeth_db(
    clip: &EvalClip,
    scan: &Scan,
    tracker: &mut FaceFollower,
    notes: &mut Vec<String>,
) -> Result<(Option<TeethDb>, Option<usize>)> {
    if let Some(p) = &clip.teeth {
        let (db, r) = teeth::build_from_photo(p, tracker.detector_mut(), None)?;
        notes.push(format!("teeth from {}", p.display()));
        notes.extend(r.warnings);
        return Ok((Some(db), None));
    }
    let mut failures = Vec::new();
    // Both rows first (a user's teeth photo shows both), then the most teeth.
    struct Candidate {
        frame: usize,
        score: (bool, usize),
        db: TeethDb,
        warnings: Vec<String>,
    }
    let mut best: Option<Candidate> = None;
    for (f, img, lm) in &scan.widest {
        let name = format!("{} frame {f}", clip.video.display());
        match TeethDb::build(img, lm, &TeethDbConfig::default(), &name) {
            Ok((db, r)) => {
                let area = (db.meta.has_lower, r.upper_area + r.lower_area);
                if best.as_ref().map_or(true, |b| area > b.score) {
                    best = Some(Candidate {
                        frame: *f,
                        score: area,
                        db,
                        warnings: r.warnings,
                    });
                }
            }
            Err(e) => failures.push(format!("frame {f}: {e}")),
        }
    }
    if let Some(Candidate {
        frame: f,
        score: (_, area),
        db,
        warnings,
    }) = best
    {
        let held_out = scan.lms.len() <= f;
        notes.push(format!(
            "teeth from the clip's own frame {f} ({}; the most teeth, {area} px, among the {} \
             widest openings, both rows preferred; stands in for the user's photo)",
            if held_out {
                "after the evaluated frames"
            } else {
                "one of the evaluated frames: the clip has no more"
            },
            scan.widest.len()
        ));
        notes.extend(warnings);
        return Ok((Some(db), Some(f)));
    }
    notes.push(format!(
        "no teeth inserted: no usable teeth photo ({})",
        failures.join("; ")
    ));
    Ok((None, None))
}

/// The tongue plan of the clip's timing file, as `apply` makes it: over the
/// container's frames (the timeline's end if it gives none), for the
/// built-in tongue's catalogue.
pub(super) fn tongue_plan(
    clip: &EvalClip,
    timing_file: &Path,
    scan: &Scan,
    tongue: &TongueSource,
    notes: &mut Vec<String>,
) -> Result<Option<TonguePlan>> {
    let frames = scan
        .container_frames
        .map_or(0, |f| u32::try_from(f).unwrap_or(u32::MAX));
    let (plan, warnings) = if crate::timing::speech::is_auto(timing_file) {
        let transcript = clip
            .transcript
            .as_deref()
            .map(crate::timing::speech::Transcript::from_arg)
            .transpose()?;
        let auto = crate::timing::speech::timeline_from_audio(
            &clip.video,
            transcript.as_ref(),
            scan.fps,
            frames,
            &mut |_, _| {},
        )?;
        notes.extend(auto.notes);
        let Some(tl) = auto.timeline else {
            return Ok(None);
        };
        crate::pipeline::frame_filter::plan_timeline(&tl, scan.fps, frames, tongue)?
    } else {
        plan_tongue(timing_file, Format::Auto, scan.fps, frames, tongue)?
    };
    notes.push(format!(
        "tongue planned from {} ({} groups)",
        timing_file.display(),
        plan.groups.len()
    ));
    notes.extend(warnings);
    Ok(Some(plan))
}
