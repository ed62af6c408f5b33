//! Command-line arguments (clap). Validated into library configs in the
//! `cmd_*` files; the library never sees clap.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use innermouth::pipeline::settings::Overrides;

/// Photorealistic inner mouth (teeth and a moving tongue) for speech animations.
#[derive(Debug, Parser)]
#[command(name = "innermouth", version, about)]
pub struct Cli {
    /// The `ffmpeg` binary to use (its `ffprobe` is taken from beside it
    /// when there; without one, files are probed with `ffmpeg -i`)
    /// [default: $INNERMOUTH_FFMPEG, else `ffmpeg` and `ffprobe` on the PATH]
    #[arg(long, global = true, value_name = "PATH")]
    pub ffmpeg: Option<PathBuf>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Find the face and its 68 landmarks in every frame of a video, an image
    /// or a folder of frames.
    Landmarks(LandmarksArgs),
    /// The filter: give a speech animation real teeth, a moving tongue and a
    /// re-synthesised mouth.
    Apply(crate::cmd_apply::ApplyArgs),
    /// Empty the inner mouth of a real talking video (dark flat colour), as a
    /// poor animation shows it.
    Empty(crate::cmd_empty::EmptyArgs),
    /// A mouth contact sheet of a video: every n-th frame zoomed on the
    /// mouth, side-by-side panels cut alike.
    Sheet(crate::cmd_sheet::SheetArgs),
    /// Make a (poor) speech animation from one photo and a timing file, with
    /// a dark, empty inner mouth: the kind of input the filter fixes.
    Animate(crate::cmd_animate::AnimateArgs),
    /// Plan the tongue from a timing file: groups, frames, database images.
    Plan(crate::cmd_plan::PlanArgs),
    /// Inspect, view and build image databases (.imdb).
    Db(crate::cmd_db::DbArgs),
    /// The teeth database from one photo, teeth placement, contact sheets.
    Teeth(crate::cmd_teeth::TeethArgs),
    /// The evaluation protocol: empty the inner mouth of real talking
    /// videos, re-generate it with each method, compare with the real frames.
    Eval(crate::cmd_eval::EvalArgs),
    /// Phones and words with their times, found in the speech of a video
    /// or audio file (forced alignment of --transcript, or phone
    /// recognition), as a Praat TextGrid or JSON.
    Timing(crate::cmd_timing::TimingArgs),
}

/// `innermouth landmarks`.
#[derive(Debug, Args)]
pub struct LandmarksArgs {
    /// A video (anything ffmpeg reads), a PNG/JPEG image, or a folder of frames.
    pub input: PathBuf,
    /// Write the landmarks as JSON here (schema: the library's
    /// `pipeline::landmarks` docs).
    #[arg(long, value_name = "FILE.json")]
    pub out: Option<PathBuf>,
    /// Draw the landmarks over the frames: a video (.mp4/.mkv/.mov), a
    /// folder of PNGs, or a .png for a single-image input.
    #[arg(long, value_name = "OUT.mp4|DIR")]
    pub overlay: Option<PathBuf>,
    /// The dlib 68-point model [default: $INNERMOUTH_LANDMARK_MODEL, else
    /// /usr/share/dlib/shape_predictor_68_face_landmarks.dat].
    #[arg(long, value_name = "FILE.dat")]
    pub model: Option<PathBuf>,
    /// Smooth landmarks over time (One-Euro filter; off by default).
    #[arg(long)]
    pub smooth: bool,
    /// Re-detect the face every N frames (0: only when tracking is lost).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub redetect_every: u32,
    /// Frame rate of image and folder inputs.
    #[arg(long, value_name = "FPS", default_value = "25")]
    pub fps: String,
    /// The faces listed: `largest` (at the start, followed), `left` or
    /// `right` (at the first frame with a face), a face's number N (its
    /// `face_id`), or `all` [default: largest; an image: all].
    #[arg(long, value_name = "largest|left|right|N|all")]
    pub face: Option<String>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `--face`: which faces are processed.
#[derive(Debug, Args)]
pub struct FaceArg {
    /// Which faces: `largest` (at the start, followed), `left` or `right`
    /// (at the first frame with a face), a face's number N (0-based, left
    /// to right where the faces are first seen), or `all`.
    #[arg(
        long = "face",
        value_name = "largest|left|right|N|all",
        default_value = "largest"
    )]
    pub face: String,
}

impl FaceArg {
    /// The choice.
    pub fn choice(&self) -> anyhow::Result<innermouth::face::FaceChoice> {
        Ok(innermouth::face::FaceChoice::parse(&self.face)?)
    }
}

/// The filter's settings that `apply` and `eval` share (`eval` gives them
/// to its filter methods).
#[derive(Debug, Args)]
pub struct FilterArgs {
    /// The lip-database patch search: propagation (no index, patches far
    /// from their exact best, output alike and twice as fast: the default's),
    /// indexed (within about 2 % of exact: the paper preset's), quick (the
    /// index, about 5 %), exact (seconds per frame) [default: the preset's]
    #[arg(long)]
    pub search: Option<String>,
    /// Smooth the landmarks over time (One-Euro filter): less jitter of
    /// teeth and blend region, a little lag.
    #[arg(long)]
    pub smooth: bool,
    /// Where the teeth's skull anchors come from: `closed` (the lip line of
    /// the clip's closed-mouth frames, the paper's) or `photo` (nose -> upper
    /// teeth and chin -> lower teeth as measured in the teeth photo: for a
    /// photo of the same face at the same head pose, such as the photo an
    /// animation was made from) [default: closed]
    #[arg(long, value_name = "closed|photo")]
    pub teeth_anchor: Option<String>,
    /// Darken the teeth in narrow openings (by (opening / photo opening)^0.5,
    /// at least 0.85): for a teeth photo much brighter than the footage.
    #[arg(long)]
    pub teeth_shading: bool,
    /// Render every frame alone: no temporal smoothing of the re-generated
    /// mouth (the default pulls each frame toward the previous output where
    /// they differ by a few levels, against patch flicker).
    #[arg(long)]
    pub no_deflicker: bool,
}

impl FilterArgs {
    /// What these flags change in a preset's settings.
    pub fn overrides(&self) -> anyhow::Result<Overrides> {
        let mut o = Overrides::default();
        o.search = self
            .search
            .as_deref()
            .map(innermouth::synthesis::SearchMode::from_name)
            .transpose()?;
        o.teeth_anchoring = self
            .teeth_anchor
            .as_deref()
            .map(innermouth::teeth::place::TeethAnchoring::from_name)
            .transpose()?;
        o.teeth_shading = self
            .teeth_shading
            .then(innermouth::pipeline::render::TeethShading::default);
        o.no_deflicker = self.no_deflicker;
        o.smoothing = self
            .smooth
            .then(innermouth::face::smooth::OneEuroParams::default);
        Ok(o)
    }
}
