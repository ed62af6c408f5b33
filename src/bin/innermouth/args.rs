//! Argument groups that several commands share (clap), flattened into
//! their `*Args` in the `cmd_*` files, where every command's arguments are
//! validated into library configs; the library never sees clap.

use clap::Args;
use innermouth::pipeline::settings::Overrides;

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
    /// teeth and blend region, a little lag [default: on in the default
    /// preset, off in the paper's]
    #[arg(long, conflicts_with = "no_smooth")]
    pub smooth: bool,
    /// Follow every frame's landmarks as found, without smoothing.
    #[arg(long)]
    pub no_smooth: bool,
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
        o.no_smoothing = self.no_smooth;
        Ok(o)
    }
}
