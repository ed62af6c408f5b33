//! `innermouth teeth build | place | sheet`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use innermouth::face::{DlibLandmarks, FaceTracker, Landmarks, TrackerConfig};
use innermouth::output::{ensure_not_input, write_atomic};
use innermouth::pipeline::Progress;
use innermouth::raster::{write_png, RgbImage, RgbaImage};
use innermouth::teeth::accuracy::{measure_frame, summarize, EdgeCheck};
use innermouth::teeth::place::{
    closed_frames, composite_into_frame, find_closed_frame, normalized_opening, CLOSED_WINDOW,
};
use innermouth::teeth::{build_from_photo, sheet, SkullAnchors, TeethDb, TeethPlacer};
use innermouth::video::{self, FrameRate};

use crate::progress::FrameBar;

/// `innermouth teeth`.
#[derive(Debug, Args)]
pub struct TeethArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: TeethCommand,
}

/// The teeth subcommands.
#[derive(Debug, Subcommand)]
pub enum TeethCommand {
    /// Build the 51-image teeth database from one frontal photo showing teeth.
    Build(BuildArgs),
    /// Place the database's teeth over a talking-face video (and measure how
    /// well the predicted teeth edges match the real ones).
    Place(PlaceArgs),
    /// Draw a contact sheet of a teeth database.
    Sheet(SheetArgs),
}

/// `innermouth teeth build`.
#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The frontal teeth photo (PNG or JPEG).
    pub photo: PathBuf,
    /// The animation (video, image or folder of frames) whose face size the
    /// database is scaled to [default: the working scale, 110 px between
    /// the eyes].
    #[arg(long, value_name = "VIDEO|IMAGE")]
    pub reference: Option<PathBuf>,
    /// The database file to write.
    #[arg(long, value_name = "teeth.imdb")]
    pub out: PathBuf,
    /// The dlib 68-point model.
    #[arg(long, value_name = "FILE.dat")]
    pub model: Option<PathBuf>,
    /// Only errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `innermouth teeth place`.
#[derive(Debug, Args)]
pub struct PlaceArgs {
    /// The talking-face video.
    #[arg(long, value_name = "VIDEO")]
    pub video: PathBuf,
    /// The teeth database.
    #[arg(long, value_name = "teeth.imdb")]
    pub teeth: PathBuf,
    /// The video to write, with the placed teeth drawn over the frames.
    #[arg(long, value_name = "OUT.mp4")]
    pub out: Option<PathBuf>,
    /// The closed-mouth reference frame [default: found automatically, the
    /// smallest inner-lip opening over --window frames].
    #[arg(long, value_name = "N")]
    pub reference_frame: Option<usize>,
    /// Frames averaged when looking for the closed-mouth frame.
    #[arg(long, value_name = "N", default_value_t = CLOSED_WINDOW)]
    pub window: usize,
    /// The anchors are the median over every frame whose inner-lip opening
    /// is within PX (working scale) of the smallest, rather than one
    /// frame's (less sensitive to one frame's landmarks and head pitch).
    #[arg(long, value_name = "PX", default_value_t = 1.0)]
    pub closed_within: f32,
    /// Use the one closed-mouth frame only (the paper's reference), not the
    /// median over the closed frames.
    #[arg(long)]
    pub single_reference: bool,
    /// Write per-frame placements and edge checks as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Stop after this many frames.
    #[arg(long, value_name = "N")]
    pub max_frames: Option<u64>,
    /// The dlib 68-point model.
    #[arg(long, value_name = "FILE.dat")]
    pub model: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `innermouth teeth sheet`.
#[derive(Debug, Args)]
pub struct SheetArgs {
    /// The teeth database.
    pub teeth: PathBuf,
    /// The PNG to write.
    #[arg(long, value_name = "SHEET.png")]
    pub out: PathBuf,
    /// Show every N-th database image.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub every: usize,
    /// Show the centre of each tile (around the teeth) enlarged N times.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub zoom: u32,
}

pub fn run(a: TeethArgs) -> anyhow::Result<()> {
    match a.command {
        TeethCommand::Build(b) => build(b),
        TeethCommand::Place(p) => place(p),
        TeethCommand::Sheet(s) => sheet_cmd(s),
    }
}

/// Median inter-eye distance of the first faces of a video or image.
fn reference_inter_eye(path: &Path, faces: DlibLandmarks) -> anyhow::Result<f32> {
    let mut src = video::open(path, FrameRate::new(25, 1))?;
    let mut tracker = FaceTracker::new(faces, TrackerConfig::default());
    let mut frame = RgbImage::new(1, 1);
    let mut eyes = Vec::new();
    let mut n = 0;
    while n < 250 && eyes.len() < 25 && src.read_frame(&mut frame)? {
        n += 1;
        if let Some(t) = tracker.next_frame(&frame) {
            eyes.push(t.face.landmarks.inter_eye_distance());
        }
    }
    if eyes.is_empty() {
        bail!("{}: no face in the first {n} frames", path.display());
    }
    eyes.sort_by(|a, b| a.total_cmp(b));
    Ok(eyes[eyes.len() / 2])
}

fn build(a: BuildArgs) -> anyhow::Result<()> {
    let mut inputs = vec![a.photo.clone()];
    inputs.extend(a.reference.clone());
    ensure_not_input(&a.out, &inputs)?;
    let mut faces = DlibLandmarks::new(a.model.as_deref())?;
    let eye = match &a.reference {
        Some(r) => Some(
            reference_inter_eye(r, DlibLandmarks::new(a.model.as_deref())?)
                .with_context(|| format!("reference {}", r.display()))?,
        ),
        None => None,
    };
    let (db, report) = build_from_photo(&a.photo, &mut faces, eye)
        .with_context(|| format!("teeth database from {}", a.photo.display()))?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    db.save(&a.out)?;
    if !a.quiet {
        let m = &db.meta;
        eprintln!(
            "{} images {}x{} px (openings {:.1}..{:.1} px, inter-eye {:.1} px; photo resampled x{:.2}); \
             upper teeth {} px, lower teeth {} px{}; upper edge at ({:.1}, {:.1}){}",
            db.len(),
            m.width,
            m.height,
            m.openings.first().copied().unwrap_or(0.0),
            m.openings.last().copied().unwrap_or(0.0),
            m.inter_eye,
            m.resample_factor,
            report.upper_area,
            report.lower_area,
            if m.has_lower {
                ""
            } else {
                " (none: the lower row is made from the upper one)"
            },
            m.upper_edge.x,
            m.upper_edge.y,
            m.lower_edge
                .map(|l| format!(", lower edge at ({:.1}, {:.1})", l.x, l.y))
                .unwrap_or_default()
        );
        eprintln!("wrote {}", a.out.display());
    }
    Ok(())
}

fn sheet_cmd(a: SheetArgs) -> anyhow::Result<()> {
    ensure_not_input(&a.out, &[&a.teeth])?;
    let db = TeethDb::open(&a.teeth)?;
    let img = sheet::contact_sheet(&db, a.every, a.zoom);
    write_png(&a.out, &img)?;
    eprintln!(
        "wrote {} ({}x{})",
        a.out.display(),
        img.width(),
        img.height()
    );
    Ok(())
}

#[derive(serde::Serialize)]
struct FrameRecord {
    frame: u64,
    placed: Option<innermouth::teeth::PlacedTeeth>,
    check: Option<EdgeCheck>,
}

fn place(a: PlaceArgs) -> anyhow::Result<()> {
    if let Some(o) = &a.out {
        ensure_not_input(o, &[&a.video, &a.teeth])?;
    }
    let db = TeethDb::open(&a.teeth)?;
    let faces = DlibLandmarks::new(a.model.as_deref())?;
    let limit = a.max_frames.unwrap_or(u64::MAX);

    // Pass 1: landmarks of every frame.
    let mut src = video::open(&a.video, FrameRate::new(25, 1))?;
    let info = src.info().clone();
    let total = info.frames.map(|f| f.min(limit));
    let mut tracker = FaceTracker::new(faces, TrackerConfig::default());
    let bar = FrameBar::new("landmarks", a.quiet);
    let mut frame = RgbImage::new(1, 1);
    let mut lms: Vec<Option<Landmarks>> = Vec::new();
    while (lms.len() as u64) < limit && src.read_frame(&mut frame)? {
        lms.push(tracker.next_frame(&frame).map(|t| t.face.landmarks));
        bar.update(Progress {
            done: lms.len() as u64,
            total,
        });
    }
    bar.finish();
    let openings: Vec<Option<f32>> = lms
        .iter()
        .map(|l| l.as_ref().map(normalized_opening))
        .collect();
    let reference = match a.reference_frame {
        Some(r) => {
            if lms.get(r).and_then(|l| l.as_ref()).is_none() {
                bail!(
                    "--reference-frame {r}: no face in that frame (the video has {} frames)",
                    lms.len()
                );
            }
            r
        }
        None => find_closed_frame(&openings, a.window.max(1))
            .with_context(|| format!("{}: no face in any frame", a.video.display()))?,
    };
    let ref_lm = lms[reference].expect("checked above");
    let mut anchors = SkullAnchors::from_closed_mouth(&ref_lm, db.geometry());
    if !a.single_reference && a.reference_frame.is_none() {
        let frames: Vec<Landmarks> = closed_frames(&openings, a.closed_within.max(0.0))
            .into_iter()
            .filter_map(|f| lms[f])
            .collect();
        if let Some(m) = SkullAnchors::from_closed_frames(&frames, db.geometry()) {
            anchors = m;
        }
        if !a.quiet {
            eprintln!("anchors: median of {} closed-mouth frames", frames.len());
        }
    }
    if !a.quiet {
        eprintln!(
            "reference (closed mouth) frame {reference}{}: inner-lip opening {:.1} px at the working scale",
            if a.reference_frame.is_some() { " (given)" } else { " (smallest opening)" },
            openings[reference].unwrap_or(0.0)
        );
    }

    // Pass 2: place, measure, render.
    let mut src = video::open(&a.video, FrameRate::new(25, 1))?;
    let mut sink = match &a.out {
        Some(o) => Some(video::create_sink(
            o,
            info.width,
            info.height,
            info.rate,
            Some(&info),
        )?),
        None => None,
    };
    let mut placer = TeethPlacer::with_anchors(db.clone(), anchors);
    let (mut up, mut lo) = (RgbaImage::new(1, 1), RgbaImage::new(1, 1));
    let mut records = Vec::new();
    let mut checks = Vec::new();
    let bar = FrameBar::new("teeth", a.quiet);
    let mut f = 0usize;
    while f < lms.len() && src.read_frame(&mut frame)? {
        let mut rec = FrameRecord {
            frame: f as u64,
            placed: None,
            check: None,
        };
        if let Some(lm) = &lms[f] {
            let check = measure_frame(f as u64, &frame, lm, &anchors, db.geometry());
            if check.measured_upper.is_some() || check.measured_lower.is_some() {
                checks.push(check);
            }
            rec.check = Some(check);
            let crop = placer.crop_for(lm);
            let placed = placer.place_into(lm, &crop, &mut up, &mut lo)?;
            rec.placed = Some(placed);
            if sink.is_some() {
                composite_into_frame(&mut frame, &crop, &lo);
                composite_into_frame(&mut frame, &crop, &up);
            }
        }
        if let Some(s) = sink.as_mut() {
            s.write_frame(&frame)?;
        }
        records.push(rec);
        f += 1;
        bar.update(Progress {
            done: f as u64,
            total,
        });
    }
    bar.finish();
    if let Some(s) = sink {
        s.finish()?;
        if !a.quiet {
            eprintln!(
                "wrote {}",
                a.out
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
            );
        }
    }
    let summary = summarize(&checks);
    let fmt = |v: Option<f32>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    println!(
        "{}: {} frames, reference frame {reference}; upper edge: {} frames with teeth, median error {} px \
         ({} frame px); lower edge: {} frames, median error {} px ({} frame px)",
        a.video.display(),
        lms.len(),
        summary.upper_frames,
        fmt(summary.upper_median),
        fmt(summary.upper_median_frame_px),
        summary.lower_frames,
        fmt(summary.lower_median),
        fmt(summary.lower_median_frame_px),
    );
    if let Some(j) = &a.json {
        let doc = serde_json::json!({
            "video": a.video.display().to_string(),
            "teeth": a.teeth.display().to_string(),
            "reference_frame": reference,
            "anchors": anchors,
            "summary": summary,
            "frames": records,
        });
        write_atomic(j, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    }
    Ok(())
}
