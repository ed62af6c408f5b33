//! Which faces of a video are processed: `--face largest|left|right|N|all`.
//!
//! The choice is resolved on the names [`MultiFaceTracker`] gives, so it
//! means the same person in every frame: `left` and `right` are the
//! leftmost and rightmost faces of the first frame that shows a face, not
//! whoever is on that side now, and two people who swap places keep
//! being processed as chosen. `largest`, the default, is what one-face
//! tracking always did: the largest face of the first frame, followed; when
//! it is gone, the largest face there is, followed from then on.
//!
//! [`MultiFaceTracker`]: super::multi::MultiFaceTracker

use super::multi::{FaceId, IdentifiedFace};
use crate::error::{Error, Result};

/// Which faces are processed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FaceChoice {
    /// The largest face at the start, followed (the default).
    #[default]
    Largest,
    /// The leftmost face of the first frame with a face.
    Left,
    /// The rightmost face of the first frame with a face.
    Right,
    /// The face of this name (0-based, left to right at the first frame
    /// each is seen).
    Id(FaceId),
    /// Every face.
    All,
}

impl FaceChoice {
    /// `largest`, `left`, `right`, `all`, or a face's number.
    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "largest" => FaceChoice::Largest,
            "left" => FaceChoice::Left,
            "right" => FaceChoice::Right,
            "all" => FaceChoice::All,
            n => FaceChoice::Id(FaceId(n.parse().map_err(|_| Error::Invalid {
                what: "face",
                value: n.to_string(),
                expected: "largest, left, right, all, or a face's number (0, 1, ...)".into(),
            })?)),
        })
    }

    /// Whether more than one face can be processed.
    #[must_use]
    pub fn is_all(self) -> bool {
        self == FaceChoice::All
    }
}

impl std::str::FromStr for FaceChoice {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        FaceChoice::parse(s)
    }
}

impl std::fmt::Display for FaceChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FaceChoice::Largest => f.write_str("largest"),
            FaceChoice::Left => f.write_str("left"),
            FaceChoice::Right => f.write_str("right"),
            FaceChoice::Id(id) => id.fmt(f),
            FaceChoice::All => f.write_str("all"),
        }
    }
}

/// A [`FaceChoice`] applied frame after frame (it remembers the face it
/// follows).
#[derive(Debug, Clone)]
pub struct FaceSelector {
    choice: FaceChoice,
    /// The face `largest` follows.
    followed: Option<FaceId>,
    /// The leftmost and rightmost names of the first frame with a face.
    first: Option<(FaceId, FaceId)>,
}

impl FaceSelector {
    /// A selector for `choice`.
    #[must_use]
    pub fn new(choice: FaceChoice) -> Self {
        FaceSelector {
            choice,
            followed: None,
            first: None,
        }
    }

    /// The choice.
    #[must_use]
    pub fn choice(&self) -> FaceChoice {
        self.choice
    }

    /// The faces of `faces` (one frame's, as the tracker gives them) that
    /// are processed, in their order.
    pub fn select<'a>(&mut self, faces: &'a [IdentifiedFace]) -> Vec<&'a IdentifiedFace> {
        if self.first.is_none() && !faces.is_empty() {
            let left = faces.iter().min_by_key(|f| f.tracked.face.face_box.left);
            let right = faces.iter().max_by_key(|f| f.tracked.face.face_box.right);
            if let (Some(l), Some(r)) = (left, right) {
                self.first = Some((l.id, r.id));
            }
        }
        let one = |id: Option<FaceId>| faces.iter().filter(|f| Some(f.id) == id).collect();
        match self.choice {
            FaceChoice::All => faces.iter().collect(),
            FaceChoice::Left => one(self.first.map(|f| f.0)),
            FaceChoice::Right => one(self.first.map(|f| f.1)),
            FaceChoice::Id(id) => one(Some(id)),
            FaceChoice::Largest => {
                if !faces.iter().any(|f| Some(f.id) == self.followed) {
                    self.followed = faces
                        .iter()
                        .max_by_key(|f| (f.tracked.face.face_box.area(), std::cmp::Reverse(f.id)))
                        .map(|f| f.id);
                }
                one(self.followed)
            }
        }
    }
}
