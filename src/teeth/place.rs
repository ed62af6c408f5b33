//! Teeth placement by the skull's constant distances (METHOD 4.2).
//!
//! The nose tip and the upper teeth are both fixed to the skull, and the
//! chin and the lower teeth both to the jaw, so the vector from the nose tip
//! to the upper teeth's lower-edge centre, and from the chin to the lower
//! teeth's upper-edge centre, stay the same whether the mouth is open or
//! closed. [`SkullAnchors`] holds the two vectors, measured once at a
//! closed-mouth reference frame where the lip boundary is taken as the
//! teeth boundary. For every frame the two edges are predicted from that
//! frame's nose tip and chin; their distance is the opening `d_I,f`, and
//! eq. (1) picks the database image ([`TeethDb::nearest`]).
//!
//! One reference frame carries that frame's landmark noise and head pitch
//! into the whole clip; [`SkullAnchors::from_closed_frames`] takes the
//! median anchors over every closed frame instead ([`closed_frames`]), which
//! the `teeth place` command does by default.
//!
//! All vectors live in the face-aligned frame of [`MouthCrop`] (eye-line
//! roll removed, inter-eye distance normalised): a head that tilts in the
//! image plane, or comes closer to the camera, changes neither vector nor
//! the opening. Translation of that frame does not matter, as only
//! differences of points are used.
//!
//! [`TeethPlacer::place_into`] then writes, for one frame, the upper layer
//! moved to its predicted edge (following the nose) and the lower layer
//! moved to its own (following the chin), in the frame's mouth-crop
//! coordinates, with alpha clipped by the frame's inner-lip polygon so
//! that teeth never cover the lips.
//!
//! ## How well it predicts
//! On real footage the measured upper edge minus the nose tip varies within
//! a clip by 3.3 to 7.4 px (standard deviation, in the face-aligned crop),
//! with a further
//! offset of -8 to +6 px per clip; fits on the lips took a fifth of the
//! spread off, too little to be worth what they add. The figures are in
//! `docs/measurements.md` ("Teeth placement").

use crate::error::{Error, Result};
use crate::face::mouth::WORKING_INTER_EYE;
use crate::face::{idx, Landmarks, MouthCrop, MouthGeometry};
use crate::raster::{mask, GrayImage, Point, RgbImage, RgbaImage};

use super::db::{translate_into, TeethDb};

/// Frames averaged around each candidate when looking for the closed-mouth
/// reference (a closed stretch, not a one-frame landmark glitch).
pub const CLOSED_WINDOW: usize = 5;

/// How far the upper incisors' edge shows below the upper lip of a relaxed,
/// closed mouth, px at the working scale: 1.9 mm at 115 px for a 63 mm
/// inter-pupillary distance (1.83 px/mm), within the incisal display at
/// rest of adults (Vig and Brundo, J. Prosthet. Dent. 1978: 1-3.5 mm).
///
/// Measured on real footage: the median over 13 talking clips (5 of them
/// outside the evaluation set) of each clip's median distance from the
/// closed frames' lip line to the upper teeth's edge where the
/// segmentation finds it (`docs/measurements.md`, "Teeth placement").
/// The literature's mean of 2.5 mm (4.6 px) scored below it on the 8-clip
/// evaluation's PSNR, temporal error, sharpness and teeth edges, and the
/// same on its realism test.
///
/// The paper takes the lip boundary of the closed frame as the teeth
/// boundary (display 0); then the upper teeth hide behind the upper lip
/// whenever the lip does not rise as the jaw opens, which is exactly what a
/// poor animation's lip does.
pub const REST_INCISAL_DISPLAY: f32 = 3.4;

/// The two skull-constant vectors, in the face-aligned crop frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SkullAnchors {
    /// Nose tip -> upper teeth's lower-edge centre.
    pub nose_to_upper: Point,
    /// Chin -> lower teeth's upper-edge centre.
    pub chin_to_lower: Point,
    /// The crop geometry the vectors were measured in.
    pub inter_eye: f32,
    /// Nose tip -> chin of the closed mouth the vectors were measured at,
    /// from which [`SkullAnchors::predict`] measures the jaw's drop (None:
    /// the chin's whole movement carries the lower teeth).
    #[serde(default)]
    pub rest_chin: Option<Point>,
}

/// How far the lower incisors' edge drops for each px the chin landmark
/// drops from its closed-mouth place.
///
/// The jaw turns about its joints in front of the ears, and the incisors
/// lie closer to them than the chin; dlib's chin point, on the soft tissue,
/// also moves with the lips. Carried one to one, the lower teeth came out
/// lower than the real ones by a share of the opening: against the real
/// lower-teeth edges the teeth segmentation finds (`teeth place --json`),
/// the error grew by 0.13-0.45 px per px of predicted gap on the clips
/// outside the evaluation set (sty_li 0.45, sty_ng 0.37, sty_noem 0.13,
/// lp_d10_woman 0.21; median about 0.3).
pub const LOWER_TEETH_OF_CHIN: f32 = 0.7;

/// The two predicted teeth edges of one frame, in its crop coordinates.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TeethEdges {
    /// Upper teeth's lower-edge centre.
    pub upper: Point,
    /// Lower teeth's upper-edge centre.
    pub lower: Point,
    /// Teeth opening distance `d_I,f`: the vertical gap, px (>= 0).
    pub opening: f32,
}

fn sub(a: Point, b: Point) -> Point {
    Point::new(a.x - b.x, a.y - b.y)
}

fn add(a: Point, b: Point) -> Point {
    Point::new(a.x + b.x, a.y + b.y)
}

impl SkullAnchors {
    /// The anchors of a closed-mouth reference frame: both teeth edges sit
    /// at the centre of the lip boundary, the midpoint of the inner-lip
    /// centre points 62 and 66 (METHOD 4.2).
    #[must_use]
    pub fn from_closed_mouth(reference: &Landmarks, geometry: MouthGeometry) -> Self {
        let crop = MouthCrop::new(reference, geometry);
        let l = crop.landmarks_in_crop(reference);
        let m = l
            .get(idx::INNER_UPPER_MID)
            .midpoint(l.get(idx::INNER_LOWER_MID));
        Self::from_edges_in_crop(&l, m, m, geometry)
    }

    /// The component-wise median of the closed-mouth anchors of several
    /// frames: one reference frame's landmark noise and head pitch then no
    /// longer set the teeth for the whole clip. `None` for no frames.
    #[must_use]
    pub fn from_closed_frames(frames: &[Landmarks], geometry: MouthGeometry) -> Option<Self> {
        if frames.is_empty() {
            return None;
        }
        let all: Vec<SkullAnchors> = frames
            .iter()
            .map(|l| Self::from_closed_mouth(l, geometry))
            .collect();
        let med = |f: &dyn Fn(&SkullAnchors) -> f32| {
            let mut v: Vec<f32> = all.iter().map(f).collect();
            v.sort_by(|a, b| a.total_cmp(b));
            let n = v.len();
            if n % 2 == 1 {
                v[n / 2]
            } else {
                0.5 * (v[n / 2 - 1] + v[n / 2])
            }
        };
        let rest = |a: &SkullAnchors| a.rest_chin.unwrap_or(Point::new(0.0, 0.0));
        Some(SkullAnchors {
            nose_to_upper: Point::new(med(&|a| a.nose_to_upper.x), med(&|a| a.nose_to_upper.y)),
            chin_to_lower: Point::new(med(&|a| a.chin_to_lower.x), med(&|a| a.chin_to_lower.y)),
            inter_eye: geometry.inter_eye,
            rest_chin: Some(Point::new(med(&|a| rest(a).x), med(&|a| rest(a).y))),
        })
    }

    /// The anchors of a clip from its frames' landmarks (None: no face):
    /// the median over every frame within 1 px of the smallest normalised
    /// opening, else the most closed frame of a 5-frame window. Returns the
    /// anchors and where they came from.
    #[must_use]
    pub fn from_clip(
        lms: &[Option<Landmarks>],
        geometry: MouthGeometry,
    ) -> Option<(Self, AnchorSource)> {
        let openings: Vec<Option<f32>> = lms
            .iter()
            .map(|l| l.as_ref().map(normalized_opening))
            .collect();
        let closed: Vec<Landmarks> = closed_frames(&openings, 1.0)
            .into_iter()
            .filter_map(|f| lms[f])
            .collect();
        if let Some(a) = Self::from_closed_frames(&closed, geometry) {
            return Some((a, AnchorSource::Median(closed.len())));
        }
        let f = find_closed_frame(&openings, 5)?;
        Some((
            Self::from_closed_mouth(&lms[f]?, geometry),
            AnchorSource::Frame(f),
        ))
    }

    /// The anchors of a reference frame whose teeth edges were measured
    /// (`upper`, `lower` in that frame's crop coordinates, e.g. by
    /// [`super::segment::segment_mouth`]).
    #[must_use]
    pub fn from_edges(
        reference: &Landmarks,
        geometry: MouthGeometry,
        upper: Point,
        lower: Point,
    ) -> Self {
        let crop = MouthCrop::new(reference, geometry);
        let l = crop.landmarks_in_crop(reference);
        Self::from_edges_in_crop(&l, upper, lower, geometry)
    }

    fn from_edges_in_crop(l: &Landmarks, upper: Point, lower: Point, g: MouthGeometry) -> Self {
        SkullAnchors {
            nose_to_upper: sub(upper, l.get(idx::NOSE_TIP)),
            chin_to_lower: sub(lower, l.get(idx::CHIN)),
            inter_eye: g.inter_eye,
            rest_chin: Some(sub(l.get(idx::CHIN), l.get(idx::NOSE_TIP))),
        }
    }

    /// The anchors with the vectors measured in the teeth photo itself
    /// where it has them: nose tip -> upper edge always, chin -> lower edge
    /// when the photo shows lower teeth (else this one's is kept). `self`
    /// unchanged for a database that did not record the photo's landmarks.
    #[must_use]
    pub fn with_photo(mut self, meta: &super::db::TeethDbMeta) -> Self {
        let Some((nose, chin)) = meta.photo_nose_chin else {
            return self;
        };
        let k = self.inter_eye / meta.inter_eye;
        let scaled = |p: Point| Point::new(p.x * k, p.y * k);
        self.nose_to_upper = scaled(sub(meta.upper_edge, nose));
        if let Some(lower) = meta.lower_edge {
            self.chin_to_lower = scaled(sub(lower, chin));
            // Measured at the photo's open jaw, not at a closed one.
            self.rest_chin = None;
        }
        self
    }

    /// The anchors with the lower teeth no higher than a photo without
    /// lower teeth allows: the photo shows the person's lower teeth behind
    /// the lower lip at its own opening, so at the photo's jaw drop the
    /// predicted lower edge is moved down to the photo's inner lower lip
    /// if it was above it. `self` unchanged when the photo shows lower
    /// teeth or the database did not record the photo's landmarks.
    ///
    /// The closed frames put the lower edge at the closed lip line and the
    /// jaw lowers it with the chin; a photo of an open, smiling mouth with
    /// no lower teeth in it (the demo's franck_04117.jpg: a 31 px opening,
    /// upper teeth and a dark mouth) says this person's lower teeth sit
    /// lower than that. Without the bound the filter gave such a person a
    /// row of lower teeth in every open frame and no room for the tongue.
    #[must_use]
    pub fn with_lower_hidden_as_in(mut self, meta: &super::db::TeethDbMeta) -> Self {
        if meta.has_lower {
            return self;
        }
        let (Some((nose, chin)), Some(lip)) = (meta.photo_nose_chin, meta.photo_lower_lip) else {
            return self;
        };
        let k = self.inter_eye / meta.inter_eye;
        let chin_below_nose = (chin.y - nose.y) * k;
        let lip_below_nose = (lip.y - nose.y) * k;
        let drop = self
            .rest_chin
            .map_or(0.0, |r| (chin_below_nose - r.y).max(0.0));
        let least = lip_below_nose - chin_below_nose + (1.0 - LOWER_TEETH_OF_CHIN) * drop;
        self.chin_to_lower.y = self.chin_to_lower.y.max(least);
        self
    }

    /// The anchors with the upper teeth's edge `px` lower than measured
    /// (see [`REST_INCISAL_DISPLAY`]), scaled from the working scale to the
    /// anchors' geometry.
    #[must_use]
    pub fn with_rest_display(mut self, px: f32) -> Self {
        self.nose_to_upper.y += px * self.inter_eye / crate::face::mouth::WORKING_INTER_EYE;
        self
    }

    /// The edges of the face with landmarks `lm`, in the coordinates of
    /// `crop` (which must be that face's crop at the anchors' geometry).
    #[must_use]
    pub fn predict(&self, lm: &Landmarks, crop: &MouthCrop) -> TeethEdges {
        let l = crop.landmarks_in_crop(lm);
        let upper = add(l.get(idx::NOSE_TIP), self.nose_to_upper);
        let mut lower = add(l.get(idx::CHIN), self.chin_to_lower);
        if let Some(rest) = self.rest_chin {
            let drop = sub(sub(l.get(idx::CHIN), l.get(idx::NOSE_TIP)), rest).y;
            lower.y -= (1.0 - LOWER_TEETH_OF_CHIN) * drop.max(0.0);
        }
        TeethEdges {
            upper,
            lower,
            opening: (lower.y - upper.y).max(0.0),
        }
    }
}

/// The inner-lip opening of `lm` at the working scale (px), for comparing
/// frames of a head that moves towards or away from the camera.
#[must_use]
pub fn normalized_opening(lm: &Landmarks) -> f32 {
    lm.inner_opening() * WORKING_INTER_EYE / lm.inter_eye_distance().max(1e-3)
}

/// The closed-mouth reference frame: the frame whose `window` frames around
/// it (frames without a face skipped) have the smallest mean
/// [`normalized_opening`]. `None` when no frame has a face.
#[must_use]
pub fn find_closed_frame(openings: &[Option<f32>], window: usize) -> Option<usize> {
    let half = window / 2;
    let mut best: Option<(usize, f32)> = None;
    for (f, o) in openings.iter().enumerate() {
        if o.is_none() {
            continue;
        }
        let lo = f.saturating_sub(half);
        let hi = (f + half + 1).min(openings.len());
        let v: Vec<f32> = openings[lo..hi].iter().flatten().copied().collect();
        let mean = v.iter().sum::<f32>() / v.len() as f32;
        if best.map_or(true, |(_, b)| mean < b) {
            best = Some((f, mean));
        }
    }
    best.map(|(f, _)| f)
}

/// The frames counted as closed: those whose [`normalized_opening`] is at
/// most `tolerance` px above the smallest one.
#[must_use]
pub fn closed_frames(openings: &[Option<f32>], tolerance: f32) -> Vec<usize> {
    let Some(min) = openings.iter().flatten().copied().reduce(f32::min) else {
        return Vec::new();
    };
    openings
        .iter()
        .enumerate()
        .filter_map(|(f, o)| o.filter(|&o| o <= min + tolerance).map(|_| f))
        .collect()
}

/// Where the teeth's skull anchors come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TeethAnchoring {
    /// The paper's: the lip boundary of the clip's closed-mouth frames is
    /// taken as both teeth edges (plus the preset's rest display of the
    /// upper incisors).
    #[default]
    Closed,
    /// The teeth photo's own: nose tip -> upper edge and chin -> lower
    /// edge as measured in the photo ([`SkullAnchors::with_photo`]); the
    /// closed frames for what the photo lacks (a database without its
    /// landmarks, a photo without lower teeth).
    Photo,
}

impl TeethAnchoring {
    /// Every choice with its name.
    pub const ALL: [(&'static str, TeethAnchoring); 2] = [
        ("closed", TeethAnchoring::Closed),
        ("photo", TeethAnchoring::Photo),
    ];

    /// The choice called `name` (`closed` or `photo`).
    pub fn from_name(name: &str) -> Result<Self> {
        crate::error::by_name(&Self::ALL, name, "teeth anchoring", "closed or photo")
    }

    /// What [`TeethAnchoring::anchors`] takes from where, for the user
    /// (None: only the closed frames).
    #[must_use]
    pub fn describe(self, meta: &super::db::TeethDbMeta) -> Option<&'static str> {
        match (self, meta.photo_nose_chin, meta.lower_edge) {
            (TeethAnchoring::Closed, ..) | (_, None, _) => None,
            (TeethAnchoring::Photo, Some(_), Some(_)) => {
                Some("both teeth rows placed as the teeth photo shows them")
            }
            (TeethAnchoring::Photo, Some(_), None) => Some(
                "upper teeth placed as the teeth photo shows them (lower teeth from the \
                 closed-mouth frames: the photo shows none)",
            ),
        }
    }

    /// The anchors of a clip whose closed frames gave `closed`, for the
    /// teeth database `meta`, with the upper incisors shown `rest_display`
    /// px (working scale) below the closed lip line where the closed frames
    /// set them.
    #[must_use]
    pub fn anchors(
        self,
        closed: SkullAnchors,
        meta: &super::db::TeethDbMeta,
        rest_display: f32,
    ) -> SkullAnchors {
        let a = closed.with_rest_display(rest_display);
        match self {
            TeethAnchoring::Closed => a,
            TeethAnchoring::Photo => a.with_photo(meta),
        }
    }
}

/// One frame's placement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlacedTeeth {
    /// The database image chosen by eq. (1).
    pub index: usize,
    /// The predicted opening `d_I,f`, px.
    pub opening: f32,
    /// The chosen image's opening `d_D,i*`, px.
    pub db_opening: f32,
    /// The predicted edges, in the frame's crop coordinates.
    pub edges: TeethEdges,
}

/// Where [`SkullAnchors::from_clip`] took the anchors from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnchorSource {
    /// The median over this many closed-mouth frames.
    Median(usize),
    /// This one closed-mouth frame.
    Frame(usize),
}

/// Places a database's teeth frame after frame.
#[derive(Debug)]
pub struct TeethPlacer {
    db: std::sync::Arc<TeethDb>,
    anchors: SkullAnchors,
    clip: GrayImage,
    opening_display: f32,
    unclipped: bool,
    occlusal_shade: bool,
    input_edge: Option<f32>,
}

/// How far into an open mouth the upper teeth's edge reaches at least, as a
/// fraction of the inner-lip opening at the mouth's centre (the default
/// preset's; the paper's skull prediction alone is 0).
///
/// The skull predicts the edge from the nose, and a clip whose closed
/// frames' lip line is off by a few px hides the upper teeth behind the
/// upper lip in every frame (hdtf_rd_radio2 showed no teeth at all). Real
/// speech shows them: on the 5 HDTF and 3 video-retalking clips
/// (`examples/teeth_edges_dump.rs`, 1204 frames, emptied frames'
/// landmarks, openings of 3 px and more), where the segmentation finds
/// upper teeth their edge lies at a median 0.68 of the opening below the
/// inner upper lip, and at 0.33 or more in three frames out of four.
pub const OPENING_DISPLAY: f32 = 0.25;

/// How much brighter than the lips a pixel of the input's opening must be
/// to count as teeth there ([`input_upper_edge`]).
pub const INPUT_TEETH_LIGHT: f32 = 1.15;
/// The share of the lips' redness below which a pixel of the input's
/// opening counts as teeth there ([`input_upper_edge`]): enamel's redness
/// is about 0, lips' 0.3 and more ([`super::rows`]).
pub const INPUT_TEETH_REDNESS: f32 = 0.5;

/// Where the input itself shows upper teeth: the lower edge of the teeth
/// its opening shows under the upper lip, in the crop coordinates of
/// `crop` (the face `lm` of `frame`), or None when it shows none.
///
/// A talking-head generator's output often has teeth of its own, blurred
/// but white, where the skull puts the person's teeth behind the lips; the
/// output must not then show less teeth than the input did. Column by
/// column within [`EDGE_HALF_WIDTH`](super::segment::EDGE_HALF_WIDTH) of
/// the mouth's centre, the pixels from the inner upper lip down are teeth
/// while they are [`INPUT_TEETH_LIGHT`] times as bright as the lips and
/// less than [`INPUT_TEETH_REDNESS`] of their redness; the edge is the
/// median over the columns where such teeth start within 3 px of the lip,
/// if at least half of them do. The lips are sampled on the upper lip's
/// centre line. An emptied or dark input shows none, so the evaluation,
/// whose input is emptied, is not moved by it.
#[must_use]
pub fn input_upper_edge(frame: &RgbImage, crop: &MouthCrop, lm: &Landmarks) -> Option<f32> {
    use crate::raster::warp::sample_bilinear;
    let l = crop.landmarks_in_crop(lm);
    let to_frame = crop.to_frame();
    let k = crop.geometry.inter_eye / WORKING_INTER_EYE;
    let at = |x: f32, y: f32| {
        let [r, g, b] = sample_bilinear(frame, to_frame.apply(Point::new(x, y))).0;
        let p = [r, g, b, 255];
        (super::rows::luma(p), super::rows::redness(p))
    };
    // The upper lip's own colour: its centre line between the outer
    // contour's top (landmark 51) and the inner one's.
    let (outer, inner) = (l.get(51), l.get(idx::INNER_UPPER_MID));
    let (mut lip_luma, mut lip_red) = (0.0, 0.0);
    for i in 1..=3 {
        let t = i as f32 / 4.0;
        let (y, r) = at(
            outer.x + t * (inner.x - outer.x),
            outer.y + t * (inner.y - outer.y),
        );
        lip_luma += y / 3.0;
        lip_red += r / 3.0;
    }
    if lip_red <= 0.0 {
        return None;
    }
    let centre = super::db::teeth_centre(&l);
    let half = super::segment::EDGE_HALF_WIDTH * k;
    let along = |pts: [usize; 3], x: f32| crate::raster::polyline_y(&pts.map(|i| l.get(i)), x);
    let (mut edges, mut columns) = (Vec::new(), 0usize);
    let mut x = centre.x - half;
    while x <= centre.x + half {
        columns += 1;
        // The inner lips at this column: 61-62-63 above, 67-66-65 below.
        let (top, bottom) = (along([61, 62, 63], x), along([67, 66, 65], x));
        let is_teeth = |y: f32| {
            let (luma, red) = at(x, y);
            luma >= INPUT_TEETH_LIGHT * lip_luma && red < INPUT_TEETH_REDNESS * lip_red
        };
        // Teeth must start within 3 px of the lip (a lip edge drawn soft
        // covers the first ones).
        let start = (0..3)
            .map(|i| top + (0.5 + i as f32) * k)
            .find(|&y| y < bottom && is_teeth(y));
        if let Some(start) = start {
            let mut y = start;
            while y + 1.0 <= bottom && is_teeth(y + 1.0) {
                y += 1.0;
            }
            edges.push(y);
        }
        x += 1.0;
    }
    if edges.len() * 2 < columns.max(1) {
        return None;
    }
    edges.sort_by(f32::total_cmp);
    Some(edges[edges.len() / 2])
}

/// How dark the lower teeth are just under the upper teeth's edge: the
/// light kept there (see [`shade_under_upper`]).
///
/// The lower incisors stand 2 to 3 mm behind the upper ones (the overjet)
/// and their tops lie in the upper row's shadow, so a real mouth shows a
/// dark line between the rows even where they touch. Rows drawn edge to
/// edge without it read as one tall band of teeth. On the 8-clip
/// evaluation it raised the inner mouth's sharpness ratio on each of the
/// 5 HDTF clips (by 0.02 to 0.20, to 0.24-0.52), at 0.13 dB of mean
/// inner PSNR; the lower row stays unseen in most columns, where the
/// teeth lie too low for it (`docs/measurements.md`).
pub const OCCLUSAL_LIGHT: f32 = 0.1;
/// How far below the upper teeth's edge their shadow on the lower teeth
/// reaches, px at the working scale (about 1.5 mm, the upper incisors'
/// thickness at the edge seen past the overjet).
pub const OCCLUSAL_REACH: f32 = 3.0;

/// Darkens the lower teeth of `lower` just below the upper teeth of
/// `upper` (layers of the same size, placed): column by column, a lower
/// pixel `d` px below the lowest solid upper pixel keeps `light + (1 -
/// light) d / reach` of its colour, and one farther down all of it.
/// Columns without upper teeth are left alone.
pub fn shade_under_upper(upper: &RgbaImage, lower: &mut RgbaImage, light: f32, reach: f32) {
    let (w, h) = upper.dimensions();
    if lower.dimensions() != (w, h) || reach <= 0.0 {
        return;
    }
    for x in 0..w {
        let Some(edge) = (0..h).rev().find(|&y| upper.get_pixel(x, y).0[3] >= 128) else {
            continue;
        };
        let end = ((edge as f32 + reach).ceil() as u32).min(h - 1);
        for y in edge + 1..=end {
            let d = (y - edge) as f32;
            if d >= reach {
                break;
            }
            let k = light + (1.0 - light) * d / reach;
            let p = lower.get_pixel_mut(x, y);
            for c in &mut p.0[..3] {
                *c = (f32::from(*c) * k).round() as u8;
            }
        }
    }
}

impl TeethPlacer {
    /// The teeth database it places.
    #[must_use]
    pub fn db(&self) -> &TeethDb {
        &self.db
    }

    /// A placer whose anchors come from the closed-mouth `reference` frame.
    #[must_use]
    pub fn new(db: impl Into<std::sync::Arc<TeethDb>>, reference: &Landmarks) -> Self {
        let db = db.into();
        let anchors = SkullAnchors::from_closed_mouth(reference, db.geometry());
        Self::with_anchors(db, anchors)
    }

    /// A placer with given anchors (measured at the database's geometry).
    #[must_use]
    pub fn with_anchors(db: impl Into<std::sync::Arc<TeethDb>>, anchors: SkullAnchors) -> Self {
        let db = db.into();
        TeethPlacer {
            clip: GrayImage::new(db.meta.width, db.meta.height),
            db,
            anchors,
            opening_display: 0.0,
            unclipped: false,
            occlusal_shade: false,
            input_edge: None,
        }
    }

    /// Leaves the layers unclipped (`true`) instead of clipping them by
    /// the inner lips, for a renderer that clips them by an opening of its
    /// own (one grown past the inner-lip landmarks over the input's dark
    /// inside).
    pub fn set_unclipped(&mut self, unclipped: bool) {
        self.unclipped = unclipped;
    }

    /// Shades the lower teeth under the upper teeth's edge (`true`, see
    /// [`OCCLUSAL_LIGHT`]) or draws the rows as the database has them.
    pub fn set_occlusal_shade(&mut self, on: bool) {
        self.occlusal_shade = on;
    }

    /// Shows the upper teeth at least `fraction` of the inner-lip opening
    /// below the inner upper lip (see [`OPENING_DISPLAY`]; 0: where the
    /// skull puts them).
    pub fn set_opening_display(&mut self, fraction: f32) {
        self.opening_display = fraction.clamp(0.0, 1.0);
    }

    /// Shows the upper teeth of the next frame placed at least down to
    /// `edge` (crop px; [`input_upper_edge`]: where the input shows teeth),
    /// or where the skull puts them (None).
    pub fn set_input_edge(&mut self, edge: Option<f32>) {
        self.input_edge = edge;
    }

    /// The anchors in use.
    #[must_use]
    pub fn anchors(&self) -> &SkullAnchors {
        &self.anchors
    }

    /// Places with `anchors` from now on (measured at the database's
    /// geometry).
    pub fn set_anchors(&mut self, anchors: SkullAnchors) {
        self.anchors = anchors;
    }

    /// The crop a frame with landmarks `lm` must be rendered in.
    #[must_use]
    pub fn crop_for(&self, lm: &Landmarks) -> MouthCrop {
        MouthCrop::new(lm, self.db.geometry())
    }

    /// Writes the frame's upper and lower teeth layers (crop coordinates of
    /// `crop`, resized to the crop size if needed) and returns the choice.
    ///
    /// # Errors
    /// [`Error::Invalid`] when `crop` was made with another geometry than
    /// the database's.
    pub fn place_into(
        &mut self,
        lm: &Landmarks,
        crop: &MouthCrop,
        upper: &mut RgbaImage,
        lower: &mut RgbaImage,
    ) -> Result<PlacedTeeth> {
        let g = self.db.geometry();
        if crop.geometry != g {
            return Err(Error::Invalid {
                what: "mouth crop geometry",
                value: format!(
                    "{}x{} px, {} px between the eyes",
                    crop.geometry.width, crop.geometry.height, crop.geometry.inter_eye
                ),
                expected: format!(
                    "the teeth database's {}x{} px, {} px between the eyes",
                    g.width, g.height, g.inter_eye
                ),
            });
        }
        for layer in [&mut *upper, &mut *lower] {
            if layer.dimensions() != (g.width, g.height) {
                *layer = RgbaImage::new(g.width, g.height);
            }
        }
        let mut edges = self.anchors.predict(lm, crop);
        let l = crop.landmarks_in_crop(lm);
        if self.opening_display > 0.0 {
            let top = l.get(idx::INNER_UPPER_MID).y;
            let gap = l.get(idx::INNER_LOWER_MID).y - top;
            let least = top + self.opening_display * gap;
            if gap > 0.0 && edges.upper.y < least {
                edges.upper.y = least;
                edges.opening = (edges.lower.y - edges.upper.y).max(0.0);
            }
        }
        if let Some(least) = self.input_edge.take() {
            if edges.upper.y < least {
                edges.upper.y = least;
                edges.opening = (edges.lower.y - edges.upper.y).max(0.0);
            }
        }
        let index = self.db.nearest(edges.opening);
        let im = &self.db.images[index];
        translate_into(
            &im.upper,
            upper,
            edges.upper.x - im.upper_edge.x,
            edges.upper.y - im.upper_edge.y,
        );
        translate_into(
            &im.lower,
            lower,
            edges.lower.x - im.lower_edge.x,
            edges.lower.y - im.lower_edge.y,
        );
        if self.occlusal_shade {
            let k = g.inter_eye / WORKING_INTER_EYE;
            shade_under_upper(upper, lower, OCCLUSAL_LIGHT, OCCLUSAL_REACH * k);
        }
        if !self.unclipped {
            mask::fill_polygon_into(&mut self.clip, &l.inner_lip());
            for layer in [&mut *upper, &mut *lower] {
                for (p, c) in layer.pixels_mut().zip(self.clip.pixels()) {
                    p.0[3] = ((p.0[3] as u32 * c.0[0] as u32 + 127) / 255) as u8;
                }
            }
        }
        Ok(PlacedTeeth {
            index,
            opening: edges.opening,
            db_opening: im.opening,
            edges,
        })
    }
}

/// Alpha-blends `layer` (in the coordinates of `crop`) onto `frame`.
pub fn composite_into_frame(frame: &mut RgbImage, crop: &MouthCrop, layer: &RgbaImage) {
    let to_frame = crop.to_frame();
    let (lw, lh) = (layer.width() as f32, layer.height() as f32);
    let corners = [
        Point::new(-1.0, -1.0),
        Point::new(lw, -1.0),
        Point::new(-1.0, lh),
        Point::new(lw, lh),
    ]
    .map(|p| to_frame.apply(p));
    let x0 = corners
        .iter()
        .map(|p| p.x)
        .fold(f32::MAX, f32::min)
        .floor()
        .max(0.0) as u32;
    let y0 = corners
        .iter()
        .map(|p| p.y)
        .fold(f32::MAX, f32::min)
        .floor()
        .max(0.0) as u32;
    let x1 = (corners.iter().map(|p| p.x).fold(f32::MIN, f32::max).ceil() as i64)
        .clamp(0, frame.width() as i64 - 1) as u32;
    let y1 = (corners.iter().map(|p| p.y).fold(f32::MIN, f32::max).ceil() as i64)
        .clamp(0, frame.height() as i64 - 1) as u32;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let q = crop.to_crop.apply(Point::new(x as f32, y as f32));
            let (fx, fy) = (q.x.floor(), q.y.floor());
            if fx < 0.0 || fy < 0.0 || fx + 1.0 >= lw || fy + 1.0 >= lh {
                continue;
            }
            let (ax, ay) = (q.x - fx, q.y - fy);
            let (ix, iy) = (fx as u32, fy as u32);
            let mut acc = [0f32; 4];
            for (dx, dy, wgt) in [
                (0, 0, (1.0 - ax) * (1.0 - ay)),
                (1, 0, ax * (1.0 - ay)),
                (0, 1, (1.0 - ax) * ay),
                (1, 1, ax * ay),
            ] {
                let p = layer.get_pixel(ix + dx, iy + dy).0;
                let a = p[3] as f32 / 255.0 * wgt;
                for k in 0..3 {
                    acc[k] += p[k] as f32 * a;
                }
                acc[3] += a;
            }
            if acc[3] <= 1e-4 {
                continue;
            }
            let px = frame.get_pixel_mut(x, y);
            for k in 0..3 {
                let src = acc[k] / acc[3];
                px.0[k] = (px.0[k] as f32 * (1.0 - acc[3]) + src * acc[3]).round() as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frontal face 110 px between the eyes (the working scale) whose
    /// inner lips are `opening` px apart, and its frame: skin, red lips,
    /// and inside the opening white teeth down to `teeth_to` (frame y)
    /// over a dark cavity.
    fn mouth_frame(opening: f32, teeth_to: u32) -> (Landmarks, RgbImage) {
        let lips = crate::face::synthetic::Lips {
            outer: (45.0, 8.0),
            inner_half_width: 38.0,
            eyes: (55.0, 100.0),
        };
        let lm = crate::face::synthetic::face(256.0, 300.0, opening, lips);
        let outer = mask::polygon(512, 512, &lm.outer_lip());
        let inner = mask::polygon(512, 512, &lm.inner_lip());
        let frame = RgbImage::from_fn(512, 512, |x, y| {
            if inner.get_pixel(x, y).0[0] >= 128 {
                if y <= teeth_to {
                    image::Rgb([235, 230, 220])
                } else {
                    image::Rgb([40, 20, 22])
                }
            } else if outer.get_pixel(x, y).0[0] >= 128 {
                image::Rgb([170, 90, 95])
            } else {
                image::Rgb([210, 160, 140])
            }
        });
        (lm, frame)
    }

    #[test]
    fn the_inputs_own_teeth_are_found_under_its_upper_lip() {
        // Opening 290..310; white teeth down to row 297.
        let (lm, frame) = mouth_frame(20.0, 297);
        let crop = MouthCrop::new(&lm, MouthGeometry::default());
        let want = crop.to_crop.apply(Point::new(256.0, 297.5)).y;
        let got = input_upper_edge(&frame, &crop, &lm).expect("teeth in the input");
        assert!((got - want).abs() <= 1.5, "edge {got}, teeth end at {want}");
        // A dark (emptied) opening shows none.
        let (lm, dark) = mouth_frame(20.0, 0);
        assert_eq!(input_upper_edge(&dark, &crop, &lm), None);
    }

    #[test]
    fn the_upper_teeth_reach_down_to_where_the_input_shows_teeth() {
        // The skull puts the edge on the closed lip line (row 300); the
        // input's teeth reach row 307.
        let (lm, frame) = mouth_frame(20.0, 307);
        let photo = mouth_frame(20.0, 300).1;
        let db = TeethDb::build(
            &photo,
            &lm,
            &super::super::db::TeethDbConfig::default(),
            "test",
        )
        .expect("a teeth photo")
        .0;
        let mut placer = TeethPlacer::with_anchors(
            db,
            SkullAnchors::from_closed_mouth(&lm, MouthGeometry::default()),
        );
        let crop = placer.crop_for(&lm);
        let (mut up, mut low) = (RgbaImage::new(1, 1), RgbaImage::new(1, 1));
        let mut upper_edge = |placer: &mut TeethPlacer| {
            placer
                .place_into(&lm, &crop, &mut up, &mut low)
                .unwrap()
                .edges
                .upper
                .y
        };
        let skull = upper_edge(&mut placer);
        let edge = input_upper_edge(&frame, &crop, &lm).unwrap();
        assert!(edge > skull + 5.0, "input {edge}, skull {skull}");
        placer.set_input_edge(Some(edge));
        assert_eq!(upper_edge(&mut placer), edge);
        // Once: the next frame is placed by the skull again.
        assert_eq!(upper_edge(&mut placer), skull);
    }

    #[test]
    fn the_lower_teeth_are_dark_right_under_the_upper_teeths_edge() {
        let (w, h) = (6, 30);
        // Upper teeth down to row 10 in columns 0..4, none in columns 4..6.
        let upper = RgbaImage::from_fn(w, h, |x, y| {
            image::Rgba([220, 220, 220, if x < 4 && y <= 10 { 255 } else { 0 }])
        });
        let mut lower = RgbaImage::from_pixel(w, h, image::Rgba([200, 200, 200, 255]));
        let before = lower.clone();
        shade_under_upper(&upper, &mut lower, 0.1, 4.0);
        let v = |x: u32, y: u32| lower.get_pixel(x, y).0[0];
        // Right under the edge: the light kept, rising to all of it at the
        // reach; above the edge (behind the upper teeth) and farther down
        // unchanged.
        assert_eq!(v(0, 11), (200.0f32 * (0.1 + 0.9 / 4.0)).round() as u8);
        assert!(v(0, 11) < v(0, 12) && v(0, 12) < v(0, 13) && v(0, 13) < v(0, 14));
        assert_eq!(v(0, 13), (200.0f32 * (0.1 + 0.9 * 3.0 / 4.0)).round() as u8);
        for y in (0..=10).chain(14..30) {
            assert_eq!(lower.get_pixel(2, y), before.get_pixel(2, y), "row {y}");
        }
        // A column without upper teeth is left alone.
        for y in 0..30 {
            assert_eq!(lower.get_pixel(5, y), before.get_pixel(5, y));
        }
        // Other sizes: nothing happens.
        let mut small = RgbaImage::from_pixel(3, 3, image::Rgba([200, 200, 200, 255]));
        shade_under_upper(&upper, &mut small, 0.1, 4.0);
        assert_eq!(small.get_pixel(1, 1).0[0], 200);
    }

    /// A level face (eyes 110 px apart, the working scale), its mouth
    /// closed, the chin `drop` px below its rest place.
    fn face(drop: f32) -> Landmarks {
        let mut f = crate::face::synthetic::face(
            256.0,
            300.0,
            0.0,
            crate::face::synthetic::Lips {
                outer: (45.0, 18.0),
                inner_half_width: 38.0,
                eyes: (55.0, 100.0),
            },
        );
        f.0[idx::CHIN].y += drop;
        f
    }

    #[test]
    fn the_lower_teeth_drop_a_share_of_the_chins_drop() {
        let g = MouthGeometry::default();
        let anchors = SkullAnchors::from_closed_mouth(&face(0.0), g);
        let at = |drop: f32| {
            let f = face(drop);
            anchors.predict(&f, &MouthCrop::new(&f, g))
        };
        let rest = at(0.0);
        // Closed: both edges on the lip line.
        assert!((rest.lower.y - rest.upper.y).abs() < 0.5, "{rest:?}");
        let open = at(20.0);
        let moved = open.lower.y - rest.lower.y;
        assert!(
            (moved - 20.0 * LOWER_TEETH_OF_CHIN).abs() < 0.5,
            "lower edge moved {moved} px for a 20 px chin drop"
        );
        assert!((open.upper.y - rest.upper.y).abs() < 0.5);
        // Without a rest chin (anchors from a photo's open jaw) the chin's
        // whole movement carries the lower teeth.
        let whole = SkullAnchors {
            rest_chin: None,
            ..anchors
        };
        let f = face(20.0);
        let e = whole.predict(&f, &MouthCrop::new(&f, g));
        assert!((e.lower.y - rest.lower.y - 20.0).abs() < 0.5, "{e:?}");
        // Anchors read back from JSON written before the rest chin existed.
        let old: SkullAnchors = serde_json::from_str(
            r#"{"nose_to_upper":{"x":0,"y":40},"chin_to_lower":{"x":0,"y":-80},"inter_eye":110}"#,
        )
        .unwrap();
        assert_eq!(old.rest_chin, None);
    }

    #[test]
    fn closed_frame_is_the_smallest_window() {
        let o = [
            Some(10.0),
            Some(0.5),
            Some(9.0),
            Some(9.0),
            Some(2.0),
            Some(2.0),
            Some(2.0),
            None,
            Some(8.0),
        ];
        // Frame 1 is a one-frame dip; frames 4-6 are a closed stretch.
        assert_eq!(find_closed_frame(&o, 3), Some(5));
        assert_eq!(find_closed_frame(&o, 1), Some(1));
        assert_eq!(find_closed_frame(&[None, None], 5), None);
        assert_eq!(closed_frames(&o, 1.6), vec![1, 4, 5, 6]);
        assert!(closed_frames(&[None], 1.0).is_empty());
    }
}
