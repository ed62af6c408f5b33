//! One filter per face processed: with `--face all` each face has its own
//! teeth (placer and skull anchors), its own temporal state (re-synthesis
//! matches, blend, light) and its own tongue layer, and the faces are
//! rendered one after the other into the same frame.
//!
//! A face's state is made when the face is first processed, from the same
//! renderer settings, lip database (shared, with its search structures),
//! tongue plan and tongue source as the first. With any other choice there
//! is one state, whichever face the choice names in a frame, so the
//! default (`largest`) renders as one-face tracking always did.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::filter::{FrameOutcome, MouthFilter};
use super::render::{FrameRenderer, RenderTimes};
use super::settings::FilterSettings;
use super::tongue_source::TongueSource;
use crate::error::Result;
use crate::face::{FaceId, Landmarks};
use crate::raster::RgbImage;
use crate::synthesis::LipCrops;
use crate::teeth::{SkullAnchors, TeethDb};
use crate::tongue::TonguePlan;

/// The teeth's anchors while they are measured on the frames as they come.
#[derive(Debug)]
pub(crate) struct Measuring {
    pub(crate) db: Arc<TeethDb>,
    pub(crate) seen: Vec<Option<Landmarks>>,
}

/// One face's filter and the measuring of its anchors.
#[derive(Debug)]
pub(crate) struct FaceState {
    pub(crate) mouth: MouthFilter,
    pub(crate) measuring: Option<Measuring>,
}

impl FaceState {
    /// One more frame for the anchors measured as they come.
    fn measure(&mut self, lm: Option<&Landmarks>, settings: &FilterSettings) {
        let Some(m) = &mut self.measuring else {
            return;
        };
        m.seen.push(lm.copied());
        let done = m.seen.len() >= super::frame_filter::REFERENCE_WINDOW;
        if lm.is_some() {
            if let Some((a, _)) = SkullAnchors::from_clip(&m.seen, m.db.geometry()) {
                let db = m.db.clone();
                self.set_anchors(db, a, settings);
            }
        }
        if done {
            self.measuring = None;
        }
    }

    /// Places the teeth of `db` at the anchors `measured` gives.
    pub(crate) fn set_anchors(
        &mut self,
        db: Arc<TeethDb>,
        measured: SkullAnchors,
        settings: &FilterSettings,
    ) {
        let anchors = settings.teeth_anchors(measured, &db.meta);
        self.mouth.set_teeth(db, anchors);
    }
}

/// What a new face's filter is made of.
#[derive(Debug)]
pub(crate) struct FaceTemplate {
    pub(crate) settings: FilterSettings,
    pub(crate) lips: Option<Arc<LipCrops>>,
    pub(crate) plan: Option<TonguePlan>,
    pub(crate) tongue: Option<std::path::PathBuf>,
}

impl FaceTemplate {
    /// The tongue source the settings ask for.
    pub(crate) fn tongue_source(&self) -> Result<TongueSource> {
        let style = &self.settings.tongue_style;
        Ok(match &self.tongue {
            Some(p) => TongueSource::database(crate::db::Database::open(p)?)?
                .with_look(style.brightness, self.settings.tongue_hue),
            None => TongueSource::builtin(style.clone())?.with_look(1.0, self.settings.tongue_hue),
        })
    }

    fn state(&self, teeth: Option<Arc<TeethDb>>) -> Result<FaceState> {
        let renderer = FrameRenderer::new(self.settings.render.clone(), self.lips.clone())?;
        let mouth = MouthFilter::new(renderer, None, self.plan.clone(), self.tongue_source()?);
        Ok(FaceState {
            mouth,
            measuring: teeth.map(|db| Measuring {
                db,
                seen: Vec::new(),
            }),
        })
    }
}

/// The per-face filters of a run (see the module docs).
#[derive(Debug)]
pub(crate) struct FaceFilters {
    template: FaceTemplate,
    /// One state per face (`--face all`), or one for the face chosen.
    per_face: bool,
    states: BTreeMap<FaceId, FaceState>,
    /// The teeth of faces not yet seen: by face, and for any other face.
    teeth: BTreeMap<FaceId, Arc<TeethDb>>,
    teeth_for_others: Option<Arc<TeethDb>>,
    /// A second face is refused (one teeth photo not to be shared).
    refuse_second: bool,
    /// Frames each face was processed in.
    processed: BTreeMap<FaceId, u64>,
}

/// The key of the one state when one face is processed.
const THE_FACE: FaceId = FaceId(0);

impl FaceFilters {
    /// A state per face: `states` made already; a face seen later gets
    /// the teeth of `teeth` (by face) or else `teeth_for_others`; with
    /// `refuse_second` a second face is an error (one teeth photo that is
    /// not to be shared).
    pub(crate) fn new(
        template: FaceTemplate,
        states: BTreeMap<FaceId, FaceState>,
        teeth: BTreeMap<FaceId, Arc<TeethDb>>,
        teeth_for_others: Option<Arc<TeethDb>>,
        refuse_second: bool,
    ) -> Self {
        FaceFilters {
            template,
            per_face: true,
            states,
            teeth,
            teeth_for_others,
            refuse_second,
            processed: BTreeMap::new(),
        }
    }

    /// One state, `state`, for the face chosen in each frame.
    pub(crate) fn single(template: FaceTemplate, state: FaceState) -> Self {
        FaceFilters {
            template,
            per_face: false,
            states: BTreeMap::from([(THE_FACE, state)]),
            teeth: BTreeMap::new(),
            teeth_for_others: None,
            refuse_second: false,
            processed: BTreeMap::new(),
        }
    }

    /// The one state, when one face is processed.
    pub(crate) fn single_mut(&mut self) -> Option<&mut FaceState> {
        if self.per_face {
            None
        } else {
            self.states.get_mut(&THE_FACE)
        }
    }

    fn key(&self, id: FaceId) -> FaceId {
        if self.per_face {
            id
        } else {
            THE_FACE
        }
    }

    fn state_mut(&mut self, id: FaceId) -> Result<&mut FaceState> {
        let key = self.key(id);
        if !self.states.contains_key(&key) {
            if self.refuse_second && !self.states.is_empty() {
                return Err(crate::error::Error::Invalid {
                    what: "teeth",
                    value: "one teeth photo or database for 2 or more faces (--face all)".into(),
                    expected: "--teeth once per face, left to right, or --same-teeth to give \
                               every face the same teeth"
                        .into(),
                });
            }
            let teeth = self
                .teeth
                .get(&key)
                .cloned()
                .or_else(|| self.teeth_for_others.clone());
            let state = self.template.state(teeth)?;
            self.states.insert(key, state);
        }
        Ok(self.states.get_mut(&key).expect("inserted above"))
    }

    /// Renders frame `index` with the faces `faces` in place, one after the
    /// other; faces processed before and absent now forget their temporal
    /// state.
    pub(crate) fn frame(
        &mut self,
        frame: &mut RgbImage,
        index: u64,
        faces: &[(FaceId, Landmarks)],
    ) -> Result<FrameOutcome> {
        let settings = self.template.settings.clone();
        let present: Vec<FaceId> = faces.iter().map(|(id, _)| self.key(*id)).collect();
        for (key, s) in &mut self.states {
            if !present.contains(key) {
                s.mouth.reset();
                s.measure(None, &settings);
            }
        }
        let mut outcome = FrameOutcome::default();
        for (id, lm) in faces {
            let s = self.state_mut(*id)?;
            s.measure(Some(lm), &settings);
            let o = s.mouth.frame(frame, index, lm)?;
            *self.processed.entry(*id).or_default() += 1;
            outcome.teeth |= o.teeth;
            outcome.tongue = outcome.tongue.or(o.tongue);
            outcome.failed = outcome.failed.or(o.failed);
        }
        Ok(outcome)
    }

    /// Frames each face was processed in.
    pub(crate) fn processed(&self) -> Vec<(FaceId, u64)> {
        self.processed.iter().map(|(k, v)| (*k, *v)).collect()
    }

    /// The filter of the first face (the one face, when one is processed).
    pub(crate) fn first(&self) -> Option<&MouthFilter> {
        self.states.values().next().map(|s| &s.mouth)
    }

    /// The settings.
    pub(crate) fn settings(&self) -> &FilterSettings {
        &self.template.settings
    }

    /// Render times summed over the faces.
    pub(crate) fn times(&self) -> RenderTimes {
        let mut t = RenderTimes::default();
        for s in self.states.values() {
            let r = s.mouth.renderer().times();
            t.composite += r.composite;
            t.synthesis += r.synthesis;
            t.blend += r.blend;
        }
        t
    }
}
