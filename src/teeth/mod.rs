//! Teeth: the teeth database from one frontal photo (METHOD 4.1) and teeth
//! placed by the skull's constant distances (METHOD 4.2).
//!
//! * [`segment`]: mean-shift segmentation (joint spatial-range Epanechnikov
//!   kernel over position and CIELAB colour, [`lab`]) of the inside of the
//!   inner lips into teeth, gums/lips, tongue and dark cavity, and the
//!   centre points of the upper teeth's lower edge and the lower teeth's
//!   upper edge;
//! * [`db`]: [`TeethDb`], 51 images of the upper and lower teeth as
//!   separate soft-alpha RGBA layers at openings 0..50 px (sizes scale with
//!   the animation's face size), built by [`build_from_photo`];
//! * [`rows`]: the layers made whole rows (to the gum line, out to the
//!   mouth corners, a lower row from the upper one when the photo shows
//!   none), so that an opening wider than the photo's shows more teeth;
//! * [`store`]: [`TeethDb::save`] / [`TeethDb::open`], the only place that
//!   knows the file format;
//! * [`place`]: [`SkullAnchors`] (nose tip -> upper teeth, chin -> lower
//!   teeth, measured at a closed-mouth reference frame in the face-aligned
//!   crop frame) and [`TeethPlacer`], which picks the image by eq. (1) and
//!   writes one frame's two layers in its mouth crop, clipped by the inner
//!   lips;
//! * [`accuracy`]: predicted against segmented teeth edges on real footage;
//! * [`shade`]: shade inside the mouth is warm ([`shade::warm`]), for every
//!   stage that darkens teeth or tongue.
//!
//! # Use
//!
//! ```no_run
//! # fn main() -> innermouth::Result<()> {
//! use innermouth::face::DlibLandmarks;
//! use innermouth::raster::RgbaImage;
//! use innermouth::teeth::{build_from_photo, TeethDb, TeethPlacer};
//! let mut faces = DlibLandmarks::new(None)?;
//! let (db, report) = build_from_photo("smile.jpg".as_ref(), &mut faces, None)?;
//! for w in &report.warnings { eprintln!("warning: {w}"); }
//! db.save("teeth.imdb")?;
//! let db = TeethDb::open("teeth.imdb")?;
//! # let (reference, frame): (innermouth::face::Landmarks, innermouth::face::Landmarks) = todo!();
//! let mut placer = TeethPlacer::new(db, &reference); // closed-mouth frame
//! let (mut upper, mut lower) = (RgbaImage::new(1, 1), RgbaImage::new(1, 1));
//! let crop = placer.crop_for(&frame);
//! let placed = placer.place_into(&frame, &crop, &mut upper, &mut lower)?;
//! println!("image {} for an opening of {:.1} px", placed.index, placed.opening);
//! # Ok(()) }
//! ```

pub mod accuracy;
pub mod db;
pub mod lab;
pub mod place;
pub mod rows;
pub mod segment;
pub mod shade;
pub mod sheet;
pub mod store;

use std::path::Path;

pub use db::{BuildReport, TeethDb, TeethDbConfig, TeethDbMeta, TeethImage, TEETH_DB_LEN};
pub use place::{PlacedTeeth, SkullAnchors, TeethEdges, TeethPlacer};
pub use segment::{MouthClass, MouthSegmentation, SegmentParams};

use crate::error::{Error, Result};
use crate::face::{DlibLandmarks, Face};
use crate::raster::read_rgb;

/// A second face at least this fraction of the largest one's box area makes
/// the choice ambiguous: an error instead of a silent pick.
pub const AMBIGUOUS_FACE_RATIO: f64 = 0.6;

/// Chooses the face of a teeth photo among `faces` (largest first): the
/// only one, or the largest when every other is clearly smaller (a warning
/// says so).
///
/// # Errors
/// [`Error::NoFace`] without faces; [`Error::TeethPhoto`] when a second
/// face is nearly as large as the first.
pub fn choose_face(path: &Path, faces: &[Face], warnings: &mut Vec<String>) -> Result<Face> {
    let Some(first) = faces.first() else {
        return Err(Error::NoFace {
            path: path.to_path_buf(),
        });
    };
    if let Some(second) = faces.get(1) {
        let ratio = second.face_box.area() as f64 / first.face_box.area().max(1) as f64;
        if ratio >= AMBIGUOUS_FACE_RATIO {
            return Err(Error::TeethPhoto {
                path: path.to_path_buf(),
                what: format!(
                    "{} faces of similar size (boxes {:?} and {:?}, area ratio {ratio:.2}, \
                     unambiguous below {AMBIGUOUS_FACE_RATIO}): crop the photo to one face",
                    faces.len(),
                    first.face_box.ltrb(),
                    second.face_box.ltrb()
                ),
            });
        }
        warnings.push(format!(
            "{} faces found; using the largest (box {:?}), the next is {:.0} % of its area",
            faces.len(),
            first.face_box.ltrb(),
            ratio * 100.0
        ));
    }
    Ok(*first)
}

/// Builds the teeth database of the photo at `path`, at the scale of an
/// animation whose inter-eye distance is `reference_inter_eye` px
/// (`None`: the working scale, [`crate::face::mouth::WORKING_INTER_EYE`]).
///
/// # Errors
/// Reading the photo; no face, ambiguous faces, closed lips, no visible
/// teeth ([`Error::NoFace`], [`Error::TeethPhoto`]).
pub fn build_from_photo(
    path: &Path,
    faces: &mut DlibLandmarks,
    reference_inter_eye: Option<f32>,
) -> Result<(TeethDb, BuildReport)> {
    let photo = read_rgb(path)?;
    let found = faces.faces(&photo);
    let mut warnings = Vec::new();
    let face = choose_face(path, &found, &mut warnings)?;
    let config = match reference_inter_eye {
        Some(e) if e.is_finite() && e > 1.0 => TeethDbConfig::for_inter_eye(e),
        Some(e) => {
            return Err(Error::Invalid {
                what: "reference inter-eye distance",
                value: e.to_string(),
                expected: "a distance > 1 px".into(),
            })
        }
        None => TeethDbConfig::default(),
    };
    let name = path.display().to_string();
    let (db, mut report) = TeethDb::build(&photo, &face.landmarks, &config, &name)?;
    report.faces_found = found.len();
    warnings.append(&mut report.warnings);
    report.warnings = warnings;
    Ok((db, report))
}
