//! The evaluation protocol on real footage (`innermouth eval`): any talking
//! video is its own ground truth.
//!
//! Per clip:
//! 1. **Scan** (first pass, up to `max_frames`): landmarks of every real
//!    frame G (tracked), the closed-mouth frames for the skull anchors
//!    (as `apply` measures them: among the clip's first
//!    [`REFERENCE_WINDOW`](crate::pipeline::frame_filter::REFERENCE_WINDOW) frames, also those after the evaluated ones, as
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
//!    dilated by [`EMPTY_DILATION`](crate::face::mouth::EMPTY_DILATION) px, together with the teeth and
//!    cavity the segmentation finds inside the outer lip (landmarks 48-59)
//!    dilated by [`HOLE_EDGE_DILATION`] px (cavity only where darker than
//!    [`CAVITY_OF_LIP_LIGHTNESS`] of the lips: the lips' own shade is not
//!    the cavity), filled with [`EMPTY_COLOUR`]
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

use std::sync::Arc;

use super::c2st::{c2st_accuracy, MouthPatch, Reference};
use super::inpaint::{harmonic_fill, telea, TELEA_RADIUS};
use super::measure::{Accumulator, MouthBox, RealFrame};
use super::metrics::laplacian_variance;
use super::report::{contact_sheet, sheet_frames, TILE};
use super::scan::{anchors, faces_of, scan, teeth_db, tongue_plan, FaceFollower};
use super::tongue::{find_tongue, TongueTally};
use crate::db::Database;
use crate::error::{Error, Result};
use crate::face::mouth::{inner_mouth_mask, mouth_ellipse_mask, EMPTY_COLOUR};
use crate::face::smooth::OneEuroParams;
use crate::face::{
    DlibLandmarks, FaceChoice, FaceId, Landmarks, MouthCrop, MouthGeometry, TrackerConfig,
};
use crate::pipeline::filter::MouthFilter;
use crate::pipeline::render::FrameRenderer;
use crate::pipeline::settings::Preset;
use crate::pipeline::tongue_source::TongueSource;
use crate::pipeline::{check_cancel, Progress};
use crate::raster::{write_png, RgbImage};
use crate::synthesis::LipCrops;
use crate::teeth::TeethPlacer;
use crate::tongue::procedural::TongueStyle;
use crate::video::{self, FrameRate};

pub use super::hole::{
    emptied_region, mouth_search_polygon, segment_inner_mouth, CAVITY_OF_LIP_LIGHTNESS,
    HOLE_EDGE_DILATION, HOLE_SEARCH_REACH, OUTER_PARTNER,
};
pub use super::job::{EvalClip, EvalJob, LandmarkSource, Method};
pub use super::measure::{
    teeth_edge_error, teeth_edge_rows, MethodScores, RowEdges, RowScore, TeethEdgeRows,
    TeethRowScores, SHARPNESS_EROSION,
};
pub use super::report::{ClipReport, EvalReport, MethodMeans};
pub use super::scan::{FACES_SCANNED, TEETH_PHOTO_CANDIDATES, TEETH_PHOTO_SCAN};

struct FilterMethod {
    filter: MouthFilter,
}

/// The emptied frames' trackers, one per landmark smoothing the filter
/// methods' settings ask for (the paper preset follows every frame's
/// landmarks as found, the default smooths them), so that each method
/// gets the landmarks `apply` would give it.
struct FilterTrackers {
    trackers: Vec<(Option<OneEuroParams>, FaceFollower)>,
    /// Each method's tracker (None: not a filter method).
    of_method: Vec<Option<usize>>,
}

impl FilterTrackers {
    fn new(job: &EvalJob, first: FaceChoice) -> Result<Self> {
        let mut trackers: Vec<(Option<OneEuroParams>, FaceFollower)> = Vec::new();
        let mut of_method = Vec::new();
        for m in &job.methods {
            let Some(p) = m.preset() else {
                of_method.push(None);
                continue;
            };
            let smoothing = p.settings().with(&job.overrides).tracker.smoothing;
            let k = match trackers.iter().position(|(s, _)| *s == smoothing) {
                Some(k) => k,
                None => {
                    let config = TrackerConfig {
                        smoothing,
                        ..TrackerConfig::default()
                    };
                    let detector = DlibLandmarks::new(job.model.as_deref())?;
                    trackers.push((smoothing, FaceFollower::new(detector, config, first)));
                    trackers.len() - 1
                }
            };
            of_method.push(Some(k));
        }
        Ok(FilterTrackers {
            trackers,
            of_method,
        })
    }

    fn restart(&mut self, face: Option<FaceChoice>) {
        for (_, t) in &mut self.trackers {
            t.restart(face);
        }
    }

    fn reset(&mut self) {
        for (_, t) in &mut self.trackers {
            t.reset();
        }
    }

    /// Each tracker's landmarks in `img`.
    fn next_frame(&mut self, img: &RgbImage) -> Vec<Option<Landmarks>> {
        self.trackers
            .iter_mut()
            .map(|(_, t)| t.next_frame(img))
            .collect()
    }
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
    let mut filter_tracker = FilterTrackers::new(job, first)?;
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
    (tracker, filter_tracker): (&mut FaceFollower, &mut FilterTrackers),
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
                        settings.teeth_anchors(a, &db.meta),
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
        .map(|_| Accumulator::new(plan.is_some()))
        .collect();
    let mut real_tongue = plan.is_some().then(TongueTally::default);
    let mut tongue_rows: Vec<Vec<RgbImage>> = Vec::new();
    let mut c2st_real: Vec<Vec<f32>> = Vec::new();
    let mut c2st_references: Vec<Vec<Vec<f32>>> = vec![Vec::new(); Reference::ALL.len()];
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
        let g_box = bx.crop(&g);
        let hole = emptied_region(&g_box, &lb, &seg);
        let ellipse = mouth_ellipse_mask(bx.w, bx.h, &lb);
        let eroded = inner_mouth_mask(bx.w, bx.h, &lb, -SHARPNESS_EROSION);
        // E: the inner mouth emptied (the mask lies inside the box).
        e.clone_from(&g);
        for (x, y, v) in hole.enumerate_pixels() {
            if v.0[0] >= 128 {
                e.put_pixel(x + bx.x, y + bx.y, EMPTY_COLOUR);
            }
        }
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
        // The landmarks each tracker finds (their faces are the same, only
        // their smoothing differs).
        let lm_filters: Vec<Option<Landmarks>> = if needs_filter {
            match job.landmarks {
                LandmarkSource::Real => vec![Some(lm); filter_tracker.trackers.len()],
                LandmarkSource::Emptied => filter_tracker.next_frame(&e),
            }
        } else {
            Vec::new()
        };
        if needs_filter && lm_filters.iter().all(Option::is_none) {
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
        for (r, v) in Reference::ALL.iter().zip(c2st_references.iter_mut()) {
            v.push(patch.features(&r.apply(&g_box, &hole, frame_per_crop), &hole));
        }
        let real = RealFrame {
            frame: &g,
            landmarks: &lm,
            bx,
            mouth: &g_box,
            hole: &hole,
            ellipse: &ellipse,
            eroded: &eroded,
            sharpness: real_sharp,
            patch: &patch,
            teeth: real_seg,
            frame_per_crop,
        };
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
        for (mi, ((m, f), a)) in job
            .methods
            .iter()
            .zip(filters.iter_mut())
            .zip(acc.iter_mut())
            .enumerate()
        {
            let lm_filter = filter_tracker.of_method[mi].and_then(|k| lm_filters[k]);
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
            a.push(&real, &o_box, &mut work);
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
        c2st_references: Reference::ALL
            .iter()
            .zip(&c2st_references)
            .map(|(r, v)| (*r, c2st_accuracy(&c2st_real, v)))
            .collect(),
    };
    Ok(ClipRun {
        report,
        rows,
        tongue_rows,
    })
}
