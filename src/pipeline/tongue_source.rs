//! Where the tongue layer of a frame comes from: a tongue database on disk
//! (captured, or written by `innermouth db tongue builtin`), or the built-in
//! procedural tongue rendered on demand.
//!
//! Rendering on demand is the default when no database is given: the full
//! built-in database is 149 groups x 60 RGBA frames (1.7 GB), but a clip
//! needs only the frames its plan names, and one render costs a few
//! milliseconds.

use std::collections::HashMap;

use crate::db::{Database, LayerKind};
use crate::error::{Error, Result};
use crate::phonetics::{Catalogue, GroupKey};
use crate::raster::RgbaImage;
use crate::tongue::procedural::{self, Group, Placement, Pose, TongueStyle, FRAMES_PER_GROUP};

/// A source of tongue layers, keyed by group name and image index.
#[derive(Debug)]
pub enum TongueSource {
    /// The procedural tongue, rendered per frame.
    Builtin {
        /// Its look.
        style: TongueStyle,
        /// Poses per group, computed on first use.
        poses: HashMap<String, Vec<Pose>>,
    },
    /// A tongue database: per group, its images in order.
    Database {
        /// The open database.
        db: Database,
        /// Group name -> entry indices in sequence order.
        groups: HashMap<String, Vec<usize>>,
        /// Brightness factor and hue turn (degrees) applied to its images.
        look: (f32, f32),
    },
}

impl TongueSource {
    /// The built-in tongue with `style`.
    pub fn builtin(style: TongueStyle) -> Result<Self> {
        style.validate()?;
        Ok(TongueSource::Builtin {
            style,
            poses: HashMap::new(),
        })
    }

    /// A tongue database; every RGBA tongue entry with a group name counts.
    pub fn database(db: Database) -> Result<Self> {
        let mut groups: HashMap<String, Vec<(u32, usize)>> = HashMap::new();
        for (i, e) in db.entries().iter().enumerate() {
            if e.kind == LayerKind::TongueRgba {
                if let Some(g) = &e.group {
                    groups
                        .entry(g.clone())
                        .or_default()
                        .push((e.group_index.unwrap_or(i as u32), i));
                }
            }
        }
        if groups.is_empty() {
            return Err(Error::DbFormat {
                path: db.path().to_path_buf(),
                what: "holds no tongue layers with a syllable group".into(),
            });
        }
        let groups = groups
            .into_iter()
            .map(|(k, mut v)| {
                v.sort_unstable();
                (k, v.into_iter().map(|(_, i)| i).collect())
            })
            .collect();
        Ok(TongueSource::Database {
            db,
            groups,
            look: (1.0, 0.0),
        })
    }

    /// This source with its images' brightness scaled by `brightness` and
    /// hue turned by `hue_degrees` (METHOD 5). The built-in tongue takes
    /// them into its style; a database's images are adjusted as read.
    #[must_use]
    pub fn with_look(mut self, brightness: f32, hue_degrees: f32) -> Self {
        match &mut self {
            TongueSource::Builtin { style, .. } => {
                style.brightness *= brightness;
                *style = style.clone().with_hue_shift(hue_degrees);
            }
            TongueSource::Database { look, .. } => *look = (brightness, hue_degrees),
        }
        self
    }

    /// The groups this source holds, with their image counts, as a
    /// catalogue for planning.
    #[must_use]
    pub fn catalogue(&self) -> Catalogue {
        match self {
            TongueSource::Builtin { .. } => Catalogue::full(FRAMES_PER_GROUP as u32),
            TongueSource::Database { groups, .. } => Catalogue::new(
                groups
                    .iter()
                    .filter_map(|(name, v)| Some((GroupKey::parse(name).ok()?, v.len() as u32))),
            ),
        }
    }

    /// The mean colour (sRGB) of this source's tongue facing the camera
    /// in full light: the built-in's /e/ pose, or the mean over a
    /// database's images. The renderer relights the tongue from it to the
    /// footage's lips ([`super::render::MouthLayers::tongue_reference`]).
    /// It is taken at brightness 1 (the hue turn applied), so that a
    /// brightness chosen with [`Self::with_look`] still brightens or
    /// darkens the relit tongue.
    ///
    /// # Errors
    /// A database entry that cannot be read.
    pub fn reference_colour(&mut self) -> Result<[f32; 3]> {
        let mut sum = [0f64; 3];
        let mut weight = 0f64;
        let mut add = |img: &RgbaImage| {
            for p in img.pixels() {
                let a = f64::from(p.0[3]);
                for (s, v) in sum.iter_mut().zip(&p.0[..3]) {
                    *s += a * f64::from(*v);
                }
                weight += a;
            }
        };
        match self {
            TongueSource::Builtin { style, .. } => {
                let mut pose = Pose::VOWEL_E;
                pose.depth_shade = 0.0;
                pose.recede = 0.0;
                let unit = TongueStyle {
                    brightness: 1.0,
                    ..style.clone()
                };
                add(&procedural::render(&pose, &unit));
            }
            TongueSource::Database { db, groups, look } => {
                // Every group's middle image, up to 32 of them.
                let mut names: Vec<&String> = groups.keys().collect();
                names.sort();
                let step = names.len().div_ceil(32).max(1);
                for name in names.into_iter().step_by(step) {
                    let seq = &groups[name];
                    let mut img = db.to_rgba(seq[seq.len() / 2])?;
                    procedural::adjust_layer(&mut img, 1.0, look.1);
                    add(&img);
                }
            }
        }
        Ok(if weight > 0.0 {
            sum.map(|s| (s / weight) as f32)
        } else {
            [0.0; 3]
        })
    }

    /// Writes the tongue layer of `group` image `image` into `out`
    /// (241x201 crop coordinates). Returns false when the source lacks it.
    pub fn layer_into(&mut self, group: &str, image: u32, out: &mut RgbaImage) -> Result<bool> {
        self.placed_layer_into(group, image, None, out)
    }

    /// As [`Self::layer_into`], the built-in tongue placed by `placement`
    /// (the frame's teeth; None: the canonical mouth). A database's images
    /// were captured in place and are used as they are.
    pub fn placed_layer_into(
        &mut self,
        group: &str,
        image: u32,
        placement: Option<&Placement>,
        out: &mut RgbaImage,
    ) -> Result<bool> {
        match self {
            TongueSource::Builtin { style, poses } => {
                if !poses.contains_key(group) {
                    let Some(g) = Group::parse(group) else {
                        return Ok(false);
                    };
                    poses.insert(group.to_string(), g.poses());
                }
                let seq = &poses[group];
                let Some(pose) = seq.get(image as usize).or(seq.last()) else {
                    return Ok(false);
                };
                procedural::render_placed_into(
                    pose,
                    style,
                    placement.unwrap_or(&Placement::CANONICAL),
                    out,
                );
                Ok(true)
            }
            TongueSource::Database { db, groups, look } => {
                let Some(seq) = groups.get(group) else {
                    return Ok(false);
                };
                let Some(&i) = seq.get(image as usize).or(seq.last()) else {
                    return Ok(false);
                };
                *out = db.to_rgba(i)?;
                procedural::adjust_layer(out, look.0, look.1);
                Ok(true)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_colour_ignores_the_chosen_brightness() {
        let mut plain = TongueSource::builtin(TongueStyle::default()).unwrap();
        let mut bright = TongueSource::builtin(TongueStyle::default())
            .unwrap()
            .with_look(1.5, 0.0);
        let (a, b) = (
            plain.reference_colour().unwrap(),
            bright.reference_colour().unwrap(),
        );
        assert_eq!(a, b);
        // The layer itself is brighter, so the relit tongue is too.
        let mut la = RgbaImage::new(241, 201);
        let mut lb = RgbaImage::new(241, 201);
        assert!(plain.layer_into("D,A(e),D", 30, &mut la).unwrap());
        assert!(bright.layer_into("D,A(e),D", 30, &mut lb).unwrap());
        let sum = |l: &RgbaImage| l.pixels().map(|p| u64::from(p.0[0])).sum::<u64>();
        assert!(sum(&lb) > sum(&la) * 6 / 5);
    }
}
