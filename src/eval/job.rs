//! What an evaluation runs: the clips, the methods compared and the
//! settings ([`EvalJob`]), given to [`protocol::run`](super::protocol::run).

use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::face::FaceChoice;
use crate::pipeline::settings::{Overrides, Preset};
use crate::pipeline::CancelFlag;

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
    /// emptied and compared region, [`emptied_region`](crate::eval::protocol::emptied_region), 255 inside) and one `_METHOD.png` per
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
