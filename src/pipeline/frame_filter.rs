//! The whole filter on frames in memory: [`FrameFilter`] tracks the face,
//! anchors the teeth, plans the tongue and renders each frame it is given,
//! for programs that hold frames between a generator and its writer.
//!
//! It is what [`apply`](super::apply) runs between its decoder and its
//! encoder, so a program that feeds it a clip's frames gets `apply`'s
//! frames. The one thing a stream cannot know in advance is where the
//! clip's closed-mouth frames are, which anchor the teeth to the skull
//! (METHOD 4.2): [`Anchoring`] says whether the filter measures them on the
//! frames as they come, on frames given beforehand, or on a video's first
//! frames.
//!
//! ```no_run
//! use innermouth::pipeline::frame_filter::{FilterInputs, FrameFilter};
//! use innermouth::pipeline::settings::Preset;
//! # fn main() -> innermouth::Result<()> {
//! let inputs = FilterInputs::default()
//!     .teeth("smile.jpg")
//!     .lips("lips.imdb");
//! let mut filter = FrameFilter::open(&inputs, &Preset::Improved.settings(), 25.0, None)?;
//! let mut frame = innermouth::raster::read_rgb("frame.png")?;
//! let outcome = filter.process(&mut frame)?;
//! println!("teeth: {}", outcome.teeth);
//! # Ok(()) }
//! ```

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::faces::{FaceFilters, FaceState, FaceTemplate, Measuring};
use super::filter::{FrameOutcome, MouthFilter};
use super::render::FrameRenderer;
use super::settings::FilterSettings;
use super::tongue_source::TongueSource;
use super::{check_cancel, CancelFlag};
use crate::db::Database;
use crate::error::{Error, Result};
use crate::face::{
    DlibLandmarks, FaceChoice, FaceId, FaceSelector, Landmarks, MultiFaceTracker, TrackerConfig,
};
use crate::raster::RgbImage;
use crate::synthesis::LipCrops;
use crate::teeth::place::AnchorSource;
use crate::teeth::{self, SkullAnchors, TeethDb};
use crate::timing::{self, Format, Timeline};
use crate::tongue::TonguePlan;
use crate::video::{self, frame_dir, FrameRate};

/// Frames searched for the closed-mouth reference (10 s at 25 fps).
pub const REFERENCE_WINDOW: usize = 250;

/// Where the teeth come from.
#[derive(Debug, Clone)]
pub enum TeethInput {
    /// A frontal photo showing them (PNG/JPEG), built into a database at
    /// the working scale.
    Photo(PathBuf),
    /// A teeth database (`innermouth teeth build`).
    Database(PathBuf),
    /// A database already built or opened.
    Opened(Arc<TeethDb>),
}

impl TeethInput {
    /// A photo or a database, as the file's extension says.
    #[must_use]
    pub fn from_path(path: impl Into<PathBuf>) -> Self {
        let path = path.into();
        if frame_dir::is_still_image(&path) {
            TeethInput::Photo(path)
        } else {
            TeethInput::Database(path)
        }
    }
}

/// Where the lip database comes from.
#[derive(Debug, Clone)]
pub enum LipsInput {
    /// A lip database file (`innermouth db lip build`).
    Database(PathBuf),
    /// Crops already loaded.
    Opened(Arc<LipCrops>),
}

/// Where the closed-mouth frames that anchor the teeth come from.
#[derive(Debug, Clone, Default)]
pub enum Anchoring {
    /// The frames as they come: over the first [`REFERENCE_WINDOW`]
    /// frames, the anchors are those of the closed-mouth frames seen so far
    /// (so they settle once the mouth has closed), then they stay.
    #[default]
    AsTheyCome,
    /// The first [`REFERENCE_WINDOW`] frames of this video (or its frame
    /// `reference_frame`), measured when the filter is opened. The filter
    /// is then to be given this video from its first frame: the landmarks
    /// of the frames measured are kept and used, not tracked again.
    Video {
        /// The video.
        path: PathBuf,
        /// The closed-mouth frame to anchor at (None: found).
        reference_frame: Option<usize>,
    },
}

/// What the filter is made of. `Default` is nothing: no teeth, no lip
/// re-synthesis, the built-in tongue and no timing (no tongue shown).
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
pub struct FilterInputs {
    /// The teeth (None: none inserted).
    pub teeth: Option<TeethInput>,
    /// The lip database (None: no re-synthesis).
    pub lips: Option<LipsInput>,
    /// Use only lip entries of other people than this one.
    pub exclude_person: Option<String>,
    /// A tongue database (None: the built-in tongue).
    pub tongue: Option<PathBuf>,
    /// The syllable timing (None: no tongue).
    pub timeline: Option<Timeline>,
    /// Where the teeth's anchors come from.
    pub anchoring: Anchoring,
    /// The landmark model (None: `$INNERMOUTH_LANDMARK_MODEL`, else the
    /// system's).
    pub model: Option<PathBuf>,
    /// Which faces are processed. Default: [`FaceChoice::Largest`].
    pub face: FaceChoice,
    /// With [`FaceChoice::All`], the teeth of the second, third... face
    /// (left to right at the first frame that shows them all; `teeth` is
    /// the first's). Default: none.
    pub more_teeth: Vec<TeethInput>,
    /// With [`FaceChoice::All`] and one `teeth`, give every face those
    /// teeth (without it one photo for several faces is refused). Default:
    /// false.
    pub same_teeth: bool,
}

impl FilterInputs {
    /// With the teeth of this photo or database (the extension says which).
    #[must_use]
    pub fn teeth(mut self, path: impl Into<PathBuf>) -> Self {
        self.teeth = Some(TeethInput::from_path(path));
        self
    }

    /// With this teeth database.
    #[must_use]
    pub fn teeth_db(mut self, db: Arc<TeethDb>) -> Self {
        self.teeth = Some(TeethInput::Opened(db));
        self
    }

    /// With this lip database file.
    #[must_use]
    pub fn lips(mut self, path: impl Into<PathBuf>) -> Self {
        self.lips = Some(LipsInput::Database(path.into()));
        self
    }

    /// With these lip crops.
    #[must_use]
    pub fn lip_crops(mut self, crops: Arc<LipCrops>) -> Self {
        self.lips = Some(LipsInput::Opened(crops));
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

    /// With this syllable timing.
    #[must_use]
    pub fn timeline(mut self, timeline: Timeline) -> Self {
        self.timeline = Some(timeline);
        self
    }

    /// With the teeth anchored as `anchoring` says.
    #[must_use]
    pub fn anchoring(mut self, anchoring: Anchoring) -> Self {
        self.anchoring = anchoring;
        self
    }

    /// With this landmark model.
    #[must_use]
    pub fn model(mut self, path: impl Into<PathBuf>) -> Self {
        self.model = Some(path.into());
        self
    }

    /// Processing the faces `choice` names.
    #[must_use]
    pub fn face(mut self, choice: FaceChoice) -> Self {
        self.face = choice;
        self
    }

    /// With the teeth of this photo or database for the next face (left
    /// to right) after those given.
    #[must_use]
    pub fn more_teeth(mut self, path: impl Into<PathBuf>) -> Self {
        self.more_teeth.push(TeethInput::from_path(path));
        self
    }

    /// Giving every face the one `teeth` (`true`).
    #[must_use]
    pub fn same_teeth(mut self, yes: bool) -> Self {
        self.same_teeth = yes;
        self
    }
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
    let mut fitting = None;
    if frames > 0 && (end > frames || f64::from(frames - end.min(frames)) / fps > 1.0) {
        let beyond = timeline
            .syllables
            .iter()
            .filter(|s| s.start_frame >= frames)
            .count();
        notes.push(format!(
            "the timing {} lasts {:.2} s ({end} frames) and the video {:.2} s ({frames} frames){}",
            timeline.source.display(),
            f64::from(end) / fps,
            f64::from(frames) / fps,
            if end <= frames {
                ": the rest of the video has no tongue".to_string()
            } else if beyond > 0 {
                format!(
                    ": {beyond} of its {} syllables start after the video's end and are dropped",
                    timeline.syllables.len()
                )
            } else {
                ": the last syllable is cut at the video's end".to_string()
            }
        ));
        if beyond > 0 {
            let mut t = timeline.clone();
            t.syllables.retain(|s| s.start_frame < frames);
            fitting = Some(t);
        }
    }
    let timeline = fitting.as_ref().unwrap_or(timeline);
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

/// The filter over a stream of frames (see the module docs).
#[derive(Debug)]
pub struct FrameFilter {
    tracker: FaceTracks,
    /// The faces processed in the first frames, tracked when the filter
    /// was opened.
    tracked: VecDeque<Vec<(FaceId, Landmarks)>>,
    faces: FaceFilters,
    /// The tracking settings at the stream's frame rate.
    tracker_config: TrackerConfig,
    model: Option<PathBuf>,
    index: u64,
    notes: Vec<String>,
}

/// The faces of a stream and the choice of those processed.
#[derive(Debug)]
pub(crate) struct FaceTracks {
    pub(crate) tracker: MultiFaceTracker<DlibLandmarks>,
    pub(crate) selector: FaceSelector,
}

impl FaceTracks {
    /// The faces processed in the next frame of the stream, `frame`.
    pub(crate) fn next_frame(&mut self, frame: &RgbImage) -> Vec<(FaceId, Landmarks)> {
        let faces = self.tracker.next_frame(frame);
        self.selector
            .select(faces)
            .into_iter()
            .map(|f| (f.id, *f.landmarks()))
            .collect()
    }
}

impl FrameFilter {
    /// Opens every input and builds the filter for a video at `fps` of
    /// `frames` frames (None: unknown; the timing's own end). The lip
    /// database loads on another thread meanwhile. Stops with
    /// [`Error::Cancelled`] once `cancel` is set.
    pub fn open(
        inputs: &FilterInputs,
        settings: &FilterSettings,
        fps: f64,
        frames: Option<u64>,
    ) -> Result<Self> {
        Self::open_cancellable(inputs, settings, fps, frames, None)
    }

    /// [`FrameFilter::open`], stopping with [`Error::Cancelled`] once
    /// `cancel` is set.
    pub fn open_cancellable(
        inputs: &FilterInputs,
        settings: &FilterSettings,
        fps: f64,
        frames: Option<u64>,
        cancel: Option<&CancelFlag>,
    ) -> Result<Self> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(Error::Invalid {
                what: "frame rate",
                value: fps.to_string(),
                expected: "a positive number of frames per second".into(),
            });
        }
        let stop = AtomicBool::new(false);
        std::thread::scope(|scope| {
            let renderer = scope.spawn(|| renderer_for(inputs, settings, cancel, &stop));
            let built = Self::build(inputs, settings, fps, frames, cancel, || {
                stop.store(true, Ordering::Relaxed);
                renderer
                    .join()
                    .expect("loading the lip database does not panic")
            });
            // An early error must not wait for a whole prebuild.
            stop.store(true, Ordering::Relaxed);
            built
        })
    }

    /// [`FrameFilter::open`] once the lip database's loading has started:
    /// `renderer` waits for it.
    fn build(
        inputs: &FilterInputs,
        settings: &FilterSettings,
        fps: f64,
        frames: Option<u64>,
        cancel: Option<&CancelFlag>,
        renderer: impl FnOnce() -> Result<FrameRenderer>,
    ) -> Result<Self> {
        let mut notes = Vec::new();
        let mut template = FaceTemplate {
            settings: settings.clone(),
            lips: None,
            plan: None,
            tongue: inputs.tongue.clone(),
        };
        let tongue = template.tongue_source()?;
        let frames_hint = frames.map_or(0, |f| u32::try_from(f).unwrap_or(u32::MAX));
        if let Some(tl) = &inputs.timeline {
            let (plan, n) = plan_timeline(tl, fps, frames_hint, &tongue)?;
            notes.extend(n);
            template.plan = Some(plan);
        }
        let dlib = DlibLandmarks::new(inputs.model.as_deref())?;
        let mut tracker_config = settings.tracker.clone();
        tracker_config.fps = fps;
        let mut tracks = FaceTracks {
            tracker: MultiFaceTracker::new(dlib, tracker_config.clone()),
            selector: FaceSelector::new(inputs.face),
        };
        let mut teeth_dbs = Vec::new();
        for t in inputs.teeth.iter().chain(&inputs.more_teeth) {
            teeth_dbs.push(match t {
                TeethInput::Photo(p) => {
                    // Built at the working scale: the render works in the
                    // face-aligned crop, which normalises the animation's scale.
                    let (db, r) = teeth::build_from_photo(p, tracks.tracker.detector_mut(), None)?;
                    notes.extend(r.warnings);
                    Arc::new(db)
                }
                TeethInput::Database(p) => Arc::new(TeethDb::open(p)?),
                TeethInput::Opened(db) => db.clone(),
            });
        }
        check_teeth_count(inputs, teeth_dbs.len(), None)?;
        if let Some(db) = teeth_dbs.first() {
            notes.extend(
                settings
                    .teeth_anchoring
                    .describe(&db.meta)
                    .map(String::from),
            );
        }
        let per_face = inputs.face.is_all();
        let mut tracked = VecDeque::new();
        // The faces whose filters are made now: (face, teeth, anchors).
        let mut made: Vec<(FaceId, Option<Arc<TeethDb>>, Option<SkullAnchors>)> = Vec::new();
        let mut by_face = BTreeMap::new();
        let mut for_others = None;
        let mut refuse_second = false;
        match &inputs.anchoring {
            _ if teeth_dbs.is_empty() => {
                if !per_face {
                    made.push((FaceId(0), None, None));
                }
            }
            Anchoring::AsTheyCome if per_face => {
                for (k, db) in teeth_dbs.iter().enumerate() {
                    by_face.insert(FaceId(k as u32), db.clone());
                }
                if inputs.same_teeth {
                    for_others = teeth_dbs.first().cloned();
                }
                refuse_second = teeth_dbs.len() == 1 && !inputs.same_teeth;
            }
            Anchoring::AsTheyCome => made.push((FaceId(0), teeth_dbs.first().cloned(), None)),
            Anchoring::Video {
                path,
                reference_frame,
            } => {
                let seen = track_video(path, *reference_frame, &mut tracks, cancel)?;
                let order = faces_left_to_right(&seen);
                if per_face {
                    check_teeth_count(inputs, teeth_dbs.len(), Some(order.len()))?;
                }
                let keyed: Vec<(FaceId, Arc<TeethDb>)> = if per_face {
                    order
                        .iter()
                        .enumerate()
                        .map(|(k, id)| (*id, teeth_dbs[k.min(teeth_dbs.len() - 1)].clone()))
                        .collect()
                } else {
                    vec![(FaceId(0), teeth_dbs[0].clone())]
                };
                if keyed.is_empty() {
                    return Err(Error::NoFace { path: path.clone() });
                }
                if inputs.same_teeth {
                    for_others = teeth_dbs.first().cloned();
                }
                for (id, db) in keyed {
                    // The face's own frames (the face chosen, frame by
                    // frame, when one is processed).
                    let lms: Vec<Option<Landmarks>> = seen
                        .iter()
                        .map(|f| {
                            f.iter()
                                .find(|(i, _)| !per_face || *i == id)
                                .map(|(_, lm)| *lm)
                        })
                        .collect();
                    match measure_anchors(&lms, *reference_frame, &db) {
                        Some((anchors, how)) => {
                            notes.push(if per_face && order.len() > 1 {
                                format!("face {id}: {how}")
                            } else {
                                how
                            });
                            made.push((id, Some(db), Some(anchors)));
                        }
                        None if !per_face => return Err(Error::NoFace { path: path.clone() }),
                        None => made.push((id, Some(db), None)),
                    }
                }
                tracked = seen.into();
            }
        }
        let renderer = renderer()?;
        template.lips = renderer.lips().cloned();
        // The first face renders with the renderer whose search structures
        // were built meanwhile (they live in the shared lip database).
        let mut first = Some((renderer, tongue));
        let mut states = BTreeMap::new();
        for (id, db, anchors) in made {
            let (renderer, tongue) = match first.take() {
                Some(f) => f,
                None => (
                    FrameRenderer::new(settings.render.clone(), template.lips.clone())?,
                    template.tongue_source()?,
                ),
            };
            let mut state = FaceState {
                mouth: MouthFilter::new(renderer, None, template.plan.clone(), tongue),
                measuring: None,
            };
            match (db, anchors) {
                (Some(db), Some(a)) => state.set_anchors(db, a, settings),
                (Some(db), None) => {
                    state.measuring = Some(Measuring {
                        db,
                        seen: Vec::new(),
                    })
                }
                _ => {}
            }
            states.insert(id, state);
        }
        let faces = if per_face {
            FaceFilters::new(template, states, by_face, for_others, refuse_second)
        } else {
            let state = states.into_values().next().expect("one face's filter made");
            FaceFilters::single(template, state)
        };
        Ok(FrameFilter {
            tracker: tracks,
            tracked,
            faces,
            tracker_config,
            model: inputs.model.clone(),
            index: 0,
            notes,
        })
    }

    /// What the user should be told about the inputs: teeth photo warnings,
    /// where the teeth are anchored, the timing's fit to the video,
    /// replaced tongue groups.
    #[must_use]
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Anchors the teeth on the closed-mouth frames among `frames` (or on
    /// frame `reference_frame` of them), as [`Anchoring::Video`] does on a
    /// video's first frames; the anchors then stay. Returns how they were
    /// found. [`Error::NoFace`] (naming `source`) when no frame shows a
    /// face. Nothing happens, and `None` is returned, without teeth or once
    /// the anchors are fixed ([`Anchoring::Video`], an earlier call, or the
    /// first [`REFERENCE_WINDOW`] frames measured as they came). With
    /// [`FaceChoice::All`] the faces' anchors are measured as they come.
    pub fn anchor_on_frames(
        &mut self,
        frames: &[RgbImage],
        reference_frame: Option<usize>,
        source: &Path,
    ) -> Result<Option<String>> {
        let settings = self.faces.settings().clone();
        let choice = self.tracker.selector.choice();
        let Some(state) = self.faces.single_mut() else {
            return Ok(None);
        };
        let Some(m) = state.measuring.take() else {
            return Ok(None);
        };
        // A tracker of its own: the frames given need not be the stream's.
        let dlib = DlibLandmarks::new(self.model.as_deref())?;
        let mut tracks = FaceTracks {
            tracker: MultiFaceTracker::new(dlib, self.tracker_config.clone()),
            selector: FaceSelector::new(choice),
        };
        let limit = reference_frame.map_or(REFERENCE_WINDOW, |f| f + 1);
        let lms: Vec<Option<Landmarks>> = frames
            .iter()
            .take(limit)
            .map(|f| tracks.next_frame(f).first().map(|(_, lm)| *lm))
            .collect();
        let Some((anchors, how)) = measure_anchors(&lms, reference_frame, &m.db) else {
            state.measuring = Some(m);
            return Err(Error::NoFace {
                path: source.to_path_buf(),
            });
        };
        state.set_anchors(m.db, anchors, &settings);
        Ok(Some(how))
    }

    /// The faces processed in `frame`, the next frame of the stream, with
    /// their names, in the order of their names.
    pub fn track_faces(&mut self, frame: &RgbImage) -> Vec<(FaceId, Landmarks)> {
        match self.tracked.pop_front() {
            Some(faces) => faces,
            None => self.tracker.next_frame(frame),
        }
    }

    /// The landmarks of the (first) face processed in `frame`, the next
    /// frame of the stream.
    pub fn track(&mut self, frame: &RgbImage) -> Option<Landmarks> {
        self.track_faces(frame).first().map(|(_, lm)| *lm)
    }

    /// Filters the next frame of the stream in place.
    pub fn process(&mut self, frame: &mut RgbImage) -> Result<FrameOutcome> {
        let faces = self.track_faces(frame);
        self.render_faces(frame, &faces)
    }

    /// Filters the next frame of the stream in place, its landmarks `lm`
    /// found already (by [`FrameFilter::track`]; None: no face, the frame
    /// passes through untouched).
    pub fn render(&mut self, frame: &mut RgbImage, lm: Option<&Landmarks>) -> Result<FrameOutcome> {
        let faces: Vec<(FaceId, Landmarks)> = lm.map(|lm| (FaceId(0), *lm)).into_iter().collect();
        self.render_faces(frame, &faces)
    }

    /// Filters the next frame of the stream in place, the faces processed
    /// in it found already (by [`FrameFilter::track_faces`]; none: the
    /// frame passes through untouched).
    pub fn render_faces(
        &mut self,
        frame: &mut RgbImage,
        faces: &[(FaceId, Landmarks)],
    ) -> Result<FrameOutcome> {
        let index = self.index;
        self.index += 1;
        self.faces.frame(frame, index, faces)
    }

    /// Frames given so far.
    #[must_use]
    pub fn frames(&self) -> u64 {
        self.index
    }

    /// The most faces seen in one frame so far.
    #[must_use]
    pub fn most_faces_seen(&self) -> usize {
        self.tracker.tracker.most_faces_seen()
    }

    /// The faces named so far, processed or not.
    #[must_use]
    pub fn faces_seen(&self) -> u32 {
        self.tracker.tracker.faces_named()
    }

    /// Frames each face was processed in so far.
    #[must_use]
    pub fn frames_by_face(&self) -> Vec<(FaceId, u64)> {
        self.faces.processed()
    }

    /// The per-frame step of the (first) face processed, for its layers and
    /// renderer (None: no face processed yet with `--face all`).
    #[must_use]
    pub fn mouth(&self) -> Option<&MouthFilter> {
        self.faces.first()
    }

    /// The trackers, the faces tracked at opening, and the per-face
    /// filters, for a caller that tracks on one thread and renders on another.
    pub(crate) fn into_parts(
        self,
    ) -> (FaceTracks, VecDeque<Vec<(FaceId, Landmarks)>>, FaceFilters) {
        (self.tracker, self.tracked, self.faces)
    }
}

/// Refuses teeth that do not fit the faces: several without
/// [`FaceChoice::All`] or with `same_teeth`, and (once the number of faces
/// `faces` is known) one for several faces without `same_teeth`, or a number
/// other than the faces'.
fn check_teeth_count(inputs: &FilterInputs, teeth: usize, faces: Option<usize>) -> Result<()> {
    let invalid = |value: String, expected: String| {
        Err(Error::Invalid {
            what: "teeth",
            value,
            expected,
        })
    };
    if teeth > 1 && !inputs.face.is_all() {
        return invalid(
            format!(
                "{teeth} teeth photos or databases for --face {}",
                inputs.face
            ),
            "one, or one per face with --face all".into(),
        );
    }
    if teeth > 1 && inputs.same_teeth {
        return invalid(
            format!("{teeth} teeth photos or databases with --same-teeth"),
            "one, given to every face".into(),
        );
    }
    match faces {
        Some(n) if n > 1 && teeth == 1 && !inputs.same_teeth => invalid(
            format!("one teeth photo or database for {n} faces (--face all)"),
            format!(
                "--teeth once per face ({n}, left to right), or --same-teeth to give every \
                 face the same teeth"
            ),
        ),
        Some(n) if n > 0 && teeth > 1 && teeth != n => invalid(
            format!("{teeth} teeth photos or databases for {n} faces (--face all)"),
            format!(
                "--teeth once per face ({n}, left to right at the first frame showing them all)"
            ),
        ),
        _ => Ok(()),
    }
}

/// The faces of the first frames, left to right at the first frame that
/// shows the most of them, then any others in the order of their names.
fn faces_left_to_right(seen: &[Vec<(FaceId, Landmarks)>]) -> Vec<FaceId> {
    let Some(most) = seen.iter().map(Vec::len).max() else {
        return Vec::new();
    };
    let mut order: Vec<(f32, FaceId)> = seen
        .iter()
        .find(|f| f.len() == most)
        .map(|f| {
            f.iter()
                .map(|(id, lm)| (lm.get(crate::face::idx::NOSE_TIP).x, *id))
                .collect()
        })
        .unwrap_or_default();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut ids: Vec<FaceId> = order.into_iter().map(|(_, id)| id).collect();
    let mut others: Vec<FaceId> = seen.iter().flatten().map(|(id, _)| *id).collect();
    others.sort();
    others.dedup();
    for id in others {
        if !ids.contains(&id) {
            ids.push(id);
        }
    }
    ids
}

/// The lip database's renderer, its search structures built until `stop`.
fn renderer_for(
    inputs: &FilterInputs,
    settings: &FilterSettings,
    cancel: Option<&CancelFlag>,
    stop: &AtomicBool,
) -> Result<FrameRenderer> {
    let lips = match &inputs.lips {
        Some(LipsInput::Database(p)) => Some(Arc::new(LipCrops::from_database(
            &Database::open(p)?,
            inputs.exclude_person.as_deref(),
            cancel.map(|c| &**c),
        )?)),
        Some(LipsInput::Opened(c)) => Some(c.clone()),
        None => None,
    };
    let renderer = FrameRenderer::new(settings.render.clone(), lips)?;
    renderer.prebuild_search(stop);
    Ok(renderer)
}

/// The faces processed in the first [`REFERENCE_WINDOW`] frames of `path`
/// (up to `reference_frame` when given).
fn track_video(
    path: &Path,
    reference_frame: Option<usize>,
    tracks: &mut FaceTracks,
    cancel: Option<&CancelFlag>,
) -> Result<Vec<Vec<(FaceId, Landmarks)>>> {
    let mut src = video::open(path, FrameRate::new(25, 1))?;
    let mut frame = RgbImage::new(1, 1);
    let mut seen = Vec::new();
    let limit = reference_frame.map_or(REFERENCE_WINDOW, |f| f + 1);
    while seen.len() < limit && src.read_frame(&mut frame)? {
        // Up to 250 frames of tracking: a Ctrl-C must not wait for them.
        check_cancel(cancel)?;
        seen.push(tracks.next_frame(&frame));
    }
    Ok(seen)
}

/// Skull anchors from the closed-mouth frames among `lms` (the median over
/// every frame within 1 px of the smallest opening), or from frame
/// `reference_frame`, with how they were found; None without a face there.
fn measure_anchors(
    lms: &[Option<Landmarks>],
    reference_frame: Option<usize>,
    db: &TeethDb,
) -> Option<(SkullAnchors, String)> {
    if let Some(f) = reference_frame {
        let lm = lms.get(f).copied().flatten()?;
        return Some((
            SkullAnchors::from_closed_mouth(&lm, db.geometry()),
            format!("teeth reference: frame {f} (given)"),
        ));
    }
    match SkullAnchors::from_clip(lms, db.geometry())? {
        (a, AnchorSource::Median(n)) => Some((
            a,
            format!("teeth reference: median of {n} closed-mouth frames"),
        )),
        (a, AnchorSource::Frame(f)) => Some((a, format!("teeth reference: frame {f}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tongue::procedural::TongueStyle;

    fn sentence(text: &str) -> Timeline {
        timing::parse_text(
            text,
            Path::new("talk.txt"),
            Format::Sentence,
            &timing::LoadOptions::new(25.0),
        )
        .unwrap()
    }

    #[test]
    fn syllables_past_the_videos_end_are_dropped_and_counted() {
        let tongue = TongueSource::builtin(TongueStyle::default()).unwrap();
        let t = sentence("ai:0 te:6 ik:12 sil:20 je:30 ta:40 sil:50\n");
        let (plan, notes) = plan_timeline(&t, 25.0, 25, &tongue).unwrap();
        assert!(plan.at_frame(24).is_some() || plan.at_frame(0).is_some());
        assert!(
            notes.iter().any(|n| n.contains("2 of its")
                && n.contains("start after the video's end")
                && n.contains("talk.txt")
                && n.contains("(25 frames)")),
            "{notes:?}"
        );
        // A timing that fits gives no such note; a short one says so.
        let (_, fits) = plan_timeline(&t, 25.0, 50, &tongue).unwrap();
        assert!(fits.iter().all(|n| !n.contains("lasts")), "{fits:?}");
        let (_, short) = plan_timeline(&t, 25.0, 200, &tongue).unwrap();
        assert!(short
            .iter()
            .any(|n| n.contains("the rest of the video has no tongue")));
    }

    #[test]
    fn a_frame_rate_that_is_no_number_is_refused() {
        let err = FrameFilter::open(
            &FilterInputs::default(),
            &FilterSettings::default(),
            0.0,
            None,
        )
        .unwrap_err();
        assert!(err.to_string().contains("frame rate"), "{err}");
    }
}
