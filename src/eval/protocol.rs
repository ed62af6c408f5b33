//! The evaluation protocol on real footage (`innermouth eval`): any talking
//! video is its own ground truth.
//!
//! Per clip:
//! 1. **Scan** (first pass, up to `max_frames`): landmarks of every real
//!    frame G (tracked), the closed-mouth frames for the skull anchors
//!    (as `apply` measures them: among the clip's first
//!    [`REFERENCE_WINDOW`] frames, also those after the evaluated ones, as
//!    `apply` sees a whole video; with only the 40 evaluated frames three
//!    of the eight HDTF and video-retalking clips had a single closed
//!    frame, and the default's means over the eight were 15.97 dB and a
//!    temporal error of 30.9, against 16.62 and 29.4 now), the frames with the widest inner-mouth
//!    opening (candidates for the stand-in of the user's teeth photo when
//!    none is given, taken from the [`TEETH_PHOTO_SCAN`] frames after the
//!    evaluated ones when the clip has more) and one box around the mouth for the whole clip (every measure is
//!    restricted to a mouth region, so the metrics run on that box: same
//!    numbers, a fraction of the work).
//! 2. **Measure** (second pass, streaming): G's real inner mouth is
//!    segmented ([`segment_inner_mouth`]: the teeth module's mean shift in
//!    G's mouth crop, searched up to [`HOLE_SEARCH_REACH`] of the way from
//!    the inner lip to the outer lip) and emptied into E: the hole
//!    ([`emptied_region`]) is the inner-lip polygon (landmarks 60-67)
//!    dilated by [`EMPTY_DILATION`] px, together with the teeth, tongue and
//!    cavity the segmentation finds inside the outer lip (landmarks 48-59)
//!    dilated by [`HOLE_EDGE_DILATION`] px, filled with [`EMPTY_COLOUR`]
//!    (the polygon alone left real teeth at the hole's border, which every
//!    method then inherited). Every method re-generates it side by side
//!    into an output O, and O is compared with G:
//!    * PSNR and SSIM in the hole and in the mouth ellipse (around the
//!      outer lip);
//!    * sharpness: variance of the Laplacian inside the inner-lip polygon
//!      eroded by [`SHARPNESS_EROSION`] px, summed over the clip, as a
//!      ratio to the real frames' (1 is right, a blur is far below 1);
//!    * temporal error: mean over consecutive frames of
//!      `|(O_t - O_t-1) - (G_t - G_t-1)|` in the hole, with the raw mean
//!      motion `|O_t - O_t-1|` and `|G_t - G_t-1|` beside it;
//!    * teeth-edge error: where the real frame shows teeth (G's
//!      segmentation above; O is segmented alike, with G's landmarks),
//!      column by column the vertical distance between O's and G's upper
//!      teeth edge (the incisal edge, the lowest upper-teeth pixel) and
//!      lower teeth edge, in frame px; a column where O shows no teeth
//!      counts from the top (resp. bottom) of the searched polygon, so a
//!      method showing no teeth is penalised rather than skipped; the mean
//!      over all columns of all measured frames (`teeth_edge_px`) and the
//!      median over the frames of each frame's mean
//!      (`teeth_edge_median_px`). `None` (JSON `null`) when the real frames
//!      never show teeth. The same columns split by row
//!      (`teeth_rows`, [`TeethRowScores`]): per row the signed mean (how
//!      far, and which way, O's edge lies from G's) and the share of
//!      columns where O shows none of that row. The two tell a misplaced
//!      row from one O's segmentation does not find: on the 5 HDTF and 3
//!      video-retalking clips (24 frames each) the default's upper rows were
//!      missing from a quarter of the measured columns and its lower rows
//!      from two thirds, and its segmented upper edge lay below the placed
//!      one where the two rows read as one band;
//!    * realism: the accuracy of a classifier two-sample test telling
//!      G's inner-mouth crops from O's ([`super::c2st`]: 0.5 means
//!      indistinguishable, 1.0 always told apart).
//!
//! The report gives every measure per clip and method, and each method's
//! mean over the clips (of the clips where the measure is defined).
//!
//! The masks come from the real frame (its landmarks and segmentation).
//! The filter methods get the landmarks of the emptied frame E (tracked on
//! E, as the filter would see an animation; [`LandmarkSource::Real`] gives
//! them G's instead). The fills (`harmonic`, `telea`) get the exact hole,
//! which favours them. Without a timing file ([`EvalClip::timing`]) the
//! filter methods insert teeth and re-synthesise, without a tongue layer;
//! with one (the StyleTalk clips come with their per-frame phonemes) they
//! plan the tongue from it as `apply` does, with the built-in procedural
//! tongue, so the tongue is part of what is measured (the frames that
//! showed one are counted).
//! The lip database is used leave-one-person-out: entries of the clip's
//! person are excluded. Without a teeth photo one of the clip's own frames
//! stands in for the user's photo of the character: among the
//! [`TEETH_PHOTO_CANDIDATES`] widest openings after the evaluated frames,
//! the one whose segmentation shows both rows and the most teeth (a frame
//! the photo comes from is then never measured).
//!
//! Frames where the real frame has no face are skipped (counted) and break
//! the temporal measures; frames where E has no face pass E through for the
//! filter methods (as `apply` does) and are counted.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::ser::{SerializeMap, SerializeStruct};
use serde::{Serialize, Serializer};

use super::c2st::{c2st_accuracy, MouthPatch};
use super::inpaint::{harmonic_fill, telea, TELEA_RADIUS};
use super::metrics::{laplacian_variance, psnr, ssim, TemporalError};
use super::tongue::{
    find_tongue, TongueAgreement, TongueTally, TONGUE_MIN_PIXELS, TONGUE_VISIBLE_FRACTION,
};
use crate::db::Database;
use crate::error::{Error, Result};
use crate::face::mouth::{
    inner_mouth_mask, mouth_ellipse, mouth_ellipse_mask, EMPTY_COLOUR, EMPTY_DILATION,
};
use crate::face::{
    DlibLandmarks, FaceChoice, FaceId, FaceSelector, Landmarks, MouthCrop, MouthGeometry,
    MultiFaceTracker, TrackerConfig,
};
use crate::output::write_atomic;
use crate::pipeline::filter::MouthFilter;
use crate::pipeline::frame_filter::{plan_tongue, REFERENCE_WINDOW};
use crate::pipeline::render::FrameRenderer;
use crate::pipeline::settings::{Overrides, Preset};
use crate::pipeline::tongue_source::TongueSource;
use crate::pipeline::{check_cancel, CancelFlag, Progress};
use crate::raster::{write_png, GrayImage, Point, RgbImage};
use crate::synthesis::LipCrops;
use crate::teeth::db::teeth_centre;
use crate::teeth::place::AnchorSource;
use crate::teeth::segment::segment_mouth;
use crate::teeth::{self, place, MouthClass, MouthSegmentation, SegmentParams, SkullAnchors};
use crate::teeth::{TeethDb, TeethDbConfig, TeethPlacer};
use crate::timing::Format;
use crate::tongue::procedural::TongueStyle;
use crate::tongue::TonguePlan;
use crate::video::{self, FrameRate};

/// Erosion of the inner-lip polygon for the sharpness measure, px (keeps
/// the lip edge, which every method copies from the frame, out of it).
pub const SHARPNESS_EROSION: i32 = 3;

/// Dilation of the real inner mouth found by the segmentation when it
/// joins the emptied region, px: its anti-aliased edge, half lip and half
/// enamel, goes too.
pub const HOLE_EDGE_DILATION: i32 = 2;

/// How far beyond the inner lip the segmentation of the real inner mouth
/// looks: each inner-lip landmark moved this fraction of the way to its
/// outer-lip partner ([`OUTER_PARTNER`]). Real teeth often show past the
/// inner-lip landmarks (dlib puts the lower inner lip on the lower teeth's
/// edge when they touch it); the rest of the lip band, between that
/// polygon and the outer lip, stays the segmentation's sample of lip
/// colour.
pub const HOLE_SEARCH_REACH: f32 = 0.6;

/// The outer-lip landmark facing each inner-lip landmark 60-67.
pub const OUTER_PARTNER: [usize; 8] = [48, 50, 51, 52, 54, 56, 57, 58];

/// Frames with the widest openings tried as the teeth photo; the one whose
/// segmentation finds the most teeth (showing both rows, if any does) is
/// used.
pub const TEETH_PHOTO_CANDIDATES: usize = 6;

/// Frames after the evaluated ones scanned for the teeth photo (so that it
/// is not one of the frames it is measured on; within the evaluated frames
/// only when the clip has no more).
pub const TEETH_PHOTO_SCAN: u64 = 500;

/// A way of re-generating the emptied inner mouth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// The emptied input itself (the poor animation).
    Emptied,
    /// Harmonic fill (Poisson with zero guidance gradient) of the hole.
    Harmonic,
    /// Telea's fast-marching inpainting of the hole.
    Telea,
    /// The filter with the paper's settings (`--preset paper`).
    Paper,
    /// The filter with the default settings.
    Default,
    /// The default filter without re-synthesis (layers composited and
    /// Poisson-blended as they are): shows what re-synthesis adds.
    Composite,
}

impl Method {
    /// Every method with its name, in report order.
    pub const ALL: [(&'static str, Method); 6] = [
        ("emptied", Method::Emptied),
        ("harmonic", Method::Harmonic),
        ("telea", Method::Telea),
        ("paper", Method::Paper),
        ("default", Method::Default),
        ("composite", Method::Composite),
    ];

    /// The method called `name`.
    pub fn from_name(name: &str) -> Result<Method> {
        crate::error::by_name(
            &Method::ALL,
            name,
            "evaluation method",
            "one of emptied, harmonic, telea, paper, default, composite",
        )
    }

    /// A comma-separated list of methods (`emptied,harmonic,default`),
    /// duplicates removed, order kept.
    pub fn parse_list(list: &str) -> Result<Vec<Method>> {
        let mut out = Vec::new();
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let m = Method::from_name(name)?;
            if !out.contains(&m) {
                out.push(m);
            }
        }
        if out.is_empty() {
            return Err(Error::Invalid {
                what: "evaluation methods",
                value: list.to_string(),
                expected: "a comma-separated list such as emptied,harmonic,default".into(),
            });
        }
        Ok(out)
    }

    /// Its name.
    #[must_use]
    pub fn name(self) -> &'static str {
        Method::ALL
            .iter()
            .find(|(_, m)| *m == self)
            .map_or("?", |(n, _)| n)
    }

    /// The filter preset it runs (None: not the filter).
    #[must_use]
    pub fn preset(self) -> Option<Preset> {
        match self {
            Method::Paper => Some(Preset::Paper),
            Method::Default | Method::Composite => Some(Preset::Improved),
            _ => None,
        }
    }
}

/// Which landmarks the filter methods get.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LandmarkSource {
    /// Tracked on the emptied frame (what the filter sees on an animation).
    #[default]
    Emptied,
    /// The real frame's (an upper bound: perfect landmarks).
    Real,
}

/// One clip to evaluate.
#[derive(Debug, Clone)]
pub struct EvalClip {
    /// The real talking video.
    pub video: PathBuf,
    /// Its person (their lip entries are left out).
    pub person: String,
    /// A teeth photo of the person (None: the clip's own frame with the
    /// widest inner-mouth opening).
    pub teeth: Option<PathBuf>,
    /// The clip's timing file, any format [`crate::timing::load`] detects (None:
    /// no tongue; [`crate::timing::speech::AUTO`]: found in the clip's own
    /// audio track).
    pub timing: Option<PathBuf>,
    /// The words spoken, or a file holding them, guiding a timing found in
    /// the audio.
    pub transcript: Option<String>,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct EvalJob {
    /// The clips.
    pub clips: Vec<EvalClip>,
    /// The lip database (.imdb) holding the clips' persons among others.
    pub lips: PathBuf,
    /// The methods, in report order.
    pub methods: Vec<Method>,
    /// Frames used per clip, from the start (None: all).
    pub max_frames: Option<u64>,
    /// Landmarks of the filter methods.
    pub landmarks: LandmarkSource,
    /// Measure the teeth edges every this many frames (1: every frame; the
    /// mean-shift segmentation is the slowest measure).
    pub teeth_every: u32,
    /// Sampled frames per clip in the contact sheet.
    pub sheet_rows: usize,
    /// The landmark model.
    pub model: Option<PathBuf>,
    /// What the user changes in each filter method's preset (as `apply`'s
    /// flags do), landmark smoothing of the emptied frames included (the
    /// real frames are always tracked unsmoothed).
    pub overrides: Overrides,
    /// Where to write every evaluated frame's mouth box as PNG (None: not
    /// written): `CLIP/NNNNN_real.png`, `_emptied.png`, `_hole.png` (the
    /// emptied and compared region, [`emptied_region`], 255 inside) and one `_METHOD.png` per
    /// method, so that other tools can be scored on the same frames
    /// (`scripts/telea_vs_opencv.py` scores OpenCV's inpainting).
    pub dump: Option<PathBuf>,
    /// Stops the job between frames when set.
    pub cancel: Option<CancelFlag>,
    /// The face scored in each clip (`--face`): `largest` (the default, the
    /// one-face tracker's), `left`, `right` or a face's number; `all`
    /// scores every face of a clip as an entry of its own.
    pub face: FaceChoice,
}

/// The face a run scores, frame after frame: every face followed by name,
/// as `apply` follows them, and the one `--face` names picked.
struct FaceFollower {
    tracker: MultiFaceTracker<DlibLandmarks>,
    selector: FaceSelector,
}

impl FaceFollower {
    fn new(detector: DlibLandmarks, config: TrackerConfig, choice: FaceChoice) -> Self {
        FaceFollower {
            tracker: MultiFaceTracker::new(detector, config),
            selector: FaceSelector::new(choice),
        }
    }

    /// Starts on another clip, following `choice` (None: the same as
    /// before): its faces are named afresh.
    fn restart(&mut self, choice: Option<FaceChoice>) {
        self.tracker.restart();
        self.selector = FaceSelector::new(choice.unwrap_or(self.selector.choice()));
    }

    /// Forgets the faces within a clip (a frame without one): the names
    /// given stay, as the one followed does.
    fn reset(&mut self) {
        self.tracker.reset();
    }

    fn next_frame(&mut self, img: &RgbImage) -> Option<Landmarks> {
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
fn faces_of(clip: &EvalClip, frames: u64, detector: DlibLandmarks) -> Result<Vec<FaceId>> {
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

/// The measures of one method on one clip (`NaN`: not measurable, written
/// as JSON `null`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodScores {
    /// Mean PSNR in the hole ([`emptied_region`]), dB.
    pub psnr: f64,
    /// Mean SSIM in the hole.
    pub ssim: f64,
    /// Mean PSNR in the mouth ellipse, dB.
    pub psnr_ellipse: f64,
    /// Mean SSIM in the mouth ellipse.
    pub ssim_ellipse: f64,
    /// Laplacian variance in the eroded inner-lip polygon, relative to the
    /// real frames'.
    pub sharpness_ratio: f64,
    /// Mean `|(O_t - O_t-1) - (G_t - G_t-1)|` in the hole, 8-bit levels.
    pub temporal_error: f64,
    /// Mean `|O_t - O_t-1|` in the hole.
    pub motion: f64,
    /// Mean `|G_t - G_t-1|` in the hole (the same for every method).
    pub real_motion: f64,
    /// Mean teeth-edge error, frame px (`None`: no teeth in the real frames).
    pub teeth_edge_px: Option<f64>,
    /// Median over the measured frames of each frame's mean teeth-edge
    /// error, frame px (`None`: no teeth in the real frames): a few frames
    /// with the teeth far off weigh less than in the mean.
    pub teeth_edge_median_px: Option<f64>,
    /// The teeth-edge error by row (`None`: no teeth in the real frames).
    pub teeth_rows: Option<TeethRowScores>,
    /// Held-out accuracy of the classifier telling the real inner mouths
    /// from the method's ([`super::c2st`]; 0.5: indistinguishable).
    pub c2st_accuracy: f64,
    /// Where the output shows a tongue against where the real frames do,
    /// and the colour difference where both do ([`super::tongue`]; `None`:
    /// the clip has no timing).
    pub tongue: Option<TongueAgreement>,
}

/// The result of one clip.
#[derive(Debug, Clone)]
pub struct ClipReport {
    /// The clip's file name.
    pub clip: String,
    /// Its person.
    pub person: String,
    /// Frames measured.
    pub frames: u64,
    /// Frames skipped: no face in the real frame.
    pub frames_without_face: u64,
    /// Frames the filter passed through: no face found in the emptied frame.
    pub frames_without_emptied_face: u64,
    /// Frames whose teeth edges were measured (real teeth visible).
    pub teeth_frames: u64,
    /// Frames where a filter method inserted a tongue (0 without timing).
    pub tongue_frames: u64,
    /// Frames where the real frame shows a tongue ([`super::tongue`];
    /// `None`: the clip has no timing, so the tongue is not measured).
    pub real_tongue_frames: Option<u64>,
    /// Lip crops used (after leaving the person out).
    pub lip_crops: usize,
    /// Where the teeth came from, anchors, warnings.
    pub notes: Vec<String>,
    /// Scores per method, in the job's order.
    pub methods: Vec<(Method, MethodScores)>,
}

struct MethodMap<'a, T>(&'a [(Method, T)]);

impl<T: Serialize> Serialize for MethodMap<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0 {
            m.serialize_entry(k.name(), v)?;
        }
        m.end()
    }
}

impl Serialize for ClipReport {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("ClipReport", 11)?;
        st.serialize_field("clip", &self.clip)?;
        st.serialize_field("person", &self.person)?;
        st.serialize_field("frames", &self.frames)?;
        st.serialize_field("frames_without_face", &self.frames_without_face)?;
        st.serialize_field(
            "frames_without_emptied_face",
            &self.frames_without_emptied_face,
        )?;
        st.serialize_field("teeth_frames", &self.teeth_frames)?;
        st.serialize_field("tongue_frames", &self.tongue_frames)?;
        st.serialize_field("real_tongue_frames", &self.real_tongue_frames)?;
        st.serialize_field("lip_crops", &self.lip_crops)?;
        st.serialize_field("notes", &self.notes)?;
        st.serialize_field("methods", &MethodMap(&self.methods))?;
        st.end()
    }
}

/// A method's measures averaged over the clips, each over the clips where
/// it is defined (`NaN`, JSON `null`: in none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodMeans {
    /// Clips evaluated.
    pub clips: usize,
    /// Mean of [`MethodScores::psnr`], dB.
    pub psnr: f64,
    /// Mean of [`MethodScores::ssim`].
    pub ssim: f64,
    /// Mean of [`MethodScores::psnr_ellipse`], dB.
    pub psnr_ellipse: f64,
    /// Mean of [`MethodScores::ssim_ellipse`].
    pub ssim_ellipse: f64,
    /// Mean of [`MethodScores::sharpness_ratio`].
    pub sharpness_ratio: f64,
    /// Mean of [`MethodScores::temporal_error`].
    pub temporal_error: f64,
    /// Mean of [`MethodScores::teeth_edge_px`] over the clips with real
    /// teeth (`None`: no clip has).
    pub teeth_edge_px: Option<f64>,
    /// Mean of [`MethodScores::teeth_edge_median_px`] over the clips with
    /// real teeth (`None`: no clip has).
    pub teeth_edge_median_px: Option<f64>,
    /// Mean of [`MethodScores::c2st_accuracy`].
    pub c2st_accuracy: f64,
    /// Clips whose tongue was measured (they have timing).
    pub tongue_clips: usize,
    /// Mean of the tongue's [`TongueAgreement::accuracy`] over those clips.
    pub tongue_accuracy: f64,
    /// Mean of [`TongueAgreement::precision`] (over the clips where the
    /// output shows a tongue).
    pub tongue_precision: f64,
    /// Mean of [`TongueAgreement::recall`] (over the clips where the real
    /// frames show one).
    pub tongue_recall: f64,
    /// Mean of [`TongueAgreement::delta_e`] (over the clips where both
    /// show one).
    pub tongue_delta_e: f64,
}

impl MethodMeans {
    /// The means of `scores` (one per clip).
    #[must_use]
    pub fn of(scores: &[MethodScores]) -> Self {
        let mean = |f: &dyn Fn(&MethodScores) -> f64| {
            let mut m = Mean::default();
            for s in scores {
                m.push(f(s));
            }
            m.get()
        };
        let teeth = mean(&|s| s.teeth_edge_px.unwrap_or(f64::NAN));
        let teeth_median = mean(&|s| s.teeth_edge_median_px.unwrap_or(f64::NAN));
        MethodMeans {
            clips: scores.len(),
            psnr: mean(&|s| s.psnr),
            ssim: mean(&|s| s.ssim),
            psnr_ellipse: mean(&|s| s.psnr_ellipse),
            ssim_ellipse: mean(&|s| s.ssim_ellipse),
            sharpness_ratio: mean(&|s| s.sharpness_ratio),
            temporal_error: mean(&|s| s.temporal_error),
            teeth_edge_px: teeth.is_finite().then_some(teeth),
            teeth_edge_median_px: teeth_median.is_finite().then_some(teeth_median),
            c2st_accuracy: mean(&|s| s.c2st_accuracy),
            tongue_clips: scores.iter().filter(|s| s.tongue.is_some()).count(),
            tongue_accuracy: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.accuracy)),
            tongue_precision: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.precision)),
            tongue_recall: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.recall)),
            tongue_delta_e: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.delta_e)),
        }
    }
}

/// The whole run.
#[derive(Debug, Clone)]
pub struct EvalReport {
    /// Per clip.
    pub clips: Vec<ClipReport>,
    /// The methods, in order (the sheet's columns after the real frame).
    pub methods: Vec<Method>,
    /// The contact sheet: per clip, sampled frames as rows of mouth crops,
    /// real | each method.
    pub sheet: RgbImage,
    /// The job's settings, for the record.
    pub settings: String,
    /// The clips with timing: per sampled frame the working-scale mouth
    /// crops, real | each method, the tongue found tinted (green: visible,
    /// yellow: too little to count) and the inner lip outlined; `None`
    /// when no clip has timing.
    pub tongue_sheet: Option<RgbImage>,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    clips: &'a [ClipReport],
    means: MethodMap<'a, MethodMeans>,
    methods: Vec<&'static str>,
    settings: &'a str,
}

impl EvalReport {
    /// Each method's means over the clips, in the job's order.
    #[must_use]
    pub fn means(&self) -> Vec<(Method, MethodMeans)> {
        self.methods
            .iter()
            .map(|m| {
                let scores: Vec<MethodScores> = self
                    .clips
                    .iter()
                    .filter_map(|c| c.methods.iter().find(|(k, _)| k == m).map(|(_, v)| *v))
                    .collect();
                (*m, MethodMeans::of(&scores))
            })
            .collect()
    }

    /// `eval.json`: `{"clips": [{"clip", "frames", "tongue_frames",
    /// "methods": {NAME: {"psnr", "ssim", "psnr_ellipse",
    /// "sharpness_ratio", "temporal_error", "teeth_edge_px",
    /// "c2st_accuracy", ...}}, ...}], "means": {NAME: {"clips", "psnr",
    /// ..., "c2st_accuracy"}}, ...}`.
    #[must_use]
    pub fn to_json(&self) -> String {
        let means = self.means();
        let r = JsonReport {
            clips: &self.clips,
            means: MethodMap(&means),
            methods: self.methods.iter().map(|m| m.name()).collect(),
            settings: &self.settings,
        };
        // Serialising plain structs and floats cannot fail (non-finite
        // floats become null).
        serde_json::to_string_pretty(&r).unwrap_or_default()
    }

    /// The markdown table: clip x method x measures.
    #[must_use]
    pub fn markdown(&self) -> String {
        let f = table_cell;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| clip | frames | method | PSNR in (dB) | SSIM in | PSNR ellipse (dB) | SSIM ellipse \
             | sharpness ratio | temporal error | motion out / real | teeth edge (px) | c2st |"
        );
        let _ = writeln!(
            s,
            "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        );
        for c in &self.clips {
            for (m, v) in &c.methods {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} |",
                    c.clip,
                    c.frames,
                    m.name(),
                    f(v.psnr, 2),
                    f(v.ssim, 3),
                    f(v.psnr_ellipse, 2),
                    f(v.ssim_ellipse, 3),
                    f(v.sharpness_ratio, 2),
                    f(v.temporal_error, 2),
                    f(v.motion, 2),
                    f(v.real_motion, 2),
                    v.teeth_edge_px.map_or("-".into(), |t| f(t, 1)),
                    f(v.c2st_accuracy, 2),
                );
            }
        }
        let _ = writeln!(
            s,
            "\nMean over clips (each measure over the clips where it is defined):\n"
        );
        let _ = writeln!(
            s,
            "| method | clips | PSNR in (dB) | temporal error | sharpness ratio | teeth edge (px) \
             | teeth edge median (px) | c2st |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|");
        for (m, v) in self.means() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                m.name(),
                v.clips,
                f(v.psnr, 2),
                f(v.temporal_error, 2),
                f(v.sharpness_ratio, 2),
                v.teeth_edge_px.map_or("-".into(), |t| f(t, 1)),
                v.teeth_edge_median_px.map_or("-".into(), |t| f(t, 1)),
                f(v.c2st_accuracy, 2),
            );
        }
        self.teeth_rows_markdown(&mut s);
        if self.clips.iter().any(|c| c.real_tongue_frames.is_some()) {
            self.tongue_markdown(&mut s);
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Contact sheet columns: real | {}. Settings: {}.",
            self.methods
                .iter()
                .map(|m| m.name())
                .collect::<Vec<_>>()
                .join(" | "),
            self.settings
        );
        for c in &self.clips {
            let _ = writeln!(
                s,
                "\n{} (person {}): {} frames, {} skipped without a face, {} passed through \
                 (no face in the emptied frame), {} with real teeth measured, {} with a tongue \
                 inserted, {} lip crops.",
                c.clip,
                c.person,
                c.frames,
                c.frames_without_face,
                c.frames_without_emptied_face,
                c.teeth_frames,
                c.tongue_frames,
                c.lip_crops
            );
            for n in &c.notes {
                let _ = writeln!(s, "- {n}");
            }
        }
        s
    }

    /// The tongue tables of [`Self::markdown`].
    fn tongue_markdown(&self, s: &mut String) {
        let f = table_cell;
        let _ = writeln!(
            s,
            "\nTongue visible (at least {:.0} % of the opening and {TONGUE_MIN_PIXELS} px at \
             the working scale, the crate's tongue segmentation), per clip with timing: frames \
             where the real frame shows one, where the output does, where both do; agreement \
             of \"tongue visible\" (the real frames as truth) and the colour difference \
             ΔE*ab of the mean tongue colours where both show one:\n",
            TONGUE_VISIBLE_FRACTION * 100.0
        );
        let _ = writeln!(
            s,
            "| clip | frames | real tongue | method | output tongue | both | accuracy | \
             precision | recall | ΔE |"
        );
        let _ = writeln!(s, "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|");
        for c in &self.clips {
            let Some(real) = c.real_tongue_frames else {
                continue;
            };
            for (m, v) in &c.methods {
                let Some(t) = v.tongue else { continue };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    c.clip,
                    t.frames,
                    real,
                    m.name(),
                    t.visible_frames,
                    t.both_frames,
                    f(t.accuracy, 2),
                    f(t.precision, 2),
                    f(t.recall, 2),
                    f(t.delta_e, 1),
                );
            }
        }
        let _ = writeln!(
            s,
            "\n| method | clips | tongue accuracy | precision | recall | ΔE |\n\
             |---|---:|---:|---:|---:|---:|"
        );
        for (m, v) in self.means() {
            if v.tongue_clips == 0 {
                continue;
            }
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                m.name(),
                v.tongue_clips,
                f(v.tongue_accuracy, 2),
                f(v.tongue_precision, 2),
                f(v.tongue_recall, 2),
                f(v.tongue_delta_e, 1),
            );
        }
    }

    /// The teeth-edge error by row, per clip and method (the clips with
    /// real teeth).
    fn teeth_rows_markdown(&self, s: &mut String) {
        let f = table_cell;
        let pct = |v: f64| {
            if v.is_finite() {
                format!("{:.0} %", 100.0 * v)
            } else {
                "-".into()
            }
        };
        let _ = writeln!(
            s,
            "\nTeeth edges by row (frame px; bias: the output's edge minus the real one, \
             positive when lower in the image; missing: columns where the output shows \
             none of the row):\n"
        );
        let _ = writeln!(
            s,
            "| clip | method | upper columns | upper bias | upper error | upper missing \
             | lower columns | lower bias | lower error | lower missing |"
        );
        let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
        for c in &self.clips {
            for (m, v) in &c.methods {
                let Some(t) = v.teeth_rows else {
                    continue;
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    c.clip,
                    m.name(),
                    t.upper.columns,
                    f(t.upper.bias_px, 1),
                    f(t.upper.error_px, 1),
                    pct(t.upper.missing),
                    t.lower.columns,
                    f(t.lower.bias_px, 1),
                    f(t.lower.error_px, 1),
                    pct(t.lower.missing),
                );
            }
        }
    }

    /// Writes `eval.json`, `eval.md` and `sheet.png` into `dir` (created),
    /// and `tongue_sheet.png` when the tongue was measured.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io("creating", dir, e))?;
        write_atomic(dir.join("eval.json"), self.to_json().as_bytes())?;
        write_atomic(dir.join("eval.md"), self.markdown().as_bytes())?;
        if let Some(t) = &self.tongue_sheet {
            write_png(dir.join("tongue_sheet.png"), t)?;
        }
        write_png(dir.join("sheet.png"), &self.sheet)
    }
}

/// One teeth row's edge compared column by column (see
/// [`teeth_edge_rows`]), in crop px.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RowEdges {
    /// Columns where the real crop shows this row.
    pub columns: usize,
    /// Of those, columns where the output shows none of it (counted from
    /// the searched polygon's top, resp. bottom).
    pub missing: usize,
    /// Sum of the output's edge minus the real one (positive: the output's
    /// edge lies lower in the image).
    pub signed: f64,
    /// Sum of the absolute differences.
    pub abs: f64,
}

impl RowEdges {
    fn push(&mut self, out: Option<usize>, fallback: usize, real: usize) {
        let d = out.unwrap_or(fallback) as f64 - real as f64;
        self.columns += 1;
        self.missing += usize::from(out.is_none());
        self.signed += d;
        self.abs += d.abs();
    }

    fn add(&mut self, o: &RowEdges, scale: f64) {
        self.columns += o.columns;
        self.missing += o.missing;
        self.signed += o.signed * scale;
        self.abs += o.abs * scale;
    }

    fn score(&self) -> RowScore {
        let n = self.columns as f64;
        let of = |v: f64| if self.columns > 0 { v / n } else { f64::NAN };
        RowScore {
            columns: self.columns,
            bias_px: of(self.signed),
            error_px: of(self.abs),
            missing: of(self.missing as f64),
        }
    }
}

/// The upper and the lower teeth rows' edges compared (see
/// [`teeth_edge_rows`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TeethEdgeRows {
    /// The upper teeth's lower edge.
    pub upper: RowEdges,
    /// The lower teeth's upper edge.
    pub lower: RowEdges,
}

/// One row's teeth-edge error over a clip, frame px.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RowScore {
    /// Columns measured (over all measured frames).
    pub columns: usize,
    /// Mean of the output's edge minus the real one, frame px (positive:
    /// the output's edge lies lower in the image; `NaN`: no column).
    pub bias_px: f64,
    /// Mean absolute difference, frame px.
    pub error_px: f64,
    /// Share of the columns where the output shows none of the row.
    pub missing: f64,
}

/// The teeth-edge error of a method on a clip by row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TeethRowScores {
    /// The upper teeth's lower (incisal) edge.
    pub upper: RowScore,
    /// The lower teeth's upper edge.
    pub lower: RowScore,
}

/// Column by column, the teeth edges of `out` against `real`
/// (segmentations of the same crop), by row: where `real` shows upper
/// teeth, the lowest upper-teeth pixel of each; where it shows lower teeth,
/// the highest lower-teeth pixel. A column where `out` shows none of the
/// row counts from the top (upper row) or bottom (lower row) of the
/// searched polygon. Empty when the crops differ in size or `real` shows
/// no teeth.
#[must_use]
pub fn teeth_edge_rows(real: &MouthSegmentation, out: &MouthSegmentation) -> TeethEdgeRows {
    let mut rows = TeethEdgeRows::default();
    let (w, h) = (real.width as usize, real.height as usize);
    if (out.width as usize, out.height as usize) != (w, h) {
        return rows;
    }
    let on = |m: &GrayImage, x: usize, y: usize| m.as_raw()[y * w + x] >= 128;
    for x in 0..w {
        let mut opening = (0..h).filter(|&y| real.class[y * w + x] != MouthClass::Outside);
        let Some(top) = opening.next() else {
            continue;
        };
        let bottom = opening.next_back().unwrap_or(top);
        if real.upper_edge.is_some() {
            if let Some(g) = (0..h).rev().find(|&y| on(&real.upper, x, y)) {
                let o = (0..h).rev().find(|&y| on(&out.upper, x, y));
                rows.upper.push(o, top, g);
            }
        }
        if real.lower_edge.is_some() {
            if let Some(g) = (0..h).find(|&y| on(&real.lower, x, y)) {
                let o = (0..h).find(|&y| on(&out.lower, x, y));
                rows.lower.push(o, bottom, g);
            }
        }
    }
    rows
}

/// Column-wise teeth-edge error of `out` against `real` (segmentations of
/// the same crop): (sum of |dy| in crop px, columns counted), `None` when
/// the real crop shows no teeth. Both rows of [`teeth_edge_rows`] together;
/// see the module docs for the definition.
#[must_use]
pub fn teeth_edge_error(real: &MouthSegmentation, out: &MouthSegmentation) -> Option<(f64, usize)> {
    let r = teeth_edge_rows(real, out);
    let n = r.upper.columns + r.lower.columns;
    (n > 0).then_some((r.upper.abs + r.lower.abs, n))
}

/// The polygon the real inner mouth is searched in: the inner lip
/// (landmarks 60-67 of `lm`) grown [`HOLE_SEARCH_REACH`] of the way
/// towards the outer lip.
#[must_use]
pub fn mouth_search_polygon(lm: &Landmarks) -> [Point; 8] {
    let inner = lm.inner_lip();
    let mut out = inner;
    for ((o, p), &k) in out.iter_mut().zip(inner).zip(&OUTER_PARTNER) {
        let q = lm.get(k);
        *o = Point::new(
            p.x + HOLE_SEARCH_REACH * (q.x - p.x),
            p.y + HOLE_SEARCH_REACH * (q.y - p.y),
        );
    }
    out
}

/// The teeth module's mean-shift segmentation of the real inner mouth of
/// `frame` (face `lm`), in its mouth crop at the working scale
/// ([`MouthGeometry::default`]), over [`mouth_search_polygon`] instead of
/// the inner-lip polygon alone. It gives both the real inner mouth the
/// emptied region covers ([`emptied_region`]) and the teeth edges of the
/// teeth-edge measure.
#[must_use]
pub fn segment_inner_mouth(frame: &RgbImage, lm: &Landmarks) -> MouthSegmentation {
    let crop = MouthCrop::new(lm, MouthGeometry::default());
    let img = crop.extract(frame);
    let l = crop.landmarks_in_crop(lm);
    segment_mouth(
        &img,
        &mouth_search_polygon(&l),
        &l.outer_lip(),
        teeth_centre(&l).x,
        &SegmentParams::default(),
    )
}

/// Whether a segmentation class is the inner mouth (not lips, gums or the
/// outside).
fn inner_mouth_class(c: MouthClass) -> bool {
    matches!(
        c,
        MouthClass::Teeth | MouthClass::Tongue | MouthClass::Cavity
    )
}

/// The region the protocol empties and compares in, as a `width x height`
/// 0/255 mask for the face `lm` (in the mask's coordinates): the inner-lip
/// polygon dilated by [`EMPTY_DILATION`], together with the real inner
/// mouth as `real` (its [`segment_inner_mouth`]) finds it (teeth, tongue,
/// cavity) inside the outer lip (landmarks 48-59), carried from the crop
/// into the mask through the crop's similarity and dilated by
/// [`HOLE_EDGE_DILATION`].
#[must_use]
pub fn emptied_region(
    width: u32,
    height: u32,
    lm: &Landmarks,
    real: &MouthSegmentation,
) -> GrayImage {
    let mut hole = inner_mouth_mask(width, height, lm, EMPTY_DILATION);
    let to_crop = MouthCrop::new(lm, MouthGeometry::default()).to_crop;
    let outer = crate::raster::mask::polygon(width, height, &lm.outer_lip());
    let mut seen = GrayImage::new(width, height);
    let (cw, ch) = (i64::from(real.width), i64::from(real.height));
    for (x, y, v) in outer.enumerate_pixels() {
        if v.0[0] < 128 {
            continue;
        }
        let p = to_crop.apply(Point::new(x as f32, y as f32));
        let (u, w) = (p.x.round() as i64, p.y.round() as i64);
        if (0..cw).contains(&u)
            && (0..ch).contains(&w)
            && inner_mouth_class(real.class[(w * cw + u) as usize])
        {
            seen.put_pixel(x, y, image::Luma([255]));
        }
    }
    let seen = crate::raster::mask::morph(&seen, HOLE_EDGE_DILATION);
    for (h, s) in hole.iter_mut().zip(seen.iter()) {
        *h = (*h).max(*s);
    }
    hole
}

#[derive(Default)]
struct Mean {
    sum: f64,
    n: u64,
}

impl Mean {
    fn push(&mut self, v: f64) {
        if v.is_finite() {
            self.sum += v;
            self.n += 1;
        }
    }
    fn get(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.sum / self.n as f64
        }
    }
}

struct Accumulator {
    psnr: Mean,
    ssim: Mean,
    psnr_e: Mean,
    ssim_e: Mean,
    sharp_out: f64,
    sharp_real: f64,
    temporal: TemporalError,
    teeth_sum: f64,
    teeth_n: usize,
    /// Each measured frame's mean teeth-edge error, frame px.
    teeth_frames: Vec<f64>,
    /// The teeth-edge columns by row, frame px.
    teeth_rows: TeethEdgeRows,
    /// The C2ST features of the output, one per measured frame.
    c2st: Vec<Vec<f32>>,
    /// The tongue against the real one (None: not measured).
    tongue: Option<TongueTally>,
}

impl Accumulator {
    fn new() -> Self {
        Accumulator {
            psnr: Mean::default(),
            ssim: Mean::default(),
            psnr_e: Mean::default(),
            ssim_e: Mean::default(),
            sharp_out: 0.0,
            sharp_real: 0.0,
            temporal: TemporalError::new(),
            teeth_sum: 0.0,
            teeth_n: 0,
            teeth_frames: Vec::new(),
            teeth_rows: TeethEdgeRows::default(),
            c2st: Vec::new(),
            tongue: None,
        }
    }

    /// The scores, `real` the real frames' C2ST features.
    fn scores(&self, real: &[Vec<f32>]) -> MethodScores {
        let (te, mo, mg) = self.temporal.result();
        MethodScores {
            psnr: self.psnr.get(),
            ssim: self.ssim.get(),
            psnr_ellipse: self.psnr_e.get(),
            ssim_ellipse: self.ssim_e.get(),
            sharpness_ratio: if self.sharp_real > 0.0 {
                self.sharp_out / self.sharp_real
            } else {
                f64::NAN
            },
            temporal_error: te,
            motion: mo,
            real_motion: mg,
            teeth_edge_px: (self.teeth_n > 0).then(|| self.teeth_sum / self.teeth_n as f64),
            teeth_edge_median_px: median(&self.teeth_frames),
            teeth_rows: (self.teeth_n > 0).then(|| TeethRowScores {
                upper: self.teeth_rows.upper.score(),
                lower: self.teeth_rows.lower.score(),
            }),
            c2st_accuracy: c2st_accuracy(real, &self.c2st),
            tongue: self.tongue.as_ref().map(TongueTally::result),
        }
    }
}

/// The median of `v` (the mean of the middle two for an even count; None
/// when empty).
fn median(v: &[f64]) -> Option<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

/// The rectangle the clip's measures run in (frame px).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct MouthBox {
    x: u32,
    y: u32,
    w: u32,
    h: u32,
}

impl MouthBox {
    fn of_clip(lms: &[Option<Landmarks>], fw: u32, fh: u32) -> MouthBox {
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        let mut eyes: Vec<f32> = Vec::new();
        for lm in lms.iter().flatten() {
            let (c, rx, ry) = mouth_ellipse(lm, 1.25, 4.0);
            x0 = x0.min(c.x - rx);
            x1 = x1.max(c.x + rx);
            y0 = y0.min(c.y - ry);
            y1 = y1.max(c.y + ry);
            eyes.push(lm.inter_eye_distance());
        }
        eyes.sort_by(f32::total_cmp);
        let eye = eyes.get(eyes.len() / 2).copied().unwrap_or(0.0);
        // Room for the SSIM window (radius 5) and the contact sheet's crops.
        let margin = (0.35 * eye).max(8.0);
        let bx0 = (x0 - margin).floor().max(0.0) as u32;
        let by0 = (y0 - margin).floor().max(0.0) as u32;
        let bx1 = ((x1 + margin).ceil().max(0.0) as u32).min(fw);
        let by1 = ((y1 + margin).ceil().max(0.0) as u32).min(fh);
        MouthBox {
            x: bx0.min(fw.saturating_sub(1)),
            y: by0.min(fh.saturating_sub(1)),
            w: bx1.saturating_sub(bx0).max(1),
            h: by1.saturating_sub(by0).max(1),
        }
    }

    fn crop(&self, img: &RgbImage) -> RgbImage {
        image::imageops::crop_imm(img, self.x, self.y, self.w, self.h).to_image()
    }

    fn landmarks(&self, lm: &Landmarks) -> Landmarks {
        let mut out = *lm;
        for p in out.0.iter_mut() {
            *p = Point::new(p.x - self.x as f32, p.y - self.y as f32);
        }
        out
    }
}

/// Frames of a clip in which `--face all` counts the faces.
pub const FACES_SCANNED: u64 = 50;

/// What the first pass learns about a clip.
struct Scan {
    lms: Vec<Option<Landmarks>>,
    /// The first [`REFERENCE_WINDOW`] frames' landmarks, held-out frames
    /// included: where `apply` looks for the closed-mouth frames.
    reference: Vec<Option<Landmarks>>,
    width: u32,
    height: u32,
    /// The video's frame rate.
    fps: f64,
    /// The container's frame count, if it gives one.
    container_frames: Option<u64>,
    /// The widest-opening frames (index, image, landmarks), widest first:
    /// after the evaluated frames when the clip has more.
    widest: Vec<(usize, RgbImage, Landmarks)>,
}

fn scan(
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
fn anchors(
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
fn teeth_db(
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
fn tongue_plan(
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

/// Tile geometry of the contact sheet: the mouth at the working scale.
const TILE: MouthGeometry = MouthGeometry {
    width: 161,
    height: 111,
    inter_eye: crate::face::mouth::WORKING_INTER_EYE,
};

/// The frames shown in the sheet: at evenly spaced quantiles of the
/// opening among the open-mouth half of the frames, never the teeth photo.
fn sheet_frames(lms: &[Option<Landmarks>], rows: usize, exclude: Option<usize>) -> Vec<usize> {
    let mut open: Vec<(usize, f32)> = lms
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != exclude)
        .filter_map(|(i, l)| l.as_ref().map(|l| (i, place::normalized_opening(l))))
        .collect();
    open.sort_by(|a, b| b.1.total_cmp(&a.1));
    let half = open.len().div_ceil(2);
    let mut out: Vec<usize> = (0..rows.min(half))
        .map(|k| open[(k * half) / rows.max(1)].0)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

struct FilterMethod {
    filter: MouthFilter,
}

/// Runs the protocol. `progress` gets the clip's index and its frames.
pub fn run(job: &EvalJob, progress: &mut dyn FnMut(usize, Progress)) -> Result<EvalReport> {
    if job.clips.is_empty() {
        return Err(Error::Invalid {
            what: "evaluation clips",
            value: "none".into(),
            expected: "at least one video".into(),
        });
    }
    if job.methods.is_empty() {
        return Err(Error::Invalid {
            what: "evaluation methods",
            value: "none".into(),
            expected: "at least one method".into(),
        });
    }
    let needs_filter = job.methods.iter().any(|m| m.preset().is_some());
    let lip_db = if needs_filter {
        Some(Database::open(&job.lips)?)
    } else {
        None
    };
    let first = match job.face {
        FaceChoice::All => FaceChoice::Id(FaceId(0)),
        c => c,
    };
    let mut tracker = FaceFollower::new(
        DlibLandmarks::new(job.model.as_deref())?,
        TrackerConfig::default(),
        first,
    );
    let mut filter_tracker = FaceFollower::new(
        DlibLandmarks::new(job.model.as_deref())?,
        TrackerConfig {
            smoothing: job.overrides.smoothing,
            ..TrackerConfig::default()
        },
        first,
    );
    let mut clips = Vec::new();
    let mut tiles: Vec<Vec<RgbImage>> = Vec::new();
    let mut tongue_tiles: Vec<Vec<RgbImage>> = Vec::new();
    for (ci, clip) in job.clips.iter().enumerate() {
        // `all`: every face the clip's first frames show, one entry each.
        let faces = if job.face.is_all() {
            let ids = faces_of(
                clip,
                job.max_frames.unwrap_or(u64::MAX).min(FACES_SCANNED),
                DlibLandmarks::new(job.model.as_deref())?,
            )?;
            ids.into_iter().map(|id| Some(FaceChoice::Id(id))).collect()
        } else {
            vec![None]
        };
        for face in faces {
            if face.is_some() {
                tracker.restart(face);
                filter_tracker.restart(face);
            }
            let run = run_clip(
                job,
                ci,
                clip,
                lip_db.as_ref(),
                (&mut tracker, &mut filter_tracker),
                face,
                progress,
            )?;
            clips.push(run.report);
            tiles.extend(run.rows);
            tongue_tiles.extend(run.tongue_rows);
        }
    }
    let settings = format!(
        "{} frames per clip, filter landmarks {}, teeth edges every {} frame(s), lip database {} \
         leave-one-person-out, Telea radius {TELEA_RADIUS} px",
        job.max_frames
            .map_or("all".to_string(), |m| format!("at most {m}")),
        match job.landmarks {
            LandmarkSource::Emptied => "tracked on the emptied frames",
            LandmarkSource::Real => "of the real frames",
        },
        job.teeth_every.max(1),
        job.lips.display()
    );
    Ok(EvalReport {
        clips,
        methods: job.methods.clone(),
        sheet: contact_sheet(&tiles, job.methods.len() + 1),
        tongue_sheet: (!tongue_tiles.is_empty())
            .then(|| contact_sheet(&tongue_tiles, job.methods.len() + 1)),
        settings,
    })
}

/// Rows of equally sized tiles on white (`cols` tiles per row).
fn contact_sheet(rows: &[Vec<RgbImage>], cols: usize) -> RgbImage {
    const GAP: u32 = 3;
    let (tw, th) = rows
        .iter()
        .flatten()
        .next()
        .map_or((TILE.width, TILE.height), RgbImage::dimensions);
    let w = cols as u32 * (tw + GAP) + GAP;
    let h = (rows.len().max(1) as u32) * (th + GAP) + GAP;
    let mut sheet = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    for (r, row) in rows.iter().enumerate() {
        for (c, t) in row.iter().enumerate() {
            let x = GAP + c as u32 * (tw + GAP);
            let y = GAP + r as u32 * (th + GAP);
            image::imageops::replace(&mut sheet, t, i64::from(x), i64::from(y));
        }
    }
    sheet
}

/// One clip's report and sheet rows.
struct ClipRun {
    report: ClipReport,
    /// Rows of the contact sheet.
    rows: Vec<Vec<RgbImage>>,
    /// Rows of the tongue sheet (empty without timing).
    tongue_rows: Vec<Vec<RgbImage>>,
}

#[allow(clippy::too_many_lines)]
fn run_clip(
    job: &EvalJob,
    ci: usize,
    clip: &EvalClip,
    lip_db: Option<&Database>,
    (tracker, filter_tracker): (&mut FaceFollower, &mut FaceFollower),
    face: Option<FaceChoice>,
    progress: &mut dyn FnMut(usize, Progress),
) -> Result<ClipRun> {
    let cancel = job.cancel.as_ref();
    filter_tracker.restart(None);
    let sc = scan(clip, job.max_frames, tracker, cancel)?;
    let mut notes = Vec::new();
    let bx = MouthBox::of_clip(&sc.lms, sc.width, sc.height);
    let needs_filter = job.methods.iter().any(|m| m.preset().is_some());
    // Clip level: teeth, anchors, lip crops without this person.
    let ((teeth, teeth_photo), lips, lip_count) = if needs_filter {
        let db = lip_db.ok_or_else(|| Error::Invalid {
            what: "lip database",
            value: "none".into(),
            expected: "a lip database for the filter methods".into(),
        })?;
        if !db.entries().iter().any(|e| e.person == clip.person) {
            notes.push(format!(
                "person {:?} has no entries in {}: nothing left out (check --person)",
                clip.person,
                job.lips.display()
            ));
        }
        let crops = Arc::new(LipCrops::from_database(
            db,
            Some(&clip.person),
            job.cancel.as_deref(),
        )?);
        let n = crops.len();
        (teeth_db(clip, &sc, tracker, &mut notes)?, Some(crops), n)
    } else {
        ((None, None), None, 0)
    };
    let teeth = teeth.map(Arc::new);
    let anchors = teeth
        .as_ref()
        .and_then(|db| anchors(&sc.reference, db, &mut notes));
    if let (Some(db), Some(_)) = (&teeth, anchors) {
        if job.methods.contains(&Method::Default) || job.methods.contains(&Method::Composite) {
            notes.extend(
                Preset::Improved
                    .settings()
                    .with(&job.overrides)
                    .teeth_anchoring
                    .describe(&db.meta)
                    .map(String::from),
            );
        }
    }
    let plan = match &clip.timing {
        Some(t) => tongue_plan(
            clip,
            t,
            &sc,
            &TongueSource::builtin(TongueStyle::default())?,
            &mut notes,
        )?,
        None => None,
    };
    let mut filters: Vec<Option<FilterMethod>> = Vec::new();
    for m in &job.methods {
        filters.push(match m.preset() {
            Some(p) => {
                let settings = p.settings().with(&job.overrides);
                let placer = match (&teeth, anchors) {
                    (Some(db), Some(a)) => Some(TeethPlacer::with_anchors(
                        db.clone(),
                        settings.teeth_anchoring.anchors(
                            a,
                            &db.meta,
                            settings.rest_incisal_display,
                        ),
                    )),
                    _ => None,
                };
                let lips = if *m == Method::Composite {
                    None
                } else {
                    lips.clone()
                };
                let config = settings.render;
                let renderer = FrameRenderer::new(config, lips)?;
                let tongue = TongueSource::builtin(TongueStyle::default())?;
                Some(FilterMethod {
                    filter: MouthFilter::new(renderer, placer, plan.clone(), tongue),
                })
            }
            None => None,
        });
    }
    let samples = sheet_frames(&sc.lms, job.sheet_rows, teeth_photo);
    let mut rows: Vec<Vec<RgbImage>> = Vec::new();
    let mut acc: Vec<Accumulator> = job
        .methods
        .iter()
        .map(|_| Accumulator {
            tongue: plan.is_some().then(TongueTally::default),
            ..Accumulator::new()
        })
        .collect();
    let mut real_tongue = plan.is_some().then(TongueTally::default);
    let mut tongue_rows: Vec<Vec<RgbImage>> = Vec::new();
    let mut c2st_real: Vec<Vec<f32>> = Vec::new();
    let (mut frames, mut skipped, mut passed) = (0u64, 0u64, 0u64);
    let (mut teeth_frames, mut tongue_frames) = (0u64, 0u64);
    let mut src = video::open(&clip.video, FrameRate::new(25, 1))?;
    let dump_dir = match &job.dump {
        Some(d) => {
            // Numbered in the job's order: two clips may share a file name.
            let name = clip
                .video
                .file_stem()
                .map_or_else(|| "clip".to_string(), |n| n.to_string_lossy().into_owned());
            let dir = d.join(format!("{ci:02}_{name}"));
            std::fs::create_dir_all(&dir).map_err(|e| Error::io("creating", &dir, e))?;
            Some(dir)
        }
        None => None,
    };
    let dump_path = |index: usize, what: &str| {
        dump_dir
            .as_ref()
            .map(|d| d.join(format!("{index:05}_{what}.png")))
    };
    let mut g = RgbImage::new(sc.width, sc.height);
    let mut e = RgbImage::new(sc.width, sc.height);
    let mut work = RgbImage::new(sc.width, sc.height);
    let total = sc.lms.len() as u64;
    let mut t = 0usize;
    while t < sc.lms.len() && src.read_frame(&mut g)? {
        check_cancel(cancel)?;
        let index = t;
        t += 1;
        progress(
            ci,
            Progress {
                done: t as u64,
                total: Some(total),
            },
        );
        let Some(lm) = sc.lms[index] else {
            skipped += 1;
            for (f, a) in filters.iter_mut().zip(acc.iter_mut()) {
                if let Some(f) = f {
                    f.filter.reset();
                }
                a.temporal.break_sequence();
            }
            filter_tracker.reset();
            continue;
        };
        frames += 1;
        let lb = bx.landmarks(&lm);
        // The real inner mouth, segmented in every frame: it shapes the
        // hole, and its teeth edges are the teeth-edge measure's.
        let seg = segment_inner_mouth(&g, &lm);
        let hole = emptied_region(bx.w, bx.h, &lb, &seg);
        let ellipse = mouth_ellipse_mask(bx.w, bx.h, &lb);
        let eroded = inner_mouth_mask(bx.w, bx.h, &lb, -SHARPNESS_EROSION);
        // E: the inner mouth emptied (the mask lies inside the box).
        e.clone_from(&g);
        for (x, y, v) in hole.enumerate_pixels() {
            if v.0[0] >= 128 {
                e.put_pixel(x + bx.x, y + bx.y, EMPTY_COLOUR);
            }
        }
        let g_box = bx.crop(&g);
        let e_box = bx.crop(&e);
        if let (Some(real), Some(emptied), Some(hole_png)) = (
            dump_path(index, "real"),
            dump_path(index, "emptied"),
            dump_path(index, "hole"),
        ) {
            write_png(real, &g_box)?;
            write_png(emptied, &e_box)?;
            write_png(hole_png, &hole)?;
        }
        let lm_filter = if needs_filter {
            match job.landmarks {
                LandmarkSource::Real => Some(lm),
                LandmarkSource::Emptied => filter_tracker.next_frame(&e),
            }
        } else {
            None
        };
        if needs_filter && lm_filter.is_none() {
            passed += 1;
        }
        let real_sharp = laplacian_variance(&g_box, &eroded);
        let teeth_now = job.teeth_every <= 1 || index % job.teeth_every as usize == 0;
        let real_seg =
            (teeth_now && (seg.upper_edge.is_some() || seg.lower_edge.is_some())).then_some(&seg);
        teeth_frames += u64::from(real_seg.is_some());
        let frame_per_crop = 1.0
            / MouthCrop::new(&lm, MouthGeometry::default())
                .to_crop
                .scale();
        let patch = MouthPatch::new(&lb);
        c2st_real.push(patch.features(&g_box, &hole));
        let sample = samples.contains(&index);
        let mut tongue_now = false;
        let mut row = Vec::new();
        if sample {
            row.push(MouthCrop::new(&lb, TILE).extract(&g_box));
        }
        // The real tongue, when the clip's timing makes it measured.
        let real_t = real_tongue.as_mut().map(|tally| {
            let f = find_tongue(&g, &lm);
            tally.push(&f, &f);
            f
        });
        let mut tongue_row = Vec::new();
        if let (true, Some(f)) = (sample, &real_t) {
            tongue_row.push(f.overlay(&lm));
        }
        for ((m, f), a) in job
            .methods
            .iter()
            .zip(filters.iter_mut())
            .zip(acc.iter_mut())
        {
            let o_box = match m {
                Method::Emptied => e_box.clone(),
                Method::Harmonic => {
                    let mut o = e_box.clone();
                    harmonic_fill(&mut o, &hole)?;
                    o
                }
                Method::Telea => {
                    let mut o = e_box.clone();
                    telea(&mut o, &hole, TELEA_RADIUS)?;
                    o
                }
                Method::Paper | Method::Default | Method::Composite => {
                    work.clone_from(&e);
                    if let Some(f) = f {
                        match &lm_filter {
                            Some(l) => {
                                let outcome = f.filter.frame(&mut work, index as u64, l)?;
                                tongue_now |= outcome.tongue.is_some();
                            }
                            None => f.filter.reset(),
                        }
                    }
                    bx.crop(&work)
                }
            };
            // (The emptied method's output is the `_emptied.png` above.)
            if let Some(p) = dump_path(index, m.name()).filter(|_| *m != Method::Emptied) {
                write_png(p, &o_box)?;
            }
            a.psnr.push(psnr(&o_box, &g_box, &hole));
            a.ssim.push(ssim(&o_box, &g_box, &hole));
            a.psnr_e.push(psnr(&o_box, &g_box, &ellipse));
            a.ssim_e.push(ssim(&o_box, &g_box, &ellipse));
            let s = laplacian_variance(&o_box, &eroded);
            if s.is_finite() && real_sharp.is_finite() {
                a.sharp_out += s;
                a.sharp_real += real_sharp;
            }
            a.temporal.push(&o_box, &g_box, &hole);
            a.c2st.push(patch.features(&o_box, &hole));
            if let Some(rs) = real_seg {
                // O in full-frame coordinates for the segmentation's crop.
                work.clone_from(&g);
                image::imageops::replace(&mut work, &o_box, i64::from(bx.x), i64::from(bx.y));
                let os = segment_inner_mouth(&work, &lm);
                let rows = teeth_edge_rows(rs, &os);
                let (sum, n) = (
                    rows.upper.abs + rows.lower.abs,
                    rows.upper.columns + rows.lower.columns,
                );
                if n > 0 {
                    let k = f64::from(frame_per_crop);
                    a.teeth_sum += sum * k;
                    a.teeth_n += n;
                    a.teeth_frames.push(sum * k / n as f64);
                    a.teeth_rows.upper.add(&rows.upper, k);
                    a.teeth_rows.lower.add(&rows.lower, k);
                }
            }
            if let (Some(rt), Some(tally)) = (&real_t, a.tongue.as_mut()) {
                work.clone_from(&g);
                image::imageops::replace(&mut work, &o_box, i64::from(bx.x), i64::from(bx.y));
                let ot = find_tongue(&work, &lm);
                tally.push(rt, &ot);
                if sample {
                    tongue_row.push(ot.overlay(&lm));
                }
            }
            if sample {
                row.push(MouthCrop::new(&lb, TILE).extract(&o_box));
            }
        }
        tongue_frames += u64::from(tongue_now);
        if sample {
            rows.push(row);
            if !tongue_row.is_empty() {
                tongue_rows.push(tongue_row);
            }
        }
    }
    check_cancel(cancel)?;
    tracker.restart(None);
    let mut clip_name = clip.video.file_name().map_or_else(
        || clip.video.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    match face.unwrap_or(job.face) {
        FaceChoice::Largest => {}
        c => clip_name.push_str(&format!(" (face {c})")),
    }
    let report = ClipReport {
        clip: clip_name,
        person: clip.person.clone(),
        frames,
        frames_without_face: skipped,
        frames_without_emptied_face: passed,
        teeth_frames,
        tongue_frames,
        real_tongue_frames: real_tongue.as_ref().map(TongueTally::real_frames),
        lip_crops: lip_count,
        notes,
        methods: job
            .methods
            .iter()
            .zip(&acc)
            .map(|(m, a)| (*m, a.scores(&c2st_real)))
            .collect(),
    };
    Ok(ClipRun {
        report,
        rows,
        tongue_rows,
    })
}

/// A table cell of `v` with `d` decimals, or `-` when it is not measurable
/// (`NaN`).
fn table_cell(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "-".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_of_odd_and_even_counts_and_none_of_nothing() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[f64::NAN, 5.0]), Some(5.0));
        assert_eq!(median(&[]), None);
    }
    use crate::eval::metrics::tests::noise;

    #[test]
    fn method_names_round_trip_and_lists_parse() {
        for (n, m) in Method::ALL {
            assert_eq!(Method::from_name(n).unwrap(), m);
            assert_eq!(m.name(), n);
        }
        assert_eq!(
            Method::parse_list("default, emptied,default,telea").unwrap(),
            vec![Method::Default, Method::Emptied, Method::Telea]
        );
        let e = Method::parse_list("emptied,opencv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("opencv"), "{e}");
        assert!(Method::parse_list(" , ").is_err());
        assert_eq!(Method::Paper.preset(), Some(Preset::Paper));
        assert_eq!(Method::Default.preset(), Some(Preset::Improved));
        assert_eq!(Method::Telea.preset(), None);
    }

    /// A face whose mouth is centred at (`cx`, `cy`), opening `open` px.
    fn face(cx: f32, cy: f32, open: f32) -> Landmarks {
        crate::face::synthetic::face(
            cx,
            cy,
            open,
            crate::face::synthetic::Lips {
                outer: (40.0, 10.0),
                inner_half_width: 30.0,
                eyes: (45.0, 90.0),
            },
        )
    }

    #[test]
    fn measures_in_the_mouth_box_equal_the_whole_frames() {
        // The protocol measures in one box per clip; the box must hold
        // every masked pixel and the SSIM windows around them.
        let (w, h) = (320, 260);
        let lms: Vec<Option<Landmarks>> = vec![
            Some(face(150.0, 170.0, 12.0)),
            None,
            Some(face(170.0, 160.0, 30.0)),
        ];
        let bx = MouthBox::of_clip(&lms, w, h);
        for (seed, lm) in lms.iter().flatten().enumerate() {
            let a = noise(w, h, 2 * seed as u32 + 1);
            let b = image::imageops::blur(&noise(w, h, 2 * seed as u32 + 2), 1.0);
            let lb = bx.landmarks(lm);
            for (full, boxed) in [
                (
                    inner_mouth_mask(w, h, lm, EMPTY_DILATION),
                    inner_mouth_mask(bx.w, bx.h, &lb, EMPTY_DILATION),
                ),
                (
                    mouth_ellipse_mask(w, h, lm),
                    mouth_ellipse_mask(bx.w, bx.h, &lb),
                ),
                (
                    inner_mouth_mask(w, h, lm, -SHARPNESS_EROSION),
                    inner_mouth_mask(bx.w, bx.h, &lb, -SHARPNESS_EROSION),
                ),
            ] {
                let n = crate::raster::mask::count(&full);
                assert!(n > 0);
                assert_eq!(crate::raster::mask::count(&boxed), n, "mask cut by the box");
                let (ab, bb) = (bx.crop(&a), bx.crop(&b));
                let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 * x.abs().max(1.0);
                assert!(close(psnr(&a, &b, &full), psnr(&ab, &bb, &boxed)));
                assert!(close(ssim(&a, &b, &full), ssim(&ab, &bb, &boxed)));
                assert!(close(
                    laplacian_variance(&a, &full),
                    laplacian_variance(&ab, &boxed)
                ));
            }
        }
    }

    #[test]
    fn sheet_frames_are_open_mouths_and_never_the_teeth_photo() {
        let lms: Vec<Option<Landmarks>> = (0..10)
            .map(|i| (i != 3).then(|| face(100.0, 100.0, i as f32 * 2.0)))
            .collect();
        let f = sheet_frames(&lms, 2, Some(9));
        assert_eq!(f.len(), 2);
        assert!(!f.contains(&9) && !f.contains(&3));
        // The open-mouth half: openings 8..16 px (frames 4..8).
        assert!(f.iter().all(|&i| (4..9).contains(&i)), "{f:?}");
    }

    /// A segmentation of a `w x h` crop: opening rows `top..=bottom` in
    /// columns `x0..x1`, upper teeth down to `upper` (inclusive) and lower
    /// teeth from `lower`.
    fn seg(top: u32, bottom: u32, upper: Option<u32>, lower: Option<u32>) -> MouthSegmentation {
        let (w, h, x0, x1) = (30u32, 40u32, 5u32, 25u32);
        let mut class = vec![MouthClass::Outside; (w * h) as usize];
        let mut um = GrayImage::new(w, h);
        let mut lmk = GrayImage::new(w, h);
        for y in top..=bottom {
            for x in x0..x1 {
                let i = (y * w + x) as usize;
                class[i] = MouthClass::Cavity;
                if upper.is_some_and(|u| y <= u) {
                    class[i] = MouthClass::Teeth;
                    um.put_pixel(x, y, image::Luma([255]));
                }
                if lower.is_some_and(|l| y >= l) {
                    class[i] = MouthClass::Teeth;
                    lmk.put_pixel(x, y, image::Luma([255]));
                }
            }
        }
        MouthSegmentation {
            width: w,
            height: h,
            class,
            region: vec![u32::MAX; (w * h) as usize],
            regions: 0,
            upper: um,
            lower: lmk,
            upper_edge: upper.map(|u| Point::new(15.0, u as f32)),
            lower_edge: lower.map(|l| Point::new(15.0, l as f32)),
            opening_area: ((bottom - top + 1) * (x1 - x0)) as usize,
        }
    }

    #[test]
    fn teeth_edge_error_measures_the_edge_shift_column_by_column() {
        let real = seg(10, 30, Some(16), Some(26));
        // Identical: zero, over 20 columns x 2 edges.
        assert_eq!(teeth_edge_error(&real, &real), Some((0.0, 40)));
        // Upper edge 3 px lower, lower edge 1 px higher: mean 2 px.
        let (s, n) = teeth_edge_error(&real, &seg(10, 30, Some(19), Some(25))).unwrap();
        assert_eq!(n, 40);
        assert!((s / n as f64 - 2.0).abs() < 1e-9);
        // No teeth at all in the output: counted from the lip line
        // (16 - 10 = 6 px above, 30 - 26 = 4 px below): mean 5 px.
        let (s, n) = teeth_edge_error(&real, &seg(10, 30, None, None)).unwrap();
        assert!((s / n as f64 - 5.0).abs() < 1e-9);
        // No real teeth: nothing to measure.
        assert_eq!(teeth_edge_error(&seg(10, 30, None, None), &real), None);
        // Only upper teeth in the real crop: only the upper edge counts.
        let upper_only = seg(10, 30, Some(16), None);
        assert_eq!(teeth_edge_error(&upper_only, &real).map(|r| r.1), Some(20));
    }

    #[test]
    fn teeth_edge_rows_split_the_error_by_row_and_sign() {
        let real = seg(10, 30, Some(16), Some(26));
        // Upper edge 3 px lower, lower edge 1 px higher.
        let r = teeth_edge_rows(&real, &seg(10, 30, Some(19), Some(25)));
        assert_eq!((r.upper.columns, r.lower.columns), (20, 20));
        assert_eq!((r.upper.signed, r.upper.abs), (60.0, 60.0));
        assert_eq!((r.lower.signed, r.lower.abs), (-20.0, 20.0));
        assert_eq!((r.upper.missing, r.lower.missing), (0, 0));
        // Both rows read as one band (all upper): the upper edge is the
        // band's bottom (30, 14 px low) and the lower row is missing,
        // counted from the bottom (30 - 26 = 4 px low).
        let r = teeth_edge_rows(&real, &seg(10, 30, Some(30), None));
        assert_eq!(r.upper.signed, 20.0 * 14.0);
        assert_eq!((r.lower.missing, r.lower.signed), (20, 20.0 * 4.0));
        // Per row scores, scaled to frame px (2 frame px per crop px).
        let mut acc = TeethEdgeRows::default();
        acc.upper.add(&r.upper, 2.0);
        acc.lower.add(&r.lower, 2.0);
        let (u, l) = (acc.upper.score(), acc.lower.score());
        assert_eq!((u.bias_px, u.error_px, u.missing), (28.0, 28.0, 0.0));
        assert_eq!((l.bias_px, l.missing), (8.0, 1.0));
        // Nothing measured: no score.
        assert!(RowEdges::default().score().bias_px.is_nan());
        // The total is the one teeth_edge_error gives.
        let (s, n) = teeth_edge_error(&real, &seg(10, 30, Some(30), None)).unwrap();
        assert_eq!((s, n), (20.0 * 14.0 + 20.0 * 4.0, 40));
    }

    #[test]
    fn teeth_edge_error_on_a_segmented_synthetic_mouth() {
        // A drawn mouth: red lips, dark cavity, white upper teeth; the
        // output's teeth end 4 px lower. The teeth module's segmentation
        // finds both edges and the measure is about 4 px.
        let draw = |edge: f32| {
            RgbImage::from_fn(241, 201, |x, y| {
                let (fx, fy) = (x as f32 - 120.0, y as f32 - 100.0);
                let inner = (fx / 40.0).powi(2) + (fy / 20.0).powi(2) <= 1.0;
                let outer = (fx / 55.0).powi(2) + (fy / 32.0).powi(2) <= 1.0;
                if inner {
                    if (y as f32) <= edge {
                        image::Rgb([235, 232, 220])
                    } else {
                        image::Rgb([30, 12, 14])
                    }
                } else if outer {
                    image::Rgb([175, 70, 80])
                } else {
                    image::Rgb([215, 170, 150])
                }
            })
        };
        let ring = |rx: f32, ry: f32, n: usize, phase: f32| -> Vec<Point> {
            (0..n)
                .map(|k| {
                    let a = phase + std::f32::consts::TAU * k as f32 / n as f32;
                    Point::new(120.0 + rx * a.cos(), 100.0 + ry * a.sin())
                })
                .collect()
        };
        // dlib order: outer lip from the left corner clockwise (image y
        // down), inner lip likewise.
        let outer = ring(55.0, 32.0, 12, std::f32::consts::PI);
        let inner = ring(40.0, 20.0, 8, std::f32::consts::PI);
        let segment = |img: &RgbImage| {
            crate::teeth::segment::segment_mouth(
                img,
                &inner,
                &outer,
                120.0,
                &crate::teeth::SegmentParams::default(),
            )
        };
        let real = segment(&draw(95.0));
        let out = segment(&draw(99.0));
        assert!(
            real.upper_edge.is_some(),
            "no teeth found in the drawn mouth"
        );
        let (s, n) = teeth_edge_error(&real, &out).unwrap();
        let mean = s / n as f64;
        assert!((mean - 4.0).abs() < 1.0, "mean edge error {mean:.2} px");
    }
}
