//! The 68-point landmark predictor: dlib's ensemble of regression trees,
//! re-laid out for speed.
//!
//! The model is dlib's own `shape_predictor_68_face_landmarks.dat`, read with
//! the `dlib-rs-image` port of dlib's deserialiser. Its trees are then copied
//! into flat arrays (splits as `(u16, u16, f32)`, leaves as one contiguous
//! `f32` block per cascade) so that a fit touches memory linearly and reads
//! the frame's RGB pixels directly, with no image conversion. The arithmetic
//! is dlib's, in dlib's order: the similarity transform between the mean and
//! the current shape (Umeyama, in `f64`, through dlib-rs's port), the
//! feature pixels rounded to the nearest pixel, intensity `(r + g + b) / 3`
//! with integer division, leaf vectors added tree by tree. The golden test
//! against dlib C++'s points (`tests/landmarks_oracle.rs`) holds it to that.

use std::path::{Path, PathBuf};

use dlib_rs_core::geometry::{find_affine_transform, find_similarity_transform, Dpoint};
use dlib_rs_image::image_processing::shape_predictor::ShapePredictor;

use super::{FaceBox, Landmarks, LANDMARK_COUNT};
use crate::error::{Error, Result};
use crate::raster::{Point, RgbImage};

/// Where Debian's `libdlib-data` installs the standard 68-point model.
pub const DEFAULT_MODEL_PATH: &str = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";

/// The environment variable that overrides [`DEFAULT_MODEL_PATH`].
pub const MODEL_ENV: &str = "INNERMOUTH_LANDMARK_MODEL";

/// The model path to use: `explicit` if given, else `$INNERMOUTH_LANDMARK_MODEL`,
/// else [`DEFAULT_MODEL_PATH`].
#[must_use]
pub fn resolve_model_path(explicit: Option<&Path>) -> PathBuf {
    if let Some(p) = explicit {
        return p.to_path_buf();
    }
    match std::env::var_os(MODEL_ENV) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => PathBuf::from(DEFAULT_MODEL_PATH),
    }
}

#[derive(Debug, Clone)]
struct Cascade {
    /// Per feature pixel: the mean-shape point it is anchored to.
    anchor: Vec<u16>,
    /// Per feature pixel: its offset from that anchor, in mean-shape space.
    delta: Vec<[f32; 2]>,
    /// `trees * splits_per_tree` split nodes, breadth first per tree.
    splits: Vec<(u16, u16, f32)>,
    /// `trees * leaves_per_tree * 2 * LANDMARK_COUNT` leaf displacements.
    leaves: Vec<f32>,
    trees: usize,
}

/// The 68-point shape model (dlib's regression-tree cascade), ready to fit.
#[derive(Debug, Clone)]
pub struct ShapeModel {
    mean: [f32; 2 * LANDMARK_COUNT],
    cascades: Vec<Cascade>,
    splits_per_tree: usize,
    path: PathBuf,
}

impl ShapeModel {
    /// Loads a dlib `shape_predictor` file with 68 parts.
    ///
    /// A missing, truncated or foreign file is an [`Error::LandmarkModel`]
    /// that says how to install the standard one.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bad = |what: String| Error::LandmarkModel {
            path: path.to_path_buf(),
            what,
        };
        if !path.exists() {
            return Err(bad("file not found".into()));
        }
        let sp = ShapePredictor::load_from_file(path)
            .map_err(|e| bad(format!("not a readable dlib shape predictor ({e})")))?;
        Self::from_dlib(sp, path).map_err(bad)
    }

    /// Loads the model from [`resolve_model_path`]`(explicit)`.
    pub fn load_default(explicit: Option<&Path>) -> Result<Self> {
        Self::load(resolve_model_path(explicit))
    }

    fn from_dlib(sp: ShapePredictor, path: &Path) -> std::result::Result<Self, String> {
        if sp.num_parts() != LANDMARK_COUNT {
            return Err(format!(
                "model has {} parts (expected {LANDMARK_COUNT})",
                sp.num_parts()
            ));
        }
        let mut mean = [0f32; 2 * LANDMARK_COUNT];
        for (m, v) in mean.iter_mut().zip(sp.initial_shape.iter()) {
            *m = *v;
        }
        let splits_per_tree = sp
            .forests
            .first()
            .and_then(|f| f.first())
            .map(|t| t.splits.len())
            .ok_or("model has no trees")?;
        let mut cascades = Vec::with_capacity(sp.forests.len());
        for (level, forest) in sp.forests.iter().enumerate() {
            let pool = sp.deltas.get(level).ok_or("missing feature pool")?;
            let anchors = sp.anchor_idx.get(level).ok_or("missing anchors")?;
            if anchors.len() != pool.len() || pool.len() > usize::from(u16::MAX) {
                return Err("inconsistent feature pool".into());
            }
            let anchor = anchors
                .iter()
                .map(|&a| {
                    if (a as usize) < LANDMARK_COUNT {
                        Ok(a as u16)
                    } else {
                        Err("anchor index out of range".to_string())
                    }
                })
                .collect::<std::result::Result<Vec<_>, _>>()?;
            let mut splits = Vec::with_capacity(forest.len() * splits_per_tree);
            let mut leaves = Vec::with_capacity(forest.len() * (splits_per_tree + 1) * 136);
            for tree in forest {
                if tree.splits.len() != splits_per_tree
                    || tree.leaf_values.len() != splits_per_tree + 1
                {
                    return Err("trees of unequal depth".into());
                }
                for s in &tree.splits {
                    if s.idx1 as usize >= pool.len() || s.idx2 as usize >= pool.len() {
                        return Err("split refers outside the feature pool".into());
                    }
                    splits.push((s.idx1 as u16, s.idx2 as u16, s.thresh));
                }
                for leaf in &tree.leaf_values {
                    if leaf.size() != 2 * LANDMARK_COUNT {
                        return Err("leaf of wrong size".into());
                    }
                    leaves.extend(leaf.iter().copied());
                }
            }
            cascades.push(Cascade {
                anchor,
                delta: pool.clone(),
                splits,
                leaves,
                trees: forest.len(),
            });
        }
        Ok(ShapeModel {
            mean,
            cascades,
            splits_per_tree,
            path: path.to_path_buf(),
        })
    }

    /// The file the model was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The mean shape in the unit box (point `i` is `(mean[2i], mean[2i+1])`).
    #[must_use]
    pub fn mean_shape(&self) -> Landmarks {
        let mut pts = [Point::default(); LANDMARK_COUNT];
        for (i, p) in pts.iter_mut().enumerate() {
            *p = Point::new(self.mean[2 * i], self.mean[2 * i + 1]);
        }
        Landmarks(pts)
    }

    /// Fits the 68 landmarks in `face` (dlib's box convention: inclusive
    /// right/bottom). Points are rounded to whole pixels, as dlib does.
    #[must_use]
    pub fn fit(&self, img: &RgbImage, face: &FaceBox) -> Landmarks {
        let mut scratch = FitScratch::default();
        self.fit_with(img, face, &mut scratch)
    }

    /// [`fit`](Self::fit) reusing caller-owned scratch buffers (no
    /// allocation per call once warmed up).
    pub fn fit_with(&self, img: &RgbImage, face: &FaceBox, s: &mut FitScratch) -> Landmarks {
        let mut shape = self.mean;
        let to_img = unnormalizing(face);
        let (w, h) = (img.width() as i64, img.height() as i64);
        let raw = img.as_raw();
        let mean_pts: Vec<Dpoint> = (0..LANDMARK_COUNT)
            .map(|i| Dpoint::new(self.mean[2 * i] as f64, self.mean[2 * i + 1] as f64))
            .collect();
        let leaf_len = 2 * LANDMARK_COUNT;
        let leaves_per_tree = self.splits_per_tree + 1;
        for c in &self.cascades {
            // The similarity transform from the mean to the current shape
            // (dlib: find_tform_between_shapes, linear part cast to float).
            s.current.clear();
            s.current.extend(
                (0..LANDMARK_COUNT)
                    .map(|i| Dpoint::new(shape[2 * i] as f64, shape[2 * i + 1] as f64)),
            );
            let m = *find_similarity_transform(&mean_pts, &s.current).get_m();
            let t = [
                [m[0][0] as f32, m[0][1] as f32],
                [m[1][0] as f32, m[1][1] as f32],
            ];
            s.features.clear();
            for (d, &a) in c.delta.iter().zip(&c.anchor) {
                let a = a as usize;
                let fx = t[0][0] * d[0] + t[0][1] * d[1] + shape[2 * a];
                let fy = t[1][0] * d[0] + t[1][1] * d[1] + shape[2 * a + 1];
                let (px, py) = to_img.apply_round(fx as f64, fy as f64);
                let v = if px >= 0 && py >= 0 && px < w && py < h {
                    let o = ((py * w + px) * 3) as usize;
                    ((raw[o] as u32 + raw[o + 1] as u32 + raw[o + 2] as u32) / 3) as f32
                } else {
                    0.0
                };
                s.features.push(v);
            }
            let f = &s.features;
            for tree in 0..c.trees {
                let splits = &c.splits[tree * self.splits_per_tree..][..self.splits_per_tree];
                let mut i = 0usize;
                while i < splits.len() {
                    let (a, b, th) = splits[i];
                    i = if f[a as usize] - f[b as usize] > th {
                        2 * i + 1
                    } else {
                        2 * i + 2
                    };
                }
                let leaf = i - splits.len();
                let off = (tree * leaves_per_tree + leaf) * leaf_len;
                let vals = &c.leaves[off..off + leaf_len];
                for (dst, src) in shape.iter_mut().zip(vals) {
                    *dst += *src;
                }
            }
        }
        let mut pts = [Point::default(); LANDMARK_COUNT];
        for (i, p) in pts.iter_mut().enumerate() {
            let (x, y) = to_img.apply_round(shape[2 * i] as f64, shape[2 * i + 1] as f64);
            *p = Point::new(x as f32, y as f32);
        }
        Landmarks(pts)
    }
}

/// Reusable buffers for [`ShapeModel::fit_with`].
#[derive(Debug, Default)]
pub struct FitScratch {
    features: Vec<f32>,
    current: Vec<Dpoint>,
}

/// dlib's `unnormalizing_tform(rect)`: unit box -> image, through
/// `find_affine_transform` on the box corners exactly as dlib computes it.
struct Affine {
    m: [[f64; 2]; 2],
    b: [f64; 2],
}

impl Affine {
    fn apply_round(&self, x: f64, y: f64) -> (i64, i64) {
        let px = self.m[0][0] * x + self.m[0][1] * y + self.b[0];
        let py = self.m[1][0] * x + self.m[1][1] * y + self.b[1];
        ((px + 0.5).floor() as i64, (py + 0.5).floor() as i64)
    }
}

fn unnormalizing(face: &FaceBox) -> Affine {
    let (l, t, r, b) = (
        face.left as f32 as f64,
        face.top as f32 as f64,
        face.right as f32 as f64,
        face.bottom as f32 as f64,
    );
    let from = [
        Dpoint::new(0.0, 0.0),
        Dpoint::new(1.0, 0.0),
        Dpoint::new(1.0, 1.0),
    ];
    let to = [Dpoint::new(l, t), Dpoint::new(r, t), Dpoint::new(r, b)];
    let a = find_affine_transform(&from, &to);
    let m = a.get_m();
    let bb = a.get_b();
    Affine {
        m: *m,
        b: [bb.x(), bb.y()],
    }
}
