//! The hole: the region the protocol empties in the real frame and compares
//! in, the inner-lip polygon with the real inner mouth the teeth
//! segmentation finds around it.
//!
//! The polygon alone left real teeth at the hole's border, which every
//! method then inherited; the segmentation looks past the inner lip, part
//! of the way to the outer lip, because real teeth often show there.

use crate::face::mouth::{inner_mouth_mask, EMPTY_DILATION};
use crate::face::{Landmarks, MouthCrop, MouthGeometry};
use crate::raster::{GrayImage, Point, RgbImage};
use crate::teeth::db::teeth_centre;
use crate::teeth::lab::LabConverter;
use crate::teeth::segment::segment_mouth;
use crate::teeth::{MouthClass, MouthSegmentation, SegmentParams};

/// Dilation of the real inner mouth found by the segmentation when it
/// joins the emptied region, px: its anti-aliased edge, half lip and half
/// enamel, goes too.
pub const HOLE_EDGE_DILATION: i32 = 2;

/// How far beyond the inner lip the segmentation of the real inner mouth
/// looks: each inner-lip landmark moved this fraction of the way to its
/// outer-lip partner ([`OUTER_PARTNER`]). Real teeth often show past the
/// inner-lip landmarks (dlib puts the lower inner lip on the lower teeth's
/// edge when they touch it); the rest of the lip band, between that
/// polygon and the outer lip, stays the segmentation's sample of lip
/// colour.
pub const HOLE_SEARCH_REACH: f32 = 0.6;

/// How dark, against the lips, a pixel past the inner lip must be to be
/// taken as the real cavity: its CIE lightness below this fraction of the
/// lip band's median (the band between [`mouth_search_polygon`] and the
/// outer lip).
///
/// The segmentation's cavity class is relative to the brightest of the
/// opening (under 0.45 of its 95th lightness percentile), so next to
/// bright teeth it takes in a lip in its own shade: on
/// hdtf_wda_ocasiocortez (dark lipstick) the cavity class past the inner
/// lip had lightness 20 to 37 (10th to 90th percentile) on closed frames
/// and a lip band of median 38, and it emptied most of the upper lip of a
/// closed mouth. A mouth's cavity lies in the lips' shadow, not in their
/// light: where the mouth was open the cavity past the inner lip had
/// lightness 1 to 15 against a band of median 34.
pub const CAVITY_OF_LIP_LIGHTNESS: f32 = 0.5;

/// The outer-lip landmark facing each inner-lip landmark 60-67.
pub const OUTER_PARTNER: [usize; 8] = [48, 50, 51, 52, 54, 56, 57, 58];

/// The polygon the real inner mouth is searched in: the inner lip
/// (landmarks 60-67 of `lm`) grown [`HOLE_SEARCH_REACH`] of the way
/// towards the outer lip.
#[must_use]
pub fn mouth_search_polygon(lm: &Landmarks) -> [Point; 8] {
    let inner = lm.inner_lip();
    let mut out = inner;
    for ((o, p), &k) in out.iter_mut().zip(inner).zip(&OUTER_PARTNER) {
        let q = lm.get(k);
        *o = Point::new(
            p.x + HOLE_SEARCH_REACH * (q.x - p.x),
            p.y + HOLE_SEARCH_REACH * (q.y - p.y),
        );
    }
    out
}

/// The teeth module's mean-shift segmentation of the real inner mouth of
/// `frame` (face `lm`), in its mouth crop at the working scale
/// ([`MouthGeometry::default`]), over [`mouth_search_polygon`] instead of
/// the inner-lip polygon alone. It gives both the real inner mouth the
/// emptied region covers ([`emptied_region`]) and the teeth edges of the
/// teeth-edge measure.
#[must_use]
pub fn segment_inner_mouth(frame: &RgbImage, lm: &Landmarks) -> MouthSegmentation {
    let crop = MouthCrop::new(lm, MouthGeometry::default());
    let img = crop.extract(frame);
    let l = crop.landmarks_in_crop(lm);
    segment_mouth(
        &img,
        &mouth_search_polygon(&l),
        &l.outer_lip(),
        teeth_centre(&l).x,
        &SegmentParams::default(),
    )
}

/// Whether a segmentation class past the inner lip is the real inner
/// mouth: teeth or the dark cavity.
///
/// Not the tongue: a tongue past the inner lip is rare (a /th/, a tongue
/// stuck out), while on a nearly closed mouth, whose search polygon holds
/// only lips, the segmentation's tongue class (red tissue mostly inside
/// the polygon, below its centre) is the lower lip's lit body. Taken in,
/// it emptied a slit mouth to a wide-open one (hdtf_wda_markey: 300-500
/// such pixels per frame, lighter than the lips' median), and every method
/// was asked to fill an opening the real frame did not have. A tongue
/// within the inner lip is in the hole with the polygon.
fn inner_mouth_class(c: MouthClass) -> bool {
    matches!(c, MouthClass::Teeth | MouthClass::Cavity)
}

/// The region the protocol empties and compares in, as a `width x height`
/// 0/255 mask for the face `lm` (in the mask's coordinates): the inner-lip
/// polygon dilated by [`EMPTY_DILATION`], together with the real inner
/// mouth as `real` (its [`segment_inner_mouth`]) finds it (teeth and
/// cavity, `inner_mouth_class`) inside the outer lip (landmarks 48-59), carried from the crop
/// into the mask through the crop's similarity and dilated by
/// [`HOLE_EDGE_DILATION`]. A cavity pixel past the polygon must also be
/// darker than [`CAVITY_OF_LIP_LIGHTNESS`] of the lips in `image` (the real
/// frame in the mask's coordinates).
#[must_use]
pub fn emptied_region(image: &RgbImage, lm: &Landmarks, real: &MouthSegmentation) -> GrayImage {
    let (width, height) = image.dimensions();
    let mut hole = inner_mouth_mask(width, height, lm, EMPTY_DILATION);
    let to_crop = MouthCrop::new(lm, MouthGeometry::default()).to_crop;
    let outer = crate::raster::mask::polygon(width, height, &lm.outer_lip());
    let search = crate::raster::mask::polygon(width, height, &mouth_search_polygon(lm));
    let lab = LabConverter::default();
    let lightness = |x: u32, y: u32| lab.lab(image.get_pixel(x, y).0)[0];
    let mut band: Vec<f32> = outer
        .enumerate_pixels()
        .zip(search.pixels())
        .filter(|((_, _, o), s)| o.0[0] >= 128 && s.0[0] < 128)
        .map(|((x, y, _), _)| lightness(x, y))
        .collect();
    band.sort_by(f32::total_cmp);
    let dark = band
        .get(band.len() / 2)
        .map_or(f32::INFINITY, |m| CAVITY_OF_LIP_LIGHTNESS * m);
    let mut seen = GrayImage::new(width, height);
    let (cw, ch) = (i64::from(real.width), i64::from(real.height));
    for (x, y, v) in outer.enumerate_pixels() {
        if v.0[0] < 128 {
            continue;
        }
        let p = to_crop.apply(Point::new(x as f32, y as f32));
        let (u, w) = (p.x.round() as i64, p.y.round() as i64);
        if !((0..cw).contains(&u) && (0..ch).contains(&w)) {
            continue;
        }
        let class = real.class[(w * cw + u) as usize];
        if inner_mouth_class(class) && (class != MouthClass::Cavity || lightness(x, y) < dark) {
            seen.put_pixel(x, y, image::Luma([255]));
        }
    }
    let seen = crate::raster::mask::morph(&seen, HOLE_EDGE_DILATION);
    for (h, s) in hole.iter_mut().zip(seen.iter()) {
        *h = (*h).max(*s);
    }
    hole
}
