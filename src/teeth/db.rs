//! The teeth database: 51 images of the photo's upper and lower teeth at
//! openings 0..50 px (METHOD 4.1), built from one frontal photo.
//!
//! Building goes: landmarks of the photo -> the face-aligned mouth crop at
//! the animation's scale ([`MouthCrop`]: eye-line roll removed, inter-eye
//! distance made the reference's, mouth corners centred, so the teeth centre
//! computed from the two lip corners is the crop centre) -> mean-shift
//! segmentation ([`super::segment`]) -> two RGBA layers with soft alpha ->
//! one image pair per opening. In image `i` the upper layer stays where the
//! photo has it and the lower layer is moved so that the gap between the
//! upper teeth's lower edge and the lower teeth's upper edge is
//! `openings[i]`. Keeping the layers apart lets placement move the upper
//! teeth with the skull and the lower teeth with the jaw.
//!
//! The layers are whole rows ([`super::rows`]): up to the gum line, out to
//! the mouth corners, and a lower row made from the photo's upper row when
//! the photo shows none ([`TeethDbMeta::has_lower`] false: the photo's
//! own lower teeth were not seen; the build report says so).

use image::{Luma, Rgba};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::face::mouth::WORKING_INTER_EYE;
use crate::face::{idx, Landmarks, MouthCrop, MouthGeometry};
use crate::raster::warp::{warp_cubic_rect_into, Similarity};
use crate::raster::{mask, GrayImage, Point, RgbImage, RgbaImage};

use super::rows;
use super::segment::{segment_mouth, MouthSegmentation, SegmentParams};

/// Redness (`(r - (g + b) / 2) / luminance`) from which a row's median
/// colour is lip, not enamel: enamel lies about 0 (shaded or warm-lit teeth up to about
/// 0.27 on the 11 photos and stand-in frames looked at), lips and gums at
/// 0.3 and more.
pub const LIP_REDNESS: f32 = 0.3;

/// How much redder than the photo's upper teeth its lower teeth must be
/// (in the redness of [`LIP_REDNESS`]),
/// besides lip-red, to be taken for lip.
///
/// On a photo whose teeth meet behind nearly closed lips
/// (vr_face2_man_map's frame 71, at that clip's scale) the segmentation
/// took the lower lip inside the landmarks' inner lip for lower teeth
/// (median redness 0.40 against the upper teeth's 0.22), and every frame
/// then showed a band of lip between the rows. Real lower rows of the
/// other photos measured 0.05-0.27; one frame whose upper row was as red
/// as lips (vr_face5, 0.59) had a lower row at 0.36, not redder than it.
pub const LOWER_TEETH_REDNESS: f32 = 0.1;

/// `Some((lower, upper))`, the medians of the redness of the lower and the
/// upper teeth pixels, when the lower ones are lip-red ([`LIP_REDNESS`])
/// and redder than the upper ones by more than [`LOWER_TEETH_REDNESS`];
/// None when they look like teeth or either row is missing.
fn lip_red_lower_teeth(img: &RgbImage, seg: &MouthSegmentation) -> Option<(f32, f32)> {
    seg.lower_edge?;
    let redness = |m: &GrayImage| -> Option<f32> {
        super::segment::median(
            img.pixels()
                .zip(m.pixels())
                .filter(|(_, a)| a.0[0] >= 128)
                .map(|(p, _)| rows::redness([p.0[0], p.0[1], p.0[2], 255]))
                .collect(),
        )
    };
    let (lower, upper) = (redness(&seg.lower)?, redness(&seg.upper)?);
    (lower >= LIP_REDNESS && lower > upper + LOWER_TEETH_REDNESS).then_some((lower, upper))
}

/// Number of database images N (METHOD 4.1: openings 0..50 px in 1 px steps).
pub const TEETH_DB_LEN: usize = 51;
/// Largest opening at the working scale, px (METHOD 4.1).
pub const MAX_OPENING: f32 = 50.0;
/// A mouth whose inner-lip opening at the working scale is below this (px)
/// counts as closed: no teeth can be cut from it.
pub const CLOSED_OPENING: f32 = 2.0;
/// Reference-to-photo scale factors beyond `1 / x .. x` draw a warning.
pub const SCALE_WARNING_FACTOR: f32 = 3.0;

/// Build parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeethDbConfig {
    /// The crop: size and inter-eye distance (the animation's scale).
    /// Default: [`MouthGeometry::default`] (241x201 px, the working inter-eye distance).
    pub geometry: MouthGeometry,
    /// Number of images. Default: [`TEETH_DB_LEN`].
    pub images: usize,
    /// Largest opening in px of the crop. Default: [`MAX_OPENING`] scaled
    /// by `geometry.inter_eye / WORKING_INTER_EYE`.
    pub max_opening: f32,
}

impl Default for TeethDbConfig {
    fn default() -> Self {
        TeethDbConfig::for_inter_eye(WORKING_INTER_EYE)
    }
}

impl TeethDbConfig {
    /// The paper's parameters for an animation whose inter-eye distance is
    /// `inter_eye` px: crop size and opening range scale with it.
    #[must_use]
    pub fn for_inter_eye(inter_eye: f32) -> Self {
        let s = inter_eye / WORKING_INTER_EYE;
        let odd = |v: f32| {
            let n = v.round().max(9.0) as u32;
            n | 1
        };
        TeethDbConfig {
            geometry: MouthGeometry {
                width: odd(crate::face::mouth::CROP_WIDTH as f32 * s),
                height: odd(crate::face::mouth::CROP_HEIGHT as f32 * s),
                inter_eye,
            },
            images: TEETH_DB_LEN,
            max_opening: MAX_OPENING * s,
        }
    }

    /// Scale relative to the working scale.
    #[must_use]
    pub fn scale(&self) -> f32 {
        self.geometry.inter_eye / WORKING_INTER_EYE
    }

    /// Opening of image `i`, px.
    #[must_use]
    pub fn opening(&self, i: usize) -> f32 {
        if self.images <= 1 {
            0.0
        } else {
            self.max_opening * i as f32 / (self.images - 1) as f32
        }
    }
}

/// What is known about a database besides its pixels (stored as JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeethDbMeta {
    /// Crop width, px.
    pub width: u32,
    /// Crop height, px.
    pub height: u32,
    /// Inter-eye distance in the crop, px.
    pub inter_eye: f32,
    /// The opening of each image, px (`d_D,i` of eq. 1).
    pub openings: Vec<f32>,
    /// Whether the photo shows lower teeth.
    pub has_lower: bool,
    /// The upper teeth's lower-edge centre in the crop, as in the photo.
    pub upper_edge: Point,
    /// The lower teeth's upper-edge centre in the crop, as in the photo
    /// (`None` without lower teeth).
    pub lower_edge: Option<Point>,
    /// The photo's inter-eye distance, px.
    pub photo_inter_eye: f32,
    /// Photo -> crop scale factor.
    pub resample_factor: f32,
    /// The photo's inner-lip opening, px at the working scale (0: unknown,
    /// a database written before it was recorded).
    #[serde(default)]
    pub photo_opening: f32,
    /// The photo's nose tip and chin landmarks in the
    /// crop: with the two edges they give the photo's own skull anchors
    /// ([`crate::teeth::place::SkullAnchors::with_photo`]). `None` for a database
    /// written before they were recorded.
    #[serde(default)]
    pub photo_nose_chin: Option<(Point, Point)>,
    /// The photo's inner lower lip (landmark 66) in the crop: where a photo
    /// without lower teeth shows that the person's lower teeth lie behind
    /// the lower lip at the photo's opening
    /// ([`crate::teeth::place::SkullAnchors::with_lower_hidden_as_in`]).
    /// `None` for a database written before it was recorded.
    #[serde(default)]
    pub photo_lower_lip: Option<Point>,
    /// The photo's skin colour around the mouth (RGB,
    /// [`crate::face::mouth::skin_around_mouth`]): the teeth are lit by the
    /// footage's skin against it. `None` for a database written before it
    /// was recorded (the teeth keep the photo's light).
    #[serde(default)]
    pub photo_skin: Option<[f32; 3]>,
    /// The whites of the photo's eyes (RGB,
    /// [`crate::face::mouth::sclera_colour`]): the colour cast of the
    /// footage's light against the photo's. `None` when not measured.
    #[serde(default)]
    pub photo_sclera: Option<[f32; 3]>,
    /// The photo's lip thickness (working scale): the opening of a frame
    /// may not leave the person thinner lips (the filter's lip floor). `None`
    /// for a database written before it was recorded.
    #[serde(default)]
    pub photo_lips: Option<crate::face::LipThickness>,
    /// Where the database came from (the photo's file name).
    pub source: String,
}

/// One database image: the two layers at one opening.
#[derive(Debug, Clone, PartialEq)]
pub struct TeethImage {
    /// Teeth opening distance, px.
    pub opening: f32,
    /// Upper teeth's lower-edge centre in this image.
    pub upper_edge: Point,
    /// Lower teeth's upper-edge centre in this image (for a database
    /// without lower teeth: where they would be).
    pub lower_edge: Point,
    /// Upper teeth, straight alpha.
    pub upper: RgbaImage,
    /// Lower teeth, straight alpha (fully transparent without lower teeth).
    pub lower: RgbaImage,
}

/// The teeth database of one photo.
#[derive(Debug, Clone, PartialEq)]
pub struct TeethDb {
    /// Metadata.
    pub meta: TeethDbMeta,
    /// The [`TeethDbMeta::openings`] images.
    pub images: Vec<TeethImage>,
    /// The photo's mouth crop the layers were cut from.
    pub source_crop: RgbImage,
    /// The segmentation of `source_crop` ([`super::segment::MouthClass`] codes).
    pub classes: GrayImage,
}

/// What building decided besides the database itself.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BuildReport {
    /// Faces found in the photo.
    pub faces_found: usize,
    /// Things the caller should show the user (the face chosen among
    /// several, a wild scale factor, missing lower teeth).
    pub warnings: Vec<String>,
    /// Upper-teeth pixels in the crop.
    pub upper_area: usize,
    /// Lower-teeth pixels in the crop.
    pub lower_area: usize,
}

/// Soft alpha layer of `teeth` (0/255) clipped by `clip` (soft coverage):
/// a 3x3 box blur gives a one-pixel ramp at the border, and ramp pixels
/// outside the teeth take the mean colour of their teeth neighbours so
/// that no lip or cavity colour bleeds in.
#[must_use]
pub fn soft_layer(img: &RgbImage, teeth: &GrayImage, clip: &GrayImage) -> RgbaImage {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let mut out = RgbaImage::new(img.width(), img.height());
    let on = |x: i64, y: i64| {
        x >= 0 && y >= 0 && x < w && y < h && teeth.get_pixel(x as u32, y as u32).0[0] >= 128
    };
    for y in 0..h {
        for x in 0..w {
            let mut n = 0u32;
            let mut c = [0u32; 3];
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if on(x + dx, y + dy) {
                        n += 1;
                        let p = img.get_pixel((x + dx) as u32, (y + dy) as u32).0;
                        for k in 0..3 {
                            c[k] += p[k] as u32;
                        }
                    }
                }
            }
            if n == 0 {
                continue;
            }
            let rgb = if on(x, y) {
                img.get_pixel(x as u32, y as u32).0
            } else {
                [(c[0] / n) as u8, (c[1] / n) as u8, (c[2] / n) as u8]
            };
            let a = (n * 255 / 9) * clip.get_pixel(x as u32, y as u32).0[0] as u32 / 255;
            out.put_pixel(x as u32, y as u32, Rgba([rgb[0], rgb[1], rgb[2], a as u8]));
        }
    }
    out
}

/// `layer` moved by `(dx, dy)` px (cubic: a bilinear half-pixel shift
/// averages neighbouring pixels and blurs the teeth's gaps).
#[must_use]
pub fn translated(layer: &RgbaImage, dx: f32, dy: f32) -> RgbaImage {
    let mut out = RgbaImage::new(layer.width(), layer.height());
    translate_into(layer, &mut out, dx, dy);
    out
}

/// Writes `layer` moved by `(dx, dy)` px into `out` (same size).
pub fn translate_into(layer: &RgbaImage, out: &mut RgbaImage, dx: f32, dy: f32) {
    if dx == 0.0 && dy == 0.0 {
        out.copy_from_slice(layer.as_raw());
        return;
    }
    let t = Similarity {
        tx: -dx,
        ty: -dy,
        ..Similarity::IDENTITY
    };
    // Only the translated box of the layer's visible pixels (and two
    // pixels around it, the cubic footprint) can get alpha; the rest is
    // clear.
    out.fill(0);
    let Some((x0, y0, x1, y1)) = alpha_bounds(layer) else {
        return;
    };
    // Samples beyond the layer's edge repeat the edge (as in `warp_cubic_into`):
    // a box touching an edge extends to the output's edge.
    let (w, h) = layer.dimensions();
    let lo = |v: u32, d: f32| {
        if v == 0 {
            0
        } else {
            (v as f32 + d - 2.0).floor().max(0.0) as u32
        }
    };
    let hi = |v: u32, d: f32, n: u32| {
        if v + 1 >= n {
            u32::MAX
        } else {
            (v as f32 + d + 3.0).ceil().max(0.0) as u32
        }
    };
    let rect = (lo(x0, dx), lo(y0, dy), hi(x1, dx, w), hi(y1, dy, h));
    warp_cubic_rect_into(layer, out, &t, rect);
}

/// The bounding box `(x0, y0, x1, y1)` (inclusive) of the pixels with
/// non-zero alpha, or None when there are none.
fn alpha_bounds(layer: &RgbaImage) -> Option<(u32, u32, u32, u32)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for (y, row) in layer.rows().enumerate() {
        let y = y as u32;
        let mut first = None;
        let mut last = 0;
        for (x, p) in row.enumerate() {
            if p.0[3] != 0 {
                first.get_or_insert(x as u32);
                last = x as u32;
            }
        }
        if let Some(f) = first {
            b = Some(match b {
                None => (f, y, last, y),
                Some((x0, y0, x1, _)) => (x0.min(f), y0, x1.max(last), y),
            });
        }
    }
    b
}

/// Downsamples `img` by the integer factor `k` (area average) and maps the
/// landmarks along: large photos are pre-filtered before the bilinear crop
/// so that their teeth do not alias.
fn box_downsample(img: &RgbImage, lm: &Landmarks, k: u32) -> (RgbImage, Landmarks) {
    let (w, h) = (img.width() / k, img.height() / k);
    let mut out = RgbImage::new(w.max(1), h.max(1));
    for (x, y, p) in out.enumerate_pixels_mut() {
        let mut c = [0u32; 3];
        for dy in 0..k {
            for dx in 0..k {
                let q = img.get_pixel(x * k + dx, y * k + dy).0;
                for i in 0..3 {
                    c[i] += q[i] as u32;
                }
            }
        }
        let n = k * k;
        *p = image::Rgb([(c[0] / n) as u8, (c[1] / n) as u8, (c[2] / n) as u8]);
    }
    let mut l = *lm;
    let off = (k as f32 - 1.0) / 2.0;
    for p in l.0.iter_mut() {
        *p = Point::new((p.x - off) / k as f32, (p.y - off) / k as f32);
    }
    (out, l)
}

impl TeethDb {
    /// Builds the database from `photo` and the landmarks of its face.
    /// `source` names the photo in errors and metadata.
    ///
    /// # Errors
    /// [`Error::TeethPhoto`] when the lips are closed or no upper teeth are
    /// visible; [`Error::Invalid`] for a config with fewer than 2 images.
    pub fn build(
        photo: &RgbImage,
        face: &Landmarks,
        config: &TeethDbConfig,
        source: &str,
    ) -> Result<(TeethDb, BuildReport)> {
        if config.images < 2 || config.max_opening.is_nan() || config.max_opening <= 0.0 {
            return Err(Error::Invalid {
                what: "teeth database size",
                value: format!("{} images up to {} px", config.images, config.max_opening),
                expected: "at least 2 images and a positive largest opening".into(),
            });
        }
        let mut report = BuildReport::default();
        let photo_eye = face.inter_eye_distance();
        let factor = config.geometry.inter_eye / photo_eye.max(1.0);
        if !(1.0 / SCALE_WARNING_FACTOR..=SCALE_WARNING_FACTOR).contains(&factor) {
            report.warnings.push(format!(
                "the photo is resampled by a factor of {factor:.2} (photo inter-eye distance \
                 {photo_eye:.1} px, reference {:.1} px): expect {} teeth",
                config.geometry.inter_eye,
                if factor > 1.0 {
                    "blurred"
                } else {
                    "detail-poor"
                }
            ));
        }
        let k = (1.0 / factor).floor().max(1.0) as u32;
        let (img, lm) = if k >= 2 {
            box_downsample(photo, face, k)
        } else {
            (photo.clone(), *face)
        };
        let crop = MouthCrop::new(&lm, config.geometry);
        let crop_img = crop.extract(&img);
        let lmc = crop.landmarks_in_crop(&lm);
        let s = config.scale();
        let opening = lmc.inner_opening() / s;
        if opening < CLOSED_OPENING {
            return Err(Error::TeethPhoto {
                path: source.into(),
                what: format!(
                    "the lips are closed (inner-lip opening {opening:.1} px at the working \
                     scale, expected >= {CLOSED_OPENING}): a photo showing the teeth is needed"
                ),
            });
        }
        let centre_x = (config.geometry.width as f32 - 1.0) / 2.0;
        let mut seg = segment_mouth(
            &crop_img,
            &lmc.inner_lip(),
            &lmc.outer_lip(),
            centre_x,
            &SegmentParams::at_scale(s),
        );
        if let Some((lower, upper)) = lip_red_lower_teeth(&crop_img, &seg) {
            seg.lower_edge = None;
            seg.lower = GrayImage::new(seg.lower.width(), seg.lower.height());
            report.warnings.push(format!(
                "the lower teeth found in the photo are lip-red (redness {lower:.2} against \
                 the upper teeth's {upper:.2}): taken for lip, not teeth"
            ));
        }
        report.upper_area = seg.upper_area();
        report.lower_area = seg.lower_area();
        let Some(upper_edge) = seg.upper_edge else {
            return Err(Error::TeethPhoto {
                path: source.into(),
                what: format!(
                    "no upper teeth visible at the teeth centre ({} teeth px inside the \
                     {} px mouth opening; need about {:.0} px of enamel across the middle)",
                    report.upper_area + report.lower_area,
                    seg.opening_area,
                    super::segment::MIN_TEETH_AREA * s * s
                ),
            });
        };
        if seg.lower_edge.is_none() {
            report.warnings.push(
                "no lower teeth visible in the photo: the lower row is the photo's upper row \
                 mirrored, narrowed and darkened"
                    .into(),
            );
        }
        let mut db = Self::from_segmentation(
            &crop_img, &lmc, &seg, config, source, factor, photo_eye, upper_edge,
        );
        db.meta.photo_skin = crate::face::mouth::skin_around_mouth(&img, &lm);
        db.meta.photo_sclera = crate::face::mouth::sclera_colour(&img, &lm);
        Ok((db, report))
    }

    #[allow(clippy::too_many_arguments)]
    fn from_segmentation(
        crop_img: &RgbImage,
        lmc: &Landmarks,
        seg: &MouthSegmentation,
        config: &TeethDbConfig,
        source: &str,
        factor: f32,
        photo_eye: f32,
        upper_edge: Point,
    ) -> TeethDb {
        let clip = mask::polygon(crop_img.width(), crop_img.height(), &lmc.inner_lip());
        let s = config.scale();
        let upper =
            rows::whole_upper_row(&soft_layer(crop_img, &seg.upper, &clip), upper_edge.x, s);
        // The lower row as the photo shows it, or made from the upper one
        // (its edge on the upper row's edge, as in a closed bite).
        let (lower_base, lower_base_edge) = match seg.lower_edge {
            Some(e) => (
                rows::whole_lower_row(&soft_layer(crop_img, &seg.lower, &clip), e.x, s),
                e,
            ),
            None => (
                rows::lower_from_upper(&upper, upper_edge.x, upper_edge.y, s),
                upper_edge,
            ),
        };
        let openings: Vec<f32> = (0..config.images).map(|i| config.opening(i)).collect();
        let images = openings
            .iter()
            .map(|&d| {
                let lower_edge = Point::new(upper_edge.x, upper_edge.y + d);
                let lower = translated(
                    &lower_base,
                    lower_edge.x - lower_base_edge.x,
                    lower_edge.y - lower_base_edge.y,
                );
                TeethImage {
                    opening: d,
                    upper_edge,
                    lower_edge,
                    upper: upper.clone(),
                    lower,
                }
            })
            .collect();
        let mut classes = GrayImage::new(crop_img.width(), crop_img.height());
        for (p, c) in classes.pixels_mut().zip(&seg.class) {
            *p = Luma([*c as u8]);
        }
        TeethDb {
            meta: TeethDbMeta {
                width: config.geometry.width,
                height: config.geometry.height,
                inter_eye: config.geometry.inter_eye,
                openings,
                has_lower: seg.lower_edge.is_some(),
                upper_edge,
                lower_edge: seg.lower_edge,
                photo_inter_eye: photo_eye,
                resample_factor: factor,
                photo_opening: lmc.inner_opening() * crate::face::mouth::WORKING_INTER_EYE
                    / config.geometry.inter_eye,
                photo_nose_chin: Some((
                    lmc.get(crate::face::idx::NOSE_TIP),
                    lmc.get(crate::face::idx::CHIN),
                )),
                photo_lower_lip: Some(lmc.get(crate::face::idx::INNER_LOWER_MID)),
                photo_skin: None,
                photo_sclera: None,
                photo_lips: Some(crate::face::LipThickness::of_crop_landmarks(
                    lmc,
                    config.geometry.inter_eye,
                )),
                source: source.to_string(),
            },
            images,
            source_crop: crop_img.clone(),
            classes,
        }
    }

    /// The crop geometry every frame must be cropped with to use this database.
    #[must_use]
    pub fn geometry(&self) -> MouthGeometry {
        MouthGeometry {
            width: self.meta.width,
            height: self.meta.height,
            inter_eye: self.meta.inter_eye,
        }
    }

    /// Number of images.
    #[must_use]
    pub fn len(&self) -> usize {
        self.images.len()
    }

    /// Whether the database has no images (never true for a built one).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// Eq. (1): the index `i*` minimising `|d - d_D,i|` (the first on ties).
    #[must_use]
    pub fn nearest(&self, opening: f32) -> usize {
        nearest_opening(&self.meta.openings, opening)
    }
}

/// Eq. (1) (METHOD 4.2): `argmin_i |d - openings[i]|`, the first on ties;
/// 0 for an empty list or a NaN opening.
#[must_use]
pub fn nearest_opening(openings: &[f32], d: f32) -> usize {
    let mut best = (0, f32::INFINITY);
    for (i, &o) in openings.iter().enumerate() {
        let e = (d - o).abs();
        if e < best.1 {
            best = (i, e);
        }
    }
    best.0
}

/// The teeth centre in crop coordinates: the midpoint of the two mouth
/// corners (METHOD 4.1), which [`MouthCrop`] puts at the crop centre.
#[must_use]
pub fn teeth_centre(lm_in_crop: &Landmarks) -> Point {
    lm_in_crop
        .get(idx::MOUTH_CORNER_L)
        .midpoint(lm_in_crop.get(idx::MOUTH_CORNER_R))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::warp::warp_cubic_into;
    use proptest::prelude::*;

    proptest! {
        /// The box-restricted translation sees exactly what a full warp
        /// sees: the same alpha everywhere and the same colour where it is
        /// visible, wherever the visible pixels lie (edges included).
        #[test]
        fn translate_into_matches_the_full_warp(
            w in 4u32..24, h in 4u32..20,
            bx in 0u32..24, by in 0u32..20, bw in 1u32..10, bh in 1u32..10,
            dx in -12.0f32..12.0, dy in -12.0f32..12.0, seed in 0u32..1000,
        ) {
            let layer = RgbaImage::from_fn(w, h, |x, y| {
                let v = (x * 31 + y * 17 + seed) % 251;
                let inside = x >= bx.min(w - 1) && x < bx + bw && y >= by.min(h - 1) && y < by + bh;
                Rgba([v as u8, (v * 3 % 256) as u8, (v * 7 % 256) as u8, if inside { 40 + (v % 200) as u8 } else { 0 }])
            });
            let mut fast = RgbaImage::new(w, h);
            translate_into(&layer, &mut fast, dx, dy);
            let mut full = RgbaImage::new(w, h);
            warp_cubic_into(&layer, &mut full, &Similarity { tx: -dx, ty: -dy, ..Similarity::IDENTITY });
            for (a, b) in fast.pixels().zip(full.pixels()) {
                prop_assert_eq!(a.0[3], b.0[3]);
                if b.0[3] > 0 {
                    prop_assert_eq!(a.0, b.0);
                }
            }
        }
    }

    #[test]
    fn lower_teeth_as_red_as_lips_are_taken_for_lip() {
        // Upper teeth rows 0..10, lower "teeth" rows 10..20 of a 20x20 crop.
        let mask = |rows: std::ops::Range<u32>| {
            GrayImage::from_fn(20, 20, |_, y| {
                Luma([if rows.contains(&y) { 255 } else { 0 }])
            })
        };
        let seg = |lower_edge: Option<Point>| MouthSegmentation {
            width: 20,
            height: 20,
            class: vec![crate::teeth::segment::MouthClass::Teeth; 400],
            region: vec![u32::MAX; 400],
            regions: 0,
            upper: mask(0..10),
            lower: mask(10..20),
            upper_edge: Some(Point::new(10.0, 9.5)),
            lower_edge,
            opening_area: 400,
        };
        let photo = |lower: [u8; 3]| {
            RgbImage::from_fn(20, 20, |_, y| {
                image::Rgb(if y < 10 { [225, 215, 205] } else { lower })
            })
        };
        let s = seg(Some(Point::new(10.0, 10.5)));
        // Lip-red below enamel: lip.
        let (l, u) = lip_red_lower_teeth(&photo([170, 90, 95]), &s).unwrap();
        assert!(l >= LIP_REDNESS && u < 0.1, "{l} {u}");
        // Shaded, warm lower teeth: teeth.
        assert_eq!(lip_red_lower_teeth(&photo([120, 105, 98]), &s), None);
        // No lower row: nothing to judge.
        assert_eq!(lip_red_lower_teeth(&photo([170, 90, 95]), &seg(None)), None);
    }

    #[test]
    fn eq1_picks_the_nearest_opening() {
        let o: Vec<f32> = (0..51).map(|i| i as f32).collect();
        assert_eq!(nearest_opening(&o, -3.0), 0);
        assert_eq!(nearest_opening(&o, 0.49), 0);
        assert_eq!(nearest_opening(&o, 0.51), 1);
        assert_eq!(nearest_opening(&o, 17.2), 17);
        assert_eq!(nearest_opening(&o, 80.0), 50);
        assert_eq!(nearest_opening(&o, f32::NAN), 0);
    }

    #[test]
    fn config_scales_with_face_size() {
        // Half the working scale: half the crop and half the openings.
        let c = TeethDbConfig::for_inter_eye(crate::face::mouth::WORKING_INTER_EYE / 2.0);
        assert_eq!(c.geometry.width, 121);
        assert_eq!(c.geometry.height, 101);
        assert!((c.opening(50) - 25.0).abs() < 1e-4);
        let d = TeethDbConfig::default();
        assert_eq!((d.geometry.width, d.geometry.height), (241, 201));
        assert!((d.opening(1) - 1.0).abs() < 1e-6 && (d.opening(50) - 50.0).abs() < 1e-6);
    }
}
