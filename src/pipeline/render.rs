//! The per-frame render of the filter (METHOD 4): in the face-aligned mouth
//! crop, composite the inner mouth in depth order (dark cavity, tongue,
//! teeth) clipped by the inner-lip polygon, re-synthesise the mouth from the
//! lip database (extended Visio-lization), and blend the result back into
//! the frame with Poisson image editing over an ellipse around the mouth.
//!
//! Everything is done in crop coordinates ([`MouthCrop`]) so the layers
//! of every database line up with the frame's mouth whatever the head's
//! roll and scale; only the final blend works in frame coordinates. There
//! the frame's own fine detail comes back wherever the output kept the
//! input ([`restore_detail`]): the crop's round trip through the working
//! scale would blur the lips and skin the filter does not change.

use std::sync::Arc;

use super::colourspace;
use super::deflicker::Deflicker;
use crate::error::Result;
use crate::face::mouth::mouth_ellipse;
use crate::face::{Landmarks, MouthCrop, MouthGeometry};
use crate::poisson::{BoundarySmoothing, PoissonBlender, PoissonOptions};
use crate::raster::{mask, GrayImage, Point, Rgb, RgbImage, RgbaImage};
use crate::synthesis::{LipCrops, PropagationParams, Resynthesizer, SearchMode, SynthesisParams};

/// The colour of the back of the mouth behind tongue and teeth.
pub const CAVITY_COLOUR: Rgb<u8> = Rgb([52, 22, 26]);

/// The re-synthesised ellipse's half-axes relative to the blend ellipse's
/// (the default; the paper re-synthesises the whole blend region).
pub const SYNTHESIS_OF_BLEND: f32 = 0.8;

/// Half-axes, relative to the crop's width and height, of the ellipse
/// about the crop's centre where the re-synthesis searches the lip database
/// (the searched patches plus the search window), measured on
/// hdtf_rd_radio2 and vr_face1_man_suit: the patch index cells their 200
/// frames used lay within about 72 x 56 px of the centre of a 241 x 201
/// crop.
pub const PREBUILT_MOUTH: (f32, f32) = (0.3, 0.28);

/// The blend ellipse's half-axes relative to the outer lip's half-extent.
pub const ELLIPSE_SCALE: f32 = 1.35;

/// How the back of the mouth, under tongue and teeth, is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cavity {
    /// A flat colour over the inner-lip polygon: the paper's input
    /// animation shows its mouth dark and empty.
    Flat(Rgb<u8>),
    /// The colours just outside the inner lip carried inward (a harmonic
    /// fill: the inside of the lips, the gums, the tongue's edge are all
    /// continuations of the lip colour), shaded by [`CAVITY_PROFILE`] from
    /// the top of the opening to its bottom, as real mouths are.
    Shaded,
}

/// The colour of a real mouth's inside over its lips' (per sRGB channel,
/// the ratio of the mean colours) where it shows no teeth, from the top
/// of the opening to its bottom in six equal bands of each column's
/// height: dark and red under the upper lip and behind the upper teeth,
/// lip-coloured at the bottom, where the lower lip's inner side and the
/// tongue are.
///
/// Measured by `examples/inner_colour.rs` on the open
/// frames of nine clips of nine people outside the evaluation's eight
/// (fgnet_franck, grid_bbaf2n, the three LivePortrait and the four
/// StyleTalk clips), the median over clips. The inside is what the teeth
/// segmentation calls tongue or cavity within the inner lip. Each clip's
/// quartiles spread about ±0.2 around these (a tongue, a dark back).
/// The flat darkening toward the middle it replaces made a wide-open
/// mouth's inside 0.4 of its lips all over, where real ones are 0.55 at
/// the top and as bright as the lips at the bottom.
pub const CAVITY_PROFILE: [[f32; 3]; 6] = [
    [0.70, 0.57, 0.54],
    [0.66, 0.57, 0.54],
    [0.69, 0.66, 0.66],
    [0.83, 0.79, 0.85],
    [0.95, 0.93, 0.95],
    [1.02, 1.00, 1.05],
];

/// Differences (per channel, 8-bit levels) between the output and the
/// input, both as resampled from the crop, up to which a pixel counts as
/// unchanged and takes the frame's own detail back in full, and from which
/// it counts as new and takes none ([`restore_detail`]).
pub const DETAIL_KEPT_UNDER: (f32, f32) = (6.0, 20.0);

/// Puts the frame's own fine detail back where the output did not change
/// the input.
///
/// The filter works in a mouth crop at the working scale, so the pixels it
/// writes back are the crop resampled twice (out of the frame and back
/// into it): on the evaluation's HDTF clips a round trip through 0.9 of the
/// size keeps about a third of the variance of the Laplacian. Every pixel
/// of `source` (the output resampled into the frame box at `at`) whose
/// input, `resampled` (the crop as extracted, resampled the same way),
/// differs from it by less than [`DETAIL_KEPT_UNDER`] gets the frame's
/// detail `frame - resampled` back, fading out toward the changed pixels:
/// the lips and skin the filter keeps come back as sharp as the input, and
/// the new inner mouth gets nothing of the input's (an emptied or blurred
/// mouth's edges would ghost through).
pub fn restore_detail(
    source: &mut RgbImage,
    resampled: &RgbImage,
    frame: &RgbImage,
    at: (i32, i32),
) {
    let (fw, fh) = (frame.width() as i32, frame.height() as i32);
    let (lo, hi) = DETAIL_KEPT_UNDER;
    for (x, y, s) in source.enumerate_pixels_mut() {
        let (fx, fy) = (at.0 + x as i32, at.1 + y as i32);
        if fx < 0 || fy < 0 || fx >= fw || fy >= fh {
            continue;
        }
        let r = resampled.get_pixel(x, y).0;
        let f = frame.get_pixel(fx as u32, fy as u32).0;
        let change = (0..3)
            .map(|k| (f32::from(s.0[k]) - f32::from(r[k])).abs())
            .fold(0.0, f32::max);
        let w = ((hi - change) / (hi - lo)).clamp(0.0, 1.0);
        if w == 0.0 {
            continue;
        }
        for k in 0..3 {
            let d = f32::from(f[k]) - f32::from(r[k]);
            s.0[k] = (f32::from(s.0[k]) + w * d).round().clamp(0.0, 255.0) as u8;
        }
    }
}

/// [`CAVITY_PROFILE`] at `t` (0: the top of the opening, 1: its bottom),
/// linear between the bands' centres.
#[must_use]
pub fn cavity_profile(t: f32) -> [f32; 3] {
    let n = CAVITY_PROFILE.len();
    let u = (t.clamp(0.0, 1.0) * n as f32 - 0.5).clamp(0.0, (n - 1) as f32);
    let i = (u.floor() as usize).min(n - 2);
    let f = u - i as f32;
    std::array::from_fn(|k| CAVITY_PROFILE[i][k] * (1.0 - f) + CAVITY_PROFILE[i + 1][k] * f)
}

/// Darkening of the inserted teeth and tongue at the mouth corners: the
/// back teeth lie deeper in the mouth, in the cheeks' shadow.
///
/// Measured (`examples/teeth_light.rs --all`: every pixel of the opening
/// over the frame's best-lit central teeth, by the distance toward the
/// corners in thirds of the corners' half-distance, median over
/// hdtf_rd_radio2, radio34, markey, ocasiocortez and vr_face2): 2 to 9 px
/// into the opening real mouths show 0.66-0.76 in the middle third,
/// 0.42-0.56 in the outer-middle one and 0.06-0.20 in the corner third,
/// the dark buccal corridors. The filter's output of the same clips
/// (teeth from each clip's own frame) showed 0.80-0.88, 0.63-0.78 and
/// 0.44-0.63 with 0.35; with 1 (black at the corners), 0.79-0.88,
/// 0.58-0.69 and 0.35-0.38. The rest of the difference is the cavity and
/// the lips, which this does not shade.
pub const CORNER_SHADE: f32 = 1.0;

/// Darkening right under the inner lip (the lips' shadow and the ambient
/// light the mouth's walls block), fading with the distance into the
/// opening over [`LIP_SHADE_REACH`].
pub const LIP_SHADE: f32 = 0.25;

/// Distance into the opening over which the lips' shade falls by 1/e, px
/// at the working scale.
pub const LIP_SHADE_REACH: f32 = 3.0;

/// Width of the lips' inner edge over the opening, px at the working
/// scale: the inside drawn in the opening fades in from the lip's own
/// colour over this distance from the opening's edge.
///
/// The inner lip is not a cut: it rolls into the mouth, and the opening
/// found in a frame (landmarks grown over the input's dark pixels, cut
/// where the lips keep their thickness) is a hard, pixel-stepped mask a
/// pixel or two off the real edge from frame to frame. Teeth and cavity
/// drawn hard up to it gave the jagged dark outline around the opening,
/// and the outer pixels of the opening were where the output lost most
/// to the real frames: over the eval's compared hole, the 3 px next to
/// its edge scored 2 to 5 dB below Telea's fill on every one of the 8
/// clips, while the rest of the hole scored above it on 5. Measured on
/// the 8-clip evaluation (`docs/measurements.md`, "The lips' inner
/// edge").
pub const LIP_EDGE: f32 = 2.0;

/// Inner-lip openings (px at the working scale) below which a frame's
/// mouth counts as closed and the frame is left as it is, and from which
/// it is fully re-generated; in between the two are mixed. A closed mouth
/// shows no inner mouth to add, and re-synthesising its lips could only
/// change them.
pub const CLOSED_MOUTH: (f32, f32) = (1.0, 2.5);

/// Share of the inserted teeth kept over the re-synthesised mouth: the lip
/// database is of other people's mouths and seldom has anything as white
/// and sharp as the photo's teeth, so re-synthesis turns them into lip
/// highlights; it still makes the lips, the cavity and the teeth's borders
/// one texture.
pub const TEETH_KEPT: f32 = 1.0;

/// Pixels the shaded cavity's fill region reaches beyond the inner-lip
/// polygon, so its boundary values are lip, not the polygon's edge.
const CAVITY_REACH: i32 = 4;

/// The filter's lip-database patch search: the propagation search
/// (PatchMatch over the whole database, no index), not the library's
/// near-exact indexed default.
///
/// How close each patch comes to its exact best match does not show in the
/// filter's output: the 8-clip evaluation scores the propagation search as
/// well as the indexed one or better, contact sheets of the two cannot be
/// told apart, and it takes half the time with no index to build
/// (`docs/measurements.md`, "The filter's patch search"). `--search
/// indexed` stays for near-exact matches; the paper preset uses it.
#[must_use]
pub fn default_search() -> SearchMode {
    SearchMode::Propagation(PropagationParams::default())
}

/// Settings of the per-frame render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderConfig {
    /// Crop geometry. Default: 241x201 at the working scale.
    pub geometry: MouthGeometry,
    /// Re-synthesis settings. Default: [`SynthesisParams::default`] with
    /// the search [`default_search`].
    pub synthesis: SynthesisParams,
    /// Poisson settings.
    pub poisson: PoissonOptions,
    /// Temporal smoothing of the Poisson boundary. Default: on.
    pub boundary_smoothing: Option<BoundarySmoothing>,
    /// The blend ellipse's half-axes relative to the outer lip's
    /// half-extent. Default: [`ELLIPSE_SCALE`].
    pub ellipse_scale: f32,
    /// The re-synthesised ellipse's half-axes relative to the blend
    /// ellipse's, in (0, 1]. Default: [`SYNTHESIS_OF_BLEND`].
    pub synthesis_of_blend: f32,
    /// The back of the mouth. Default: [`Cavity::Shaded`].
    pub cavity: Cavity,
    /// Teeth darkened as the mouth closes (None: the photo's brightness in
    /// every frame). Default: None (see [`TeethShading`] for why).
    pub teeth_shading: Option<TeethShading>,
    /// Temporal smoothing of the re-synthesised region (None: every frame
    /// alone). Default: [`Deflicker::default`] (why: [`super::deflicker`]).
    pub deflicker: Option<Deflicker>,
    /// Keep the input's lip colour through re-synthesis
    /// ([`super::lipcolour`]). Default: true.
    pub lip_colour: bool,
    /// Shade the inserted teeth and tongue toward the mouth corners and
    /// under the lips ([`CORNER_SHADE`], [`LIP_SHADE`]). Default: true.
    pub inner_shade: bool,
    /// Share of the inserted teeth kept over the re-synthesised mouth, 0..1.
    /// Default: [`TEETH_KEPT`].
    pub teeth_kept: f32,
    /// Grow the inner-lip polygon over the input's inside-coloured pixels
    /// ([`OPENING_TOLERANCE`]) before filling it: a poor animation's dark
    /// mouth, a generator's blurred one or a mouth emptied for the
    /// evaluation often reaches past the landmarks' inner lip, and teeth
    /// clipped by the polygon leave a ring of the input's flat dark around
    /// them, a thick outline no real mouth has. Default: true.
    pub grow_opening: bool,
    /// Re-synthesise in the lip database's colour statistics
    /// ([`super::colourspace`]). Default: true.
    pub colour_normalised: bool,
    /// Put the frame's own fine detail back where the output keeps the
    /// input ([`restore_detail`]). Default: true.
    pub native_detail: bool,
    /// Least reach of the upper teeth into an open mouth, as a fraction of
    /// the opening. Default:
    /// [`OPENING_DISPLAY`](crate::teeth::place::OPENING_DISPLAY); the paper
    /// preset's is 0 (the skull's prediction alone).
    pub opening_display: f32,
    /// Shade the lower teeth under the upper teeth's edge
    /// ([`OCCLUSAL_LIGHT`](crate::teeth::place::OCCLUSAL_LIGHT)). Default:
    /// true.
    pub occlusal_shade: bool,
    /// Place the built-in tongue between the frame's teeth edges
    /// ([`Placement`](crate::tongue::procedural::Placement)) rather than
    /// where the canonical crop has it. Default: true.
    pub tongue_placed: bool,
    /// Relight the tongue from the footage's lips
    /// ([`MouthLayers::tongue_reference`], [`TONGUE_OF_LIPS`]), and keep
    /// it through re-synthesis as the teeth are. Default: true.
    pub tongue_lit: bool,
    /// The least share of the person's lip thickness (the teeth photo's)
    /// a frame's lips keep, and they keep at least what the frame's
    /// landmarks give them ([`kept_thickness`](super::lip_floor::kept_thickness)):
    /// the opening is cut where it would leave them thinner, and the
    /// cut-off part filled as lip ([`super::lip_floor`]).
    /// 0: the input's opening as it is. Default:
    /// [`LIP_FLOOR`](super::lip_floor::LIP_FLOOR).
    pub lip_floor: f32,
    /// The lips' inner edge over the opening, px at the working scale
    /// ([`LIP_EDGE`]); 0: the opening's hard edge.
    /// Default: [`LIP_EDGE`].
    pub lip_edge: f32,
    /// Show the upper teeth at least where the input's opening shows
    /// teeth of its own, and keep the opening's edge there hard
    /// ([`input_upper_edge`](crate::teeth::place::input_upper_edge),
    /// [`MouthLayers::input_teeth`]): a talking-head generator's output
    /// keeps the teeth it shows. Default: true.
    pub input_teeth: bool,
    /// How a tongue group's images follow its syllables
    /// ([`Mapping`](crate::tongue::plan::Mapping)): by slot, each slot
    /// while its own syllables are said; the paper's spreads them over
    /// the group's span. Default: by slot.
    pub tongue_mapping: crate::tongue::plan::Mapping,
}

/// Teeth darkened by the light a narrower opening lets in: the teeth photo
/// is taken with the mouth wide open (that is when teeth show), but in a
/// frame whose lips are closer together the teeth are in the lips' shadow.
/// The teeth's colour is scaled by `(opening / photo opening)^exponent`,
/// between `floor` and 1 (never brightened).
///
/// It is an option (`apply --teeth-shading`), not the default: the
/// measures prefer darker teeth partly as a hedge (dimmer teeth cost less
/// where they are misplaced, and the sharpness ratio falls with them), and
/// on a generator's output the photo's brightness looks right
/// (`docs/measurements.md`, "Teeth shading").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeethShading {
    /// How fast the light falls with the opening.
    pub exponent: f32,
    /// The least light (a slit).
    pub floor: f32,
}

impl Default for TeethShading {
    fn default() -> Self {
        TeethShading {
            exponent: TEETH_SHADING_EXPONENT,
            floor: TEETH_SHADING_FLOOR,
        }
    }
}

/// Default [`TeethShading::exponent`].
pub const TEETH_SHADING_EXPONENT: f32 = 0.5;
/// Default [`TeethShading::floor`].
pub const TEETH_SHADING_FLOOR: f32 = 0.85;

impl TeethShading {
    /// The light on the teeth (0..1, 1: as in the photo) in a frame whose
    /// inner-lip opening is `opening`, for a photo whose opening was
    /// `photo_opening` (both px at the working scale). An unknown photo
    /// opening (0) gives 1.
    #[must_use]
    pub fn light(&self, opening: f32, photo_opening: f32) -> f32 {
        if photo_opening <= 0.0 || !opening.is_finite() {
            return 1.0;
        }
        (opening.max(0.0) / photo_opening)
            .powf(self.exponent)
            .clamp(self.floor.clamp(0.0, 1.0), 1.0)
    }
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            geometry: MouthGeometry::default(),
            synthesis: SynthesisParams {
                search: default_search(),
                ..SynthesisParams::default()
            },
            poisson: PoissonOptions::default(),
            boundary_smoothing: Some(BoundarySmoothing::default()),
            ellipse_scale: ELLIPSE_SCALE,
            synthesis_of_blend: SYNTHESIS_OF_BLEND,
            cavity: Cavity::Shaded,
            teeth_shading: None,
            deflicker: Some(Deflicker::default()),
            lip_colour: true,
            inner_shade: true,
            teeth_kept: TEETH_KEPT,
            colour_normalised: true,
            native_detail: true,
            grow_opening: true,
            opening_display: crate::teeth::place::OPENING_DISPLAY,
            occlusal_shade: true,
            tongue_placed: true,
            tongue_lit: true,
            tongue_mapping: crate::tongue::plan::Mapping::Slots,
            lip_floor: super::lip_floor::LIP_FLOOR,
            lip_edge: LIP_EDGE,
            input_teeth: true,
        }
    }
}

/// The layers of one frame's inner mouth, in crop coordinates.
#[derive(Debug, Clone)]
pub struct MouthLayers {
    /// Tongue layer (None: no tongue this frame).
    pub tongue: Option<RgbaImage>,
    /// Upper teeth layer.
    pub upper_teeth: Option<RgbaImage>,
    /// Lower teeth layer.
    pub lower_teeth: Option<RgbaImage>,
    /// Whether the tongue tip goes in front of the lower teeth (/th/).
    pub tongue_over_lower_teeth: bool,
    /// Light on the teeth layers, 0..1 (1: their own colours; see
    /// [`TeethShading`]).
    pub teeth_light: f32,
    /// The footage's light on the teeth and tongue, per RGB channel
    /// (1: the photo's; see [`super::lighting`]).
    pub light: [f32; 3],
    /// The tongue source's own mean colour in full light (sRGB; see
    /// [`TongueSource::reference_colour`](super::tongue_source::TongueSource::reference_colour)).
    /// With [`RenderConfig::tongue_lit`], the tongue is relit so that this
    /// colour becomes the footage's lips' times [`TONGUE_OF_LIPS`]; None:
    /// it takes [`Self::light`] as the teeth do.
    pub tongue_reference: Option<[f32; 3]>,
    /// The person's lip thickness (see [`RenderConfig::lip_floor`]; None:
    /// unknown, the input's opening as it is).
    pub lips: Option<crate::face::LipThickness>,
    /// The input shows teeth of its own in this frame
    /// ([`input_upper_edge`](crate::teeth::place::input_upper_edge)): its
    /// opening's edge is then the input's, kept hard
    /// ([`RenderConfig::lip_edge`] is not applied).
    pub input_teeth: bool,
}

impl Default for MouthLayers {
    /// No tongue, no teeth, full light.
    fn default() -> Self {
        MouthLayers {
            tongue: None,
            upper_teeth: None,
            lower_teeth: None,
            tongue_over_lower_teeth: false,
            teeth_light: 1.0,
            light: [1.0; 3],
            tongue_reference: None,
            lips: None,
            input_teeth: false,
        }
    }
}

/// Time spent in each step of the render, summed over the frames rendered.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RenderTimes {
    /// Crop extraction and the layer composite.
    pub composite: std::time::Duration,
    /// Re-synthesis from the lip database.
    pub synthesis: std::time::Duration,
    /// Sampling back to the frame and the Poisson blend.
    pub blend: std::time::Duration,
}

/// Per-frame render state (buffers and temporal state reused frame to frame).
#[derive(Debug)]
pub struct FrameRenderer {
    times: RenderTimes,
    config: RenderConfig,
    resynth: Option<Resynthesizer>,
    blender: PoissonBlender,
    cavity_blender: PoissonBlender,
    crop: RgbImage,
    synth: RgbImage,
    /// The input crop before compositing (for the lip colour).
    input_crop: RgbImage,
    /// The crop as extracted from the frame, before anything is drawn
    /// ([`restore_detail`]).
    extracted: RgbImage,
    cavity: RgbImage,
    grey: RgbImage,
    depth: Vec<u32>,
    /// Scratch buffers of [`soften_lip_edge`].
    edge_band: GrayImage,
    edge_lips: RgbImage,
    /// The inner shade of the current frame ([`inner_shade_into`]).
    shade: Vec<f32>,
    /// The teeth's alpha drawn in the current frame's composite (and the
    /// tongue's, when it is kept).
    teeth_cover: Vec<u8>,
    /// The tongue's alpha drawn in the current frame's composite.
    tongue_cover: Vec<u8>,
    /// The tongue's light of the previous frame ([`TONGUE_LIGHT_SMOOTHING`]).
    tongue_light: Option<[f32; 3]>,
    /// The previous frame's re-synthesised crop (for [`Deflicker`]).
    previous: Option<RgbImage>,
    /// The lip database's colour statistics over a typical mouth region.
    lip_stats: Option<colourspace::ChannelStats>,
    /// The crop in the lip database's colours.
    normalised: RgbImage,
}

/// A real tongue's colour over its lips', per sRGB channel: what the part
/// of the tongue that is seen is relit to (`seen_mean`).
///
/// Measured on tongues inside talking mouths on video
/// (`examples/tongue_in_video.rs`, the frames where the evaluation's
/// tongue finder sees one; clips outside the tongue evaluation): (0.83,
/// 0.96, 1.10) on lp_d10_woman and (0.86, 0.84, 0.94) on
/// lp_d12_man_glasses; this is their mean, a luma of 0.90. Stuck out into
/// the light, tongues are brighter and bluer: (1.09, 1.16, 1.25) on
/// lp_d6_faces_tongue, and the flash-lit photos the built-in's surface is
/// learned from give (1.09, 1.13, 1.34) ([`crate::tongue::learn`]). Relit
/// to the photos' figure (held under the lips by [`TONGUE_MAX_OF_LIPS`]),
/// the seen tongue took its lips' colour and went unseen against them in
/// a narrow opening.
pub const TONGUE_OF_LIPS: [f32; 3] = [0.844, 0.901, 1.016];

/// The most a tongue's luma may be of its lips': a tongue lies in the
/// lips' shade and is never the brightest thing in the mouth's red.
pub const TONGUE_MAX_OF_LIPS: f32 = 0.95;

/// How fast the tongue's light follows the lips from frame to frame.
pub const TONGUE_LIGHT_SMOOTHING: f32 = 0.3;

/// The per-channel light that turns a tongue of mean colour `reference`
/// into one lit like lips of mean colour `lips` (both sRGB):
/// `lips * TONGUE_OF_LIPS`, its luma at most [`TONGUE_MAX_OF_LIPS`] of the
/// lips'.
#[must_use]
pub fn tongue_light(lips: [f32; 3], reference: [f32; 3]) -> [f32; 3] {
    let luma = super::lighting::luma;
    let mut target: [f32; 3] = std::array::from_fn(|k| lips[k] * TONGUE_OF_LIPS[k]);
    let most = TONGUE_MAX_OF_LIPS * luma(lips);
    let l = luma(target);
    if l > most && l > 0.0 {
        target = target.map(|v| v * most / l);
    }
    std::array::from_fn(|k| target[k] / reference[k].max(1.0))
}

/// `layer` over `dst` where `clip` allows, its colours scaled by `light`
/// per channel and by `shade` per pixel (when given, one value per pixel;
/// a warm shade, [`crate::teeth::shade::warm`]);
/// the alpha drawn is raised into `coverage` (when given).
fn over(
    dst: &mut RgbImage,
    layer: &RgbaImage,
    clip: &GrayImage,
    light: [f32; 3],
    shade: Option<&[f32]>,
    mut coverage: Option<&mut [u8]>,
) {
    let pixels = dst.pixels_mut().zip(layer.pixels()).zip(clip.pixels());
    for (i, ((d, s), c)) in pixels.enumerate() {
        let a = s.0[3] as u32 * c.0[0] as u32 / 255;
        if a == 0 {
            continue;
        }
        let sh = crate::teeth::shade::warm(shade.map_or(1.0, |m| m[i]));
        for (((dv, &sv), l), sh) in d.0.iter_mut().zip(&s.0[..3]).zip(light).zip(sh) {
            let v = (f32::from(sv) * l * sh).round().clamp(0.0, 255.0) as u32;
            *dv = ((*dv as u32 * (255 - a) + v * a + 127) / 255) as u8;
        }
        if let Some(cov) = coverage.as_deref_mut() {
            cov[i] = cov[i].max(a as u8);
        }
    }
}

/// The shade the lips and the mouth's sides cast on what lies inside the
/// inner lips, per pixel of a `w` x `h` crop whose inner-lip polygon is
/// `inner` (a soft mask) with mouth corners `corners` (crop px), at `scale`
/// times the working scale: `(1 - CORNER_SHADE t^2) (1 - LIP_SHADE
/// exp(-d / LIP_SHADE_REACH))`, `t` the distance from the mouth's centre
/// line over the half-width between the corners (0..1) and `d` the
/// distance into the opening from the inner lip. A narrow opening is all
/// near its lips, so it is darker as a whole, as real teeth in a slit are.
fn inner_shade_into(
    inner: &GrayImage,
    corners: (Point, Point),
    scale: f32,
    depth: &mut Vec<u32>,
    out: &mut Vec<f32>,
) {
    let (w, h) = inner.dimensions();
    let raw = inner.as_raw();
    depth_into(inner, depth);
    out.clear();
    out.resize((w * h) as usize, 1.0);
    let cx = 0.5 * (corners.0.x + corners.1.x);
    let half = (0.5 * (corners.1.x - corners.0.x).abs()).max(1.0);
    let reach = LIP_SHADE_REACH * scale.max(1e-3);
    for (i, o) in out.iter_mut().enumerate() {
        if raw[i] == 0 {
            continue;
        }
        let x = (i as u32 % w) as f32;
        let t = ((x - cx).abs() / half).min(1.0);
        // Chamfer units are 3 per px.
        let d = depth[i] as f32 / 3.0;
        *o = (1.0 - CORNER_SHADE * t * t) * (1.0 - LIP_SHADE * (-d / reach).exp());
    }
}

/// Each pixel's chamfer distance (3 per px) to the outside of the mask
/// `region` (pixels < 128), the image's edge counting as outside.
fn depth_into(region: &GrayImage, depth: &mut Vec<u32>) {
    let (w, h) = region.dimensions();
    let raw = region.as_raw();
    mask::chamfer_distance_into(w as usize, h as usize, |k| raw[k] < 128, true, depth);
}

/// Fades what is drawn inside the opening `inner` of `crop` into the lips
/// around it: a pixel `d` px into the opening (`d` from its centre to the
/// opening's edge, by the chamfer distances `depth`, 3 per px, to the
/// pixels outside) keeps `min(1, d / reach)` of its colour and takes the
/// rest from the lips, the pixels outside the opening carried in
/// ([`fill_from_outside`](super::lip_floor::fill_from_outside) into the
/// band, in `lips`). `band` and `lips` are scratch buffers.
fn soften_lip_edge(
    crop: &mut RgbImage,
    inner: &GrayImage,
    depth: &[u32],
    reach: f32,
    band: &mut GrayImage,
    lips: &mut RgbImage,
) {
    let (w, h) = crop.dimensions();
    if reach <= 0.0 || inner.dimensions() != (w, h) || depth.len() != (w * h) as usize {
        return;
    }
    let raw = inner.as_raw();
    let kept = |i: usize| ((depth[i] as f32 / 3.0 - 0.5) / reach).clamp(0.0, 1.0);
    if band.dimensions() != (w, h) {
        *band = GrayImage::new(w, h);
    }
    for (i, b) in band.iter_mut().enumerate() {
        *b = if raw[i] >= 128 && kept(i) < 1.0 {
            255
        } else {
            0
        };
    }
    lips.clone_from(crop);
    super::lip_floor::fill_from_outside(lips, band, |i| raw[i] < 128);
    let edge = band.as_raw();
    for (i, (p, l)) in crop.pixels_mut().zip(lips.pixels()).enumerate() {
        if edge[i] < 128 {
            continue;
        }
        let k = kept(i);
        for (c, &lc) in p.0.iter_mut().zip(&l.0) {
            *c = (f32::from(*c) * k + f32::from(lc) * (1.0 - k)).round() as u8;
        }
    }
}

/// Fewer seen tongue pixels than this (at the working scale) give too
/// uncertain a colour to relight the tongue from: it is then relit from
/// its source's own colour ([`MouthLayers::tongue_reference`]).
pub const TONGUE_SEEN_PIXELS: f32 = 40.0;

/// The mean colour the tongue layer `tongue` will show in the opening
/// `clip`, in front of nothing but behind the `covers` (the teeth layers it
/// lies behind), under the inner `shade`: each pixel weighted by how much
/// of it is seen. None when less than `least` pixels' worth is.
///
/// Real tongues inside talking mouths show their lips' colour times
/// [`TONGUE_OF_LIPS`] where they are seen (`examples/tongue_in_video.rs`),
/// whatever their pose; relit from its whole surface, the built-in's /e/
/// showed only its receding top between the teeth, at 0.6 of its lips'
/// luma, darker than the cavity around it.
fn seen_mean(
    tongue: &RgbaImage,
    clip: &GrayImage,
    covers: [Option<&RgbaImage>; 2],
    shade: Option<&[f32]>,
    least: f32,
) -> Option<[f32; 3]> {
    if tongue.dimensions() != clip.dimensions() {
        return None;
    }
    let covers = covers.map(|c| c.filter(|c| c.dimensions() == tongue.dimensions()));
    let mut sum = [0f64; 3];
    let mut weight = 0f64;
    for (i, (p, c)) in tongue.pixels().zip(clip.pixels()).enumerate() {
        let mut w = f64::from(p.0[3]) * f64::from(c.0[0]) / (255.0 * 255.0);
        if w <= 0.0 {
            continue;
        }
        for cover in covers.iter().flatten() {
            if let Some(q) = cover.as_raw().get(4 * i + 3) {
                w *= 1.0 - f64::from(*q) / 255.0;
            }
        }
        let sh = crate::teeth::shade::warm(shade.map_or(1.0, |m| m[i]));
        for k in 0..3 {
            sum[k] += w * f64::from(p.0[k]) * f64::from(sh[k]);
        }
        weight += w;
    }
    (weight >= f64::from(least)).then(|| sum.map(|v| (v / weight) as f32))
}

/// The tongue layer with every pixel below the lower teeth's top edge made
/// transparent, column by column where the lower teeth show.
///
/// The tongue lies behind the lower teeth, and below their edge are their
/// crowns and the gum in front of it: a tongue seen there, under a short
/// lower row, read as a purple crescent along the lower lip. Where the
/// lower lip hides the lower teeth (a column without them) the tongue may
/// show down to the lip, as in a wide-open mouth.
fn behind_lower_teeth(tongue: &RgbaImage, lower: Option<&RgbaImage>) -> RgbaImage {
    let mut out = tongue.clone();
    let Some(lower) = lower.filter(|l| l.dimensions() == tongue.dimensions()) else {
        return out;
    };
    let (w, h) = tongue.dimensions();
    for x in 0..w {
        if let Some(top) = (0..h).find(|&y| lower.get_pixel(x, y).0[3] >= 128) {
            for y in top..h {
                out.get_pixel_mut(x, y).0[3] = 0;
            }
        }
    }
    out
}

/// Blends the flat colour `c` over `dst` with `clip` as its alpha.
fn fill_under(dst: &mut RgbImage, c: Rgb<u8>, clip: &GrayImage) {
    for (d, m) in dst.pixels_mut().zip(clip.pixels()) {
        let a = m.0[0] as u32;
        if a == 0 {
            continue;
        }
        for k in 0..3 {
            d.0[k] = ((d.0[k] as u32 * (255 - a) + c.0[k] as u32 * a + 127) / 255) as u8;
        }
    }
}

/// The share of the lip-to-inside colour difference within which a pixel
/// between the inner and the outer lip still counts as the input's empty
/// inside (see [`RenderConfig::grow_opening`]).
pub const OPENING_TOLERANCE: f32 = 0.45;

/// Share of the lips band (between the inner and the outer lip polygon)
/// that looks like the inside beyond which the band counts as filled by
/// the inside ([`opening_mask`]).
const BAND_FILLED: f32 = 0.4;

/// Luma of an inside, relative to its lips', below which it is an empty,
/// dark mouth ([`opening_mask`]).
const DARK_INSIDE: f32 = 0.5;

/// The input's opening in a crop: the inner-lip polygon, grown over the
/// pixels connected to it, inside the outer lip, that have the colour of
/// the inside rather than of the lips.
///
/// A poor animation's dark mouth, a generator's blurred one or a mouth
/// emptied for the evaluation often reaches past the landmarks' inner lip
/// (dlib puts the inner lip a few px inside the dark area's edge). The
/// teeth and cavity clipped by the polygon then leave a ring of the
/// input's flat dark between them and the lips, a thick outline no real
/// mouth has. The inside's colour is the median inside the polygon, the
/// lips' the median of the band between the two polygons (of its pixels
/// unlike the inside where a dark inside fills much of it); a pixel joins
/// when it is closer to the inside's colour than [`OPENING_TOLERANCE`]
/// of the two's difference, so a dark mouth grows over dark pixels only
/// and a mouth whose inside looks like its lips does not grow.
fn opening_mask(crop: &RgbImage, inner: &GrayImage, outer: &GrayImage) -> GrayImage {
    let (w, h) = crop.dimensions();
    let median = |m: &dyn Fn(usize) -> bool| -> Option<[f32; 3]> {
        let mut ch: [Vec<u8>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for (i, p) in crop.pixels().enumerate() {
            if m(i) {
                for (c, &v) in ch.iter_mut().zip(&p.0) {
                    c.push(v);
                }
            }
        }
        if ch[0].len() < 8 {
            return None;
        }
        let mut out = [0f32; 3];
        for (o, v) in out.iter_mut().zip(ch.iter_mut()) {
            v.sort_unstable();
            *o = f32::from(v[v.len() / 2]);
        }
        Some(out)
    };
    let (ir, or) = (inner.as_raw(), outer.as_raw());
    let mut grown = inner.clone();
    let dist =
        |p: &[u8; 3], c: &[f32; 3]| -> f32 { (0..3).map(|k| (f32::from(p[k]) - c[k]).abs()).sum() };
    let band = |i: usize| or[i] >= 128 && ir[i] < 128;
    let Some(inside) = median(&|i| ir[i] >= 128) else {
        return grown;
    };
    // The band is the lips only where the landmarks found them: an inside
    // that reaches past the inner lip can fill most of it, and its median
    // is then the inside's own colour. Then the lips are the band's pixels
    // unlike the inside: those at least half as far from it as the band's
    // far end (its 90th percentile). Where such pixels are most of the
    // band, the band is the lips, shading and all.
    let raw = crop.as_raw();
    let far_of = |i: usize| dist(&[raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]], &inside);
    let mut far: Vec<f32> = (0..ir.len()).filter(|&i| band(i)).map(far_of).collect();
    if far.len() < 8 {
        return grown;
    }
    far.sort_unstable_by(f32::total_cmp);
    let cut = 0.5 * far[(far.len() - 1) * 9 / 10];
    let inside_like = far.partition_point(|&d| d < cut) as f32 / far.len() as f32;
    let (Some(all), Some(unlike)) = (median(&band), median(&|i| band(i) && far_of(i) >= cut))
    else {
        return grown;
    };
    let luma = super::lighting::luma;
    // Only a dark inside (an empty mouth) is taken to fill the band: a
    // real mouth's teeth and tongue can look like its lips' shading.
    let lips = if inside_like > BAND_FILLED && luma(inside) < DARK_INSIDE * luma(unlike) {
        unlike
    } else {
        all
    };
    let contrast = dist(&inside.map(|v| v.round() as u8), &lips);
    if contrast < 30.0 {
        return grown;
    }
    let tol = OPENING_TOLERANCE * contrast;
    // Flood from the polygon over inside-coloured pixels within the outer lip.
    let mut stack: Vec<(u32, u32)> = inner
        .enumerate_pixels()
        .filter(|(_, _, v)| v.0[0] >= 128)
        .map(|(x, y, _)| (x, y))
        .collect();
    while let Some((x, y)) = stack.pop() {
        for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
            let (nx, ny) = (x as i32 + dx, y as i32 + dy);
            if nx < 0 || ny < 0 || nx >= w as i32 || ny >= h as i32 {
                continue;
            }
            let (nx, ny) = (nx as u32, ny as u32);
            let i = (ny * w + nx) as usize;
            if grown.as_raw()[i] >= 128 || or[i] < 128 {
                continue;
            }
            let p = crop.get_pixel(nx, ny).0;
            if dist(&p, &inside) <= tol && dist(&p, &inside) < dist(&p, &lips) {
                grown.put_pixel(nx, ny, image::Luma([255]));
                stack.push((nx, ny));
            }
        }
    }
    grown
}

/// How much of the re-generated mouth a frame whose inner-lip opening is
/// `opening` (px at the working scale) gets: 0 below [`CLOSED_MOUTH`]'s
/// first value, 1 from its second, smooth in between.
#[must_use]
pub fn open_weight(opening: f32) -> f32 {
    let (a, b) = CLOSED_MOUTH;
    if !opening.is_finite() {
        return 1.0;
    }
    let t = ((opening - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The composited teeth put back over the re-synthesised crop `synth`:
/// each pixel moves toward `composited` by `keep` times the teeth's alpha
/// there (`cover`, one value per pixel).
fn keep_teeth(synth: &mut RgbImage, composited: &RgbImage, cover: &[u8], keep: f32) {
    let k = (keep.clamp(0.0, 1.0) * 256.0).round() as u32;
    for ((s, c), &a) in synth.pixels_mut().zip(composited.pixels()).zip(cover) {
        if a == 0 {
            continue;
        }
        let w = (u32::from(a) * k) >> 8;
        for ch in 0..3 {
            let (sv, cv) = (u32::from(s.0[ch]), u32::from(c.0[ch]));
            s.0[ch] = ((sv * (255 - w) + cv * w + 127) / 255) as u8;
        }
    }
}

/// `frame` moved back toward `before` (the same frame's pixels at `at`
/// before the blend) so that only `weight` of the change stays.
fn mix_back(frame: &mut RgbImage, before: &RgbImage, at: (u32, u32), weight: f32) {
    let w = weight.clamp(0.0, 1.0);
    for (x, y, b) in before.enumerate_pixels() {
        let (fx, fy) = (at.0 + x, at.1 + y);
        if fx >= frame.width() || fy >= frame.height() {
            continue;
        }
        let p = frame.get_pixel_mut(fx, fy);
        for k in 0..3 {
            let (o, n) = (f32::from(b.0[k]), f32::from(p.0[k]));
            p.0[k] = (o + w * (n - o)).round().clamp(0.0, 255.0) as u8;
        }
    }
}

impl FrameRenderer {
    /// A renderer; `lips` is the lip database (None: no re-synthesis, the
    /// composited crop is blended as it is).
    pub fn new(config: RenderConfig, lips: Option<Arc<LipCrops>>) -> Result<Self> {
        if let Some(d) = &config.deflicker {
            d.validate()?;
        }
        let lip_stats = lips.as_ref().and_then(|db| {
            let (w, h) = (db.width() as u32, db.height() as u32);
            let (fw, fh) = (w as f32, h as f32);
            let typical = mask::ellipse(
                w,
                h,
                Point::new((fw - 1.0) / 2.0, (fh - 1.0) / 2.0),
                PREBUILT_MOUTH.0 * fw,
                PREBUILT_MOUTH.1 * fh,
            );
            colourspace::database_stats(db, &typical)
        });
        let resynth = match lips {
            Some(db) => Some(Resynthesizer::new(db, config.synthesis)?),
            None => None,
        };
        let blender = PoissonBlender::new(config.poisson, config.boundary_smoothing)?;
        let config_poisson = config.poisson;
        Ok(FrameRenderer {
            times: RenderTimes::default(),
            config,
            resynth,
            blender,
            cavity_blender: PoissonBlender::new(config_poisson, None)?,
            crop: RgbImage::new(1, 1),
            synth: RgbImage::new(1, 1),
            input_crop: RgbImage::new(1, 1),
            extracted: RgbImage::new(1, 1),
            cavity: RgbImage::new(1, 1),
            grey: RgbImage::new(1, 1),
            depth: Vec::new(),
            edge_band: GrayImage::new(1, 1),
            edge_lips: RgbImage::new(1, 1),
            shade: Vec::new(),
            teeth_cover: Vec::new(),
            tongue_cover: Vec::new(),
            tongue_light: None,
            previous: None,
            lip_stats,
            normalised: RgbImage::new(1, 1),
        })
    }

    /// The lip database it re-synthesises from (None: no re-synthesis).
    #[must_use]
    pub fn lips(&self) -> Option<&Arc<LipCrops>> {
        self.resynth.as_ref().map(Resynthesizer::database)
    }

    /// Time spent so far in each step.
    #[must_use]
    pub fn times(&self) -> RenderTimes {
        self.times
    }

    /// Forgets temporal state (after a cut or a frame without a face).
    pub fn reset(&mut self) {
        if let Some(r) = &mut self.resynth {
            r.reset();
        }
        self.blender.reset();
        self.previous = None;
        self.tongue_light = None;
    }

    /// Draws [`Cavity::Shaded`] into the crop under the soft `inner` mask.
    fn shaded_cavity(&mut self, inner_full: &GrayImage) -> Result<()> {
        // Work on the inner polygon's bounding box grown by the reach and a
        // boundary pixel: the harmonic fill depends only on the region and
        // the pixels around it, and the box is a tenth of the crop.
        let (fw, fh) = inner_full.dimensions();
        let Some((x0, y0, x1, y1)) = mask::bounds(inner_full, |v| v > 0) else {
            return Ok(());
        };
        let m = CAVITY_REACH as u32 + 2;
        let (x0, y0) = (x0.saturating_sub(m), y0.saturating_sub(m));
        let (x1, y1) = ((x1 + m).min(fw - 1), (y1 + m).min(fh - 1));
        let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
        let inner = image::imageops::crop_imm(inner_full, x0, y0, w, h).to_image();
        let region = mask::morph(&inner, CAVITY_REACH);
        if mask::count(&region) == (w * h) as usize {
            return Ok(());
        }
        self.cavity = image::imageops::crop_imm(&self.crop, x0, y0, w, h).to_image();
        if self.grey.dimensions() != (w, h) {
            self.grey = RgbImage::from_pixel(w, h, Rgb([128, 128, 128]));
        }
        // Zero guidance gradient: the harmonic fill of the region.
        self.cavity_blender.reset();
        self.cavity_blender
            .blend_into(&mut self.cavity, &self.grey, (0, 0), &region)?;
        // Each pixel's chamfer distance to the region's outside (the
        // image's edge counting as outside), 3 units per px.
        depth_into(&region, &mut self.depth);
        // Each column's top and bottom of the opening, for the profile.
        let mut span = vec![(u32::MAX, 0u32); w as usize];
        for (x, y, p) in inner.enumerate_pixels() {
            if p.0[0] >= 128 {
                let s = &mut span[x as usize];
                *s = (s.0.min(y), s.1.max(y));
            }
        }
        // The ring outside the opening keeps the lips' colour at its edge.
        let ring = 3.0 * (CAVITY_REACH as f32 + 1.0);
        // The whole region is replaced, not only the inner-lip polygon: the
        // landmarks of a poor animation's dark mouth (or of an emptied
        // real one) often sit inside the dark area's edge, and a dark ring
        // left between the fill and the lips reads as a thick lip line.
        for (i, (c, mk)) in self.cavity.pixels().zip(inner.pixels()).enumerate() {
            let a = if self.depth[i] > 0 {
                1.0
            } else {
                mk.0[0] as f32 / 255.0
            };
            if a == 0.0 {
                continue;
            }
            let (x, y) = (x0 + (i as u32 % w), y0 + (i as u32 / w));
            let d = self.crop.get_pixel_mut(x, y);
            let (top, bottom) = span[(i as u32 % w) as usize];
            let t = if top > bottom {
                0.5
            } else {
                ((i as u32 / w) as f32 - top as f32 + 0.5) / ((bottom - top) as f32 + 1.0)
            };
            let profile = cavity_profile(t);
            let reach = (self.depth[i] as f32 / ring).min(1.0);
            for ((dv, &cv), pk) in d.0.iter_mut().zip(&c.0).zip(profile) {
                let v = f32::from(cv) * (1.0 - (1.0 - pk) * reach);
                *dv = (f32::from(*dv) * (1.0 - a) + v * a)
                    .round()
                    .clamp(0.0, 255.0) as u8;
            }
        }
        Ok(())
    }

    /// Its settings.
    #[must_use]
    pub fn config(&self) -> &RenderConfig {
        &self.config
    }

    /// The mouth crop of `lm`.
    #[must_use]
    pub fn crop_of(&self, lm: &Landmarks) -> MouthCrop {
        MouthCrop::new(lm, self.config.geometry)
    }

    /// Prepares the re-synthesis's search structures for the region a
    /// typical mouth covers in the crop ([`PREBUILT_MOUTH`]), until `stop`
    /// is set (what the first frames would otherwise wait for). Returns the
    /// index cells built.
    pub fn prebuild_search(&self, stop: &std::sync::atomic::AtomicBool) -> usize {
        let Some(r) = &self.resynth else {
            return 0;
        };
        let g = self.config.geometry;
        let (w, h) = (g.width as f32, g.height as f32);
        r.prebuild_around(
            ((w - 1.0) / 2.0, (h - 1.0) / 2.0),
            (PREBUILT_MOUTH.0 * w, PREBUILT_MOUTH.1 * h),
            stop,
        )
    }

    /// Renders one frame in place. Returns the composited crop before
    /// re-synthesis and after it (for debugging output).
    pub fn render(
        &mut self,
        frame: &mut RgbImage,
        lm: &Landmarks,
        layers: &MouthLayers,
    ) -> Result<(RgbImage, RgbImage)> {
        let t0 = std::time::Instant::now();
        let crop = self.crop_of(lm);
        crop.extract_into(frame, &mut self.crop);
        let lmc = crop.landmarks_in_crop(lm);
        let scale = self.config.geometry.inter_eye / crate::face::mouth::WORKING_INTER_EYE;
        let open = open_weight(crate::teeth::place::normalized_opening(lm));
        if open == 0.0 {
            // A closed mouth: the frame stays as it is, and the next open
            // one starts afresh.
            self.reset();
            self.times.composite += t0.elapsed();
            return Ok((self.crop.clone(), self.crop.clone()));
        }
        let (cw, ch) = self.crop.dimensions();
        if self.config.native_detail {
            self.extracted.clone_from(&self.crop);
        }
        // 1. The inner mouth in depth order, clipped by the input's opening.
        let polygon = mask::polygon(cw, ch, &lmc.inner_lip());
        let outer = mask::polygon(cw, ch, &lmc.outer_lip());
        let mut inner = if self.config.grow_opening {
            opening_mask(&self.crop, &polygon, &outer)
        } else {
            polygon
        };
        if self.config.lip_floor > 0.0 {
            // The lips keep the person's thickness: what the opening would
            // take of them becomes lip again.
            let own =
                crate::face::LipThickness::of_crop_landmarks(&lmc, self.config.geometry.inter_eye);
            let lips = super::lip_floor::kept_thickness(layers.lips, own, self.config.lip_floor);
            let allowed = super::lip_floor::allowed_opening(cw, ch, &lmc, &lips, scale, 1.0);
            let mut band = GrayImage::new(cw, ch);
            let mut cut = false;
            for ((b, m), a) in band.iter_mut().zip(inner.iter_mut()).zip(allowed.iter()) {
                if *m >= 128 && *a < 128 {
                    *b = 255;
                    *m = 0;
                    cut = true;
                }
            }
            if cut {
                let opening = inner.as_raw();
                super::lip_floor::fill_from_outside(&mut self.crop, &band, |i| opening[i] < 128);
            }
        }
        if self.config.lip_colour && self.resynth.is_some() {
            self.input_crop.clone_from(&self.crop);
        }
        match self.config.cavity {
            Cavity::Flat(c) => fill_under(&mut self.crop, c, &inner),
            Cavity::Shaded => self.shaded_cavity(&inner)?,
        }
        let shaded = self.config.inner_shade;
        if shaded {
            inner_shade_into(
                &inner,
                (
                    lmc.get(crate::face::idx::MOUTH_CORNER_L),
                    lmc.get(crate::face::idx::MOUTH_CORNER_R),
                ),
                scale,
                &mut self.depth,
                &mut self.shade,
            );
        }
        self.teeth_cover.clear();
        self.teeth_cover.resize((cw * ch) as usize, 0);
        let shade = shaded.then_some(self.shade.as_slice());
        let teeth_light = layers.light.map(|v| v * layers.teeth_light);
        let draw = |img: &mut RgbImage,
                    l: Option<&RgbaImage>,
                    light: [f32; 3],
                    cover: Option<&mut [u8]>| {
            if let Some(l) = l {
                if l.dimensions() == (cw, ch) {
                    over(img, l, &inner, light, shade, cover);
                }
            }
        };
        let lit = self.config.tongue_lit && layers.tongue.is_some();
        // The tongue as it will show: behind the lower teeth but for /th/.
        let tongue: Option<std::borrow::Cow<'_, RgbaImage>> = layers.tongue.as_ref().map(|t| {
            if layers.tongue_over_lower_teeth {
                std::borrow::Cow::Borrowed(t)
            } else {
                std::borrow::Cow::Owned(behind_lower_teeth(t, layers.lower_teeth.as_ref()))
            }
        });
        // Relit from what of it will be seen, else from the source's own
        // colour; a reference with no colour (a fully transparent source)
        // cannot be relit from: the tongue then takes the teeth's light.
        let seen = tongue.as_ref().filter(|_| lit).and_then(|t| {
            let lower = (!layers.tongue_over_lower_teeth)
                .then_some(layers.lower_teeth.as_ref())
                .flatten();
            seen_mean(
                t,
                &inner,
                [layers.upper_teeth.as_ref(), lower],
                shade,
                TONGUE_SEEN_PIXELS * scale * scale,
            )
        });
        let reference = seen
            .or(layers.tongue_reference)
            .filter(|r| lit && r.iter().sum::<f32>() >= 3.0);
        let tongue_light = match reference {
            Some(reference) => {
                let lips = colourspace::stats_where(&self.crop, |i| {
                    outer.as_raw()[i] >= 128 && inner.as_raw()[i] < 128
                })
                .map(|s| s.mean);
                let light = lips.map_or(layers.light, |l| tongue_light(l, reference));
                let smoothed = match self.tongue_light {
                    Some(p) => {
                        std::array::from_fn(|k| p[k] + TONGUE_LIGHT_SMOOTHING * (light[k] - p[k]))
                    }
                    None => light,
                };
                self.tongue_light = Some(smoothed);
                smoothed
            }
            None => layers.light,
        };
        let cover = &mut self.teeth_cover;
        let tongue_cover = &mut self.tongue_cover;
        tongue_cover.clear();
        tongue_cover.resize((cw * ch) as usize, 0);
        // The upper incisors stand in front of the lower ones.
        let teeth = |img: &mut RgbImage, cover: &mut [u8]| {
            draw(
                img,
                layers.lower_teeth.as_ref(),
                teeth_light,
                Some(&mut *cover),
            );
            draw(img, layers.upper_teeth.as_ref(), teeth_light, Some(cover));
        };
        if layers.tongue_over_lower_teeth {
            teeth(&mut self.crop, cover);
            draw(
                &mut self.crop,
                tongue.as_deref(),
                tongue_light,
                Some(tongue_cover),
            );
            // The tongue covers the lower teeth it lies over.
            if let Some(t) = &layers.tongue {
                for (c, p) in cover.iter_mut().zip(t.pixels()) {
                    *c = ((u32::from(*c) * (255 - u32::from(p.0[3]))) / 255) as u8;
                }
            }
        } else {
            draw(
                &mut self.crop,
                tongue.as_deref(),
                tongue_light,
                Some(tongue_cover),
            );
            teeth(&mut self.crop, cover);
        }
        if lit {
            // Re-synthesis keeps the tongue as it keeps the teeth: the lip
            // database has no tongue to match it with, and paints it over.
            for (c, &t) in cover.iter_mut().zip(tongue_cover.iter()) {
                *c = (*c).max(t);
            }
        }
        // Teeth the input shows of its own meet its lips as the input
        // draws them: no edge is guessed there.
        if self.config.lip_edge > 0.0 && !layers.input_teeth {
            // The inner shade has already measured the opening's depths.
            if !shaded {
                depth_into(&inner, &mut self.depth);
            }
            soften_lip_edge(
                &mut self.crop,
                &inner,
                &self.depth,
                self.config.lip_edge * scale,
                &mut self.edge_band,
                &mut self.edge_lips,
            );
        }
        let composited = self.crop.clone();
        let t1 = std::time::Instant::now();
        self.times.composite += t1 - t0;
        // 2. Re-synthesis of the mouth (lips and inside) from the lip database.
        let (ec, erx, ery) = mouth_ellipse(&lmc, self.config.ellipse_scale, 6.0);
        // Re-synthesise a smaller ellipse than the blend's, so that the
        // Poisson boundary and the gradients near it are the frame's own:
        // the blend then has no seam where the synthesised texture ends.
        let s = self.config.synthesis_of_blend;
        let inside = mask::ellipse(cw, ch, ec, erx * s, ery * s);
        if let Some(r) = &mut self.resynth {
            let keep = GrayImage::from_fn(cw, ch, |x, y| {
                image::Luma([255 - inside.get_pixel(x, y).0[0]])
            });
            // In the database's colours ([`super::colourspace`]).
            let map = self
                .lip_stats
                .filter(|_| self.config.colour_normalised)
                .and_then(|d| colourspace::stats_in(&self.crop, &inside).map(|f| (f, d)))
                .map(|(f, d)| colourspace::transfer(&f, &d));
            let source = match &map {
                Some(m) => {
                    self.normalised.clone_from(&self.crop);
                    colourspace::apply_map(&mut self.normalised, m);
                    &self.normalised
                }
                None => &self.crop,
            };
            r.resynthesize_into(source, Some(&keep), &mut self.synth)?;
            if let Some(m) = &map {
                colourspace::apply_map(&mut self.synth, &colourspace::inverse(m));
            }
            if self.config.lip_colour {
                super::lipcolour::match_lip_colour(
                    &self.input_crop,
                    &mut self.synth,
                    &outer,
                    &inner,
                    &inside,
                );
                super::lipcolour::keep_input_colour(
                    &self.input_crop,
                    &mut self.synth,
                    &inner,
                    &inside,
                );
            }
            let keep = self.config.teeth_kept;
            if keep > 0.0 {
                keep_teeth(&mut self.synth, &composited, &self.teeth_cover, keep);
            }
        } else {
            self.synth.clone_from(&self.crop);
        }
        if let Some(d) = self.config.deflicker {
            if let Some(prev) = &self.previous {
                d.apply(&mut self.synth, prev, &inside);
            }
            self.previous
                .get_or_insert_with(|| RgbImage::new(1, 1))
                .clone_from(&self.synth);
        }
        let t2 = std::time::Instant::now();
        self.times.synthesis += t2 - t1;
        // 3. Back into the frame: sample the crop over the ellipse's
        //    bounding box in frame coordinates, then Poisson-blend it.
        let to_frame = crop.to_frame();
        let corners = [
            Point::new(ec.x - erx, ec.y - ery),
            Point::new(ec.x + erx, ec.y - ery),
            Point::new(ec.x + erx, ec.y + ery),
            Point::new(ec.x - erx, ec.y + ery),
        ]
        .map(|p| to_frame.apply(p));
        let bx0 = corners.iter().map(|p| p.x).fold(f32::MAX, f32::min).floor() as i32 - 1;
        let by0 = corners.iter().map(|p| p.y).fold(f32::MAX, f32::min).floor() as i32 - 1;
        let bx1 = corners.iter().map(|p| p.x).fold(f32::MIN, f32::max).ceil() as i32 + 1;
        let by1 = corners.iter().map(|p| p.y).fold(f32::MIN, f32::max).ceil() as i32 + 1;
        let (bw, bh) = ((bx1 - bx0 + 1).max(1) as u32, (by1 - by0 + 1).max(1) as u32);
        let mut source = RgbImage::new(bw, bh);
        let mut region = GrayImage::new(bw, bh);
        let shift = crate::raster::warp::Similarity {
            tx: bx0 as f32,
            ty: by0 as f32,
            ..crate::raster::warp::Similarity::IDENTITY
        };
        let box_to_crop = crop.to_crop.compose(&shift);
        crate::raster::warp::warp_cubic_into(&self.synth, &mut source, &box_to_crop);
        if self.config.native_detail {
            let mut resampled = RgbImage::new(bw, bh);
            crate::raster::warp::warp_cubic_into(&self.extracted, &mut resampled, &box_to_crop);
            restore_detail(&mut source, &resampled, frame, (bx0, by0));
        }
        for (x, y, m) in region.enumerate_pixels_mut() {
            let q = box_to_crop.apply(Point::new(x as f32, y as f32));
            let (u, v) = ((q.x - ec.x) / erx, (q.y - ec.y) / ery);
            m.0[0] = if u * u + v * v <= 1.0 { 255 } else { 0 };
        }
        if open < 1.0 {
            // Nearly closed: the input's pixels mixed back in.
            let at = (bx0.max(0) as u32, by0.max(0) as u32);
            let before = image::imageops::crop_imm(&*frame, at.0, at.1, bw, bh).to_image();
            self.blender
                .blend_into(frame, &source, (bx0, by0), &region)?;
            mix_back(frame, &before, at, open);
        } else {
            self.blender
                .blend_into(frame, &source, (bx0, by0), &region)?;
        }
        self.times.blend += t2.elapsed();
        Ok((composited, self.synth.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured frame, its box resampled through a crop at 0.9 of its
    /// size and back (what the renderer writes back), and the output of a
    /// filter that changed the box's left half only.
    fn detail_case() -> (RgbImage, RgbImage, RgbImage) {
        use crate::raster::warp::{warp_into, Similarity};
        let frame = RgbImage::from_fn(60, 40, |x, y| {
            let v = 100 + ((x * 37 + y * 91) % 23) as u8 + 20 * ((x / 3 + y / 2) % 2) as u8;
            Rgb([v, v / 2, v / 3])
        });
        let to_frame = Similarity::about(
            Point::new(30.0, 20.0),
            0.0,
            1.0 / 0.9,
            Point::new(30.0, 20.0),
        );
        let mut crop = RgbImage::new(60, 40);
        warp_into(&frame, &mut crop, &to_frame);
        let mut resampled = RgbImage::new(60, 40);
        warp_into(&crop, &mut resampled, &to_frame.inverse());
        let mut output = resampled.clone();
        for (x, _, p) in output.enumerate_pixels_mut() {
            if x < 30 {
                *p = Rgb([230, 220, 200]);
            }
        }
        (frame, resampled, output)
    }

    #[test]
    fn the_frame_keeps_its_own_detail_where_the_output_keeps_the_input() {
        let (frame, resampled, output) = detail_case();
        let lost: u32 = (35..60)
            .flat_map(|x| (0..40).map(move |y| (x, y)))
            .map(|(x, y)| {
                u32::from(frame.get_pixel(x, y).0[0].abs_diff(resampled.get_pixel(x, y).0[0]))
            })
            .sum();
        // The round trip alone blurs the texture...
        assert!(lost > 25 * 40, "{lost}");
        let mut restored = output.clone();
        restore_detail(&mut restored, &resampled, &frame, (0, 0));
        for y in 0..40 {
            for x in 0..60 {
                let (r, f) = (restored.get_pixel(x, y), frame.get_pixel(x, y));
                if x >= 35 {
                    // ...and the unchanged half comes back as the frame.
                    assert_eq!(r, f, "({x}, {y})");
                } else if x < 28 {
                    // The new half takes nothing of the input's texture.
                    assert_eq!(r, output.get_pixel(x, y), "({x}, {y})");
                }
            }
        }
        // Shifted by a box offset, the same.
        let mut shifted = RgbImage::new(50, 40);
        image::imageops::replace(
            &mut shifted,
            &image::imageops::crop_imm(&output, 10, 0, 50, 40).to_image(),
            0,
            0,
        );
        let r10 = image::imageops::crop_imm(&resampled, 10, 0, 50, 40).to_image();
        restore_detail(&mut shifted, &r10, &frame, (10, 0));
        assert_eq!(shifted.get_pixel(40, 7), frame.get_pixel(50, 7));
    }

    #[test]
    fn the_tongue_is_lit_like_the_lips_and_never_brighter() {
        let luma = |c: [f32; 3]| 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
        for lips in [
            [120.0, 70.0, 75.0],
            [200.0, 150.0, 150.0],
            [60.0, 60.0, 110.0],
        ] {
            let reference = [150.0, 100.0, 105.0];
            let l = tongue_light(lips, reference);
            let lit: [f32; 3] = std::array::from_fn(|k| reference[k] * l[k]);
            assert!(
                luma(lit) <= TONGUE_MAX_OF_LIPS * luma(lips) + 1e-3,
                "{lit:?} vs {lips:?}"
            );
            // Bluer than the lips, as real tongues are.
            assert!(lit[2] / lit[0] > lips[2] / lips[0]);
        }
        // A bright tongue source in dim footage is darkened, a dark one in
        // bright footage brightened.
        assert!(tongue_light([80.0, 50.0, 50.0], [200.0, 150.0, 150.0])[0] < 1.0);
        assert!(tongue_light([220.0, 160.0, 160.0], [80.0, 50.0, 50.0])[0] > 1.0);
    }

    #[test]
    fn teeth_light_falls_with_the_opening_between_floor_and_one() {
        let s = TeethShading::default();
        assert_eq!(s.light(30.0, 30.0), 1.0);
        assert_eq!(s.light(45.0, 30.0), 1.0, "never brightened");
        assert_eq!(s.light(0.0, 30.0), s.floor);
        assert_eq!(s.light(10.0, 0.0), 1.0, "unknown photo opening");
        let (a, b) = (s.light(24.0, 30.0), s.light(28.0, 30.0));
        assert!(s.floor < a && a < b && b < 1.0, "{a} {b}");
        assert!((b - (28.0f32 / 30.0).powf(s.exponent)).abs() < 1e-6);
    }

    /// A face with eyes 110 px apart and lips about (256, 300), the inner
    /// lips `opening` px apart.
    fn face(opening: f32) -> Landmarks {
        let mut p = [Point::new(256.0, 250.0); crate::face::LANDMARK_COUNT];
        p[36..42].fill(Point::new(201.0, 200.0));
        p[42..48].fill(Point::new(311.0, 200.0));
        for (k, q) in p.iter_mut().enumerate().take(17) {
            *q = Point::new(
                150.0 + 13.0 * k as f32,
                380.0 - (k as f32 - 8.0).abs() * 8.0,
            );
        }
        p[crate::face::idx::NOSE_TIP] = Point::new(256.0, 260.0);
        for i in 0..12 {
            let a = i as f32 / 12.0 * std::f32::consts::TAU;
            p[48 + i] = Point::new(256.0 - 45.0 * a.cos(), 300.0 - 18.0 * a.sin());
        }
        for i in 0..8 {
            let a = i as f32 / 8.0 * std::f32::consts::TAU;
            p[60 + i] = Point::new(256.0 - 38.0 * a.cos(), 300.0 - opening / 2.0 * a.sin());
        }
        Landmarks(p)
    }

    #[test]
    fn a_frame_that_cannot_be_rendered_passes_through_and_the_next_renders() {
        use crate::pipeline::filter::MouthFilter;
        use crate::pipeline::tongue_source::TongueSource;
        let renderer = FrameRenderer::new(RenderConfig::default(), None).unwrap();
        let tongue = TongueSource::builtin(Default::default()).unwrap();
        let mut filter = MouthFilter::new(renderer, None, None, tongue);
        // A frame no larger than the mouth: the blend ellipse covers all of
        // it, so there is no boundary to blend from.
        let mut tiny_lm = face(20.0);
        for p in &mut tiny_lm.0 {
            *p = Point::new(p.x - 226.0, p.y - 285.0);
        }
        let tiny = RgbImage::from_pixel(60, 30, Rgb([90, 60, 50]));
        let mut out = tiny.clone();
        let outcome = filter.frame(&mut out, 0, &tiny_lm).unwrap();
        let why = outcome.failed.expect("the frame failed");
        assert!(why.contains("Poisson region"), "{why}");
        assert!(out == tiny, "a failed frame passes through as it was");
        let frame = RgbImage::from_fn(512, 512, |x, y| Rgb([(x % 200) as u8, (y % 180) as u8, 40]));
        let mut next = frame.clone();
        let outcome = filter.frame(&mut next, 1, &face(20.0)).unwrap();
        assert!(outcome.failed.is_none());
        assert!(next != frame, "the next frame is rendered");
    }

    /// A 512x512 frame of `lm`'s face: dark where `dark` is set, lip
    /// (170, 90, 95) elsewhere inside the outer lip, skin outside.
    fn dark_mouth_frame(lm: &Landmarks, dark: &GrayImage) -> RgbImage {
        let outer = mask::polygon(512, 512, &lm.outer_lip());
        RgbImage::from_fn(512, 512, |x, y| {
            if dark.get_pixel(x, y).0[0] >= 128 {
                Rgb([40, 20, 22])
            } else if outer.get_pixel(x, y).0[0] >= 128 {
                Rgb([170, 90, 95])
            } else {
                Rgb([200, 150, 130])
            }
        })
    }

    /// `frame` rendered with the lips' floor `floor` and a flat cavity (so
    /// that lip and opening differ in colour).
    fn render_with_floor(
        frame: &RgbImage,
        lm: &Landmarks,
        floor: f32,
        layers: &MouthLayers,
    ) -> RgbImage {
        // The opening's own edge, hard: only the floor moves it.
        let config = RenderConfig {
            lip_floor: floor,
            cavity: Cavity::Flat(CAVITY_COLOUR),
            lip_edge: 0.0,
            ..RenderConfig::default()
        };
        let mut r = FrameRenderer::new(config, None).unwrap();
        let mut out = frame.clone();
        r.render(&mut out, lm, layers).unwrap();
        out
    }

    /// Red against green at the mouth's centre column, row `y`: 80 for the
    /// lips, 18 for the dark opening.
    fn redness_at(img: &RgbImage, y: u32) -> i32 {
        let p = img.get_pixel(256, y).0;
        i32::from(p[0]) - i32::from(p[1])
    }

    #[test]
    fn a_dark_opening_that_eats_the_lips_leaves_them_their_thickness() {
        // Lips 3 px thick at the centre around a dark opening 30 px tall,
        // for a person whose lips are 10 px thick.
        let lm = face(30.0);
        let frame = dark_mouth_frame(&lm, &mask::polygon(512, 512, &lm.inner_lip()));
        let layers = MouthLayers {
            lips: Some(crate::face::LipThickness {
                upper: [10.0; 3],
                lower: [10.0; 3],
            }),
            ..MouthLayers::default()
        };
        let kept = render_with_floor(&frame, &lm, 0.0, &layers);
        let cut = render_with_floor(&frame, &lm, crate::pipeline::lip_floor::LIP_FLOOR, &layers);
        // 4 px inside the inner lips, above and below: lip with the floor,
        // not without it; the centre stays the opening.
        for y in [289, 311] {
            let (k, c) = (redness_at(&kept, y), redness_at(&cut, y));
            assert!(
                c >= 60 && c > k + 20,
                "at {y}: {c} with the floor, {k} without"
            );
        }
        assert!(
            cut.get_pixel(256, 300).0[0] < 100,
            "the centre is still open"
        );
    }

    #[test]
    fn the_opening_grows_over_a_dark_inside_that_fills_most_of_the_lips_band() {
        // Outer lip rows 10..50, the landmarks' inner lip rows 28..32, the
        // input's dark inside rows 16..44: three quarters of the band
        // between the two polygons is dark, one quarter lip.
        let (w, h) = (80, 60);
        let rect = |y0: f32, y1: f32| {
            mask::polygon(
                w,
                h,
                &[
                    Point::new(10.0, y0),
                    Point::new(70.0, y0),
                    Point::new(70.0, y1),
                    Point::new(10.0, y1),
                ],
            )
        };
        let (outer, inner) = (rect(10.0, 50.0), rect(28.0, 32.0));
        let crop = RgbImage::from_fn(w, h, |_, y| {
            if (16..44).contains(&y) {
                Rgb([40, 20, 22])
            } else {
                Rgb([170, 90, 95])
            }
        });
        let grown = opening_mask(&crop, &inner, &outer);
        for y in 12..48 {
            let g = grown.get_pixel(40, y).0[0] >= 128;
            assert_eq!(g, (16..44).contains(&y), "row {y}");
        }
    }

    #[test]
    fn a_dark_ring_past_the_inner_lip_becomes_lip_again() {
        // Lips 8 px thick at the centre by the landmarks, and the input's
        // dark inside reaching 3 px past their inner lip; no photo
        // thickness known.
        let lm = face(20.0);
        let frame = dark_mouth_frame(&lm, &crate::face::mouth::inner_mouth_mask(512, 512, &lm, 3));
        let none = MouthLayers::default();
        let kept = render_with_floor(&frame, &lm, crate::pipeline::lip_floor::LIP_FLOOR, &none);
        let grown = render_with_floor(&frame, &lm, 0.0, &none);
        // 2 px past the inner lip, above and below: lip again with the
        // floor, the opening without it; the centre stays open.
        for y in [288, 312] {
            let (k, g) = (redness_at(&kept, y), redness_at(&grown, y));
            assert!(k > 50 && k - g >= 40, "row {y}: kept {k}, grown {g}");
        }
        assert!(kept.get_pixel(256, 300).0[0] < 100);
    }

    #[test]
    fn the_opening_fades_in_from_the_lips_over_the_lip_edge() {
        // Lip red around a black opening of rows 4..16.
        let (w, h) = (20, 20);
        let inner = GrayImage::from_fn(w, h, |_, y| {
            image::Luma([if (4..16).contains(&y) { 255 } else { 0 }])
        });
        let lip = Rgb([200, 100, 100]);
        let img = RgbImage::from_fn(w, h, |x, y| {
            if inner.get_pixel(x, y).0[0] >= 128 {
                Rgb([0, 0, (x * 10) as u8])
            } else {
                lip
            }
        });
        let raw = inner.as_raw();
        let mut depth = Vec::new();
        mask::chamfer_distance_into(w as usize, h as usize, |k| raw[k] < 128, false, &mut depth);
        let (mut band, mut lips) = (GrayImage::new(1, 1), RgbImage::new(1, 1));
        let mut out = img.clone();
        soften_lip_edge(&mut out, &inner, &depth, 2.0, &mut band, &mut lips);
        // Outside: untouched; first row in: a quarter of its own colour,
        // second: three quarters; from the third on: its own.
        for x in 0..w {
            assert_eq!(out.get_pixel(x, 3), &lip);
            assert_eq!(out.get_pixel(x, 4).0[0], 150, "x {x}");
            assert_eq!(out.get_pixel(x, 5).0[0], 50, "x {x}");
            for y in 6..14 {
                assert_eq!(out.get_pixel(x, y), img.get_pixel(x, y), "({x}, {y})");
            }
            assert_eq!(out.get_pixel(x, 15).0[0], 150, "x {x}");
        }
        // The inside's own colour keeps its share at the edge.
        assert_eq!(out.get_pixel(0, 4).0[2], 75);
        assert_eq!(out.get_pixel(19, 5).0[2], 168);
        // No reach: the hard edge.
        let mut hard = img.clone();
        soften_lip_edge(&mut hard, &inner, &depth, 0.0, &mut band, &mut lips);
        assert_eq!(hard, img);
    }

    #[test]
    fn the_cavity_is_dark_under_the_upper_lip_and_lip_coloured_at_the_bottom() {
        let p = |t: f32| cavity_profile(t);
        assert_eq!(p(-1.0), CAVITY_PROFILE[0]);
        assert_eq!(p(2.0), CAVITY_PROFILE[5]);
        let mid = p(0.5);
        for k in 0..3 {
            let (a, b) = (CAVITY_PROFILE[2][k], CAVITY_PROFILE[3][k]);
            assert!((mid[k] - 0.5 * (a + b)).abs() < 1e-5);
        }
        // A dark opening 24 px tall between lips 6 px thick.
        let lm = face(24.0);
        let (w, h) = (512, 512);
        let outer = mask::polygon(w, h, &lm.outer_lip());
        let inner = mask::polygon(w, h, &lm.inner_lip());
        let lip = [170.0, 90.0, 95.0];
        let frame = RgbImage::from_fn(w, h, |x, y| {
            if inner.get_pixel(x, y).0[0] >= 128 {
                Rgb([40, 20, 22])
            } else if outer.get_pixel(x, y).0[0] >= 128 {
                Rgb(lip.map(|v| v as u8))
            } else {
                Rgb([200, 150, 130])
            }
        });
        let mut r = FrameRenderer::new(RenderConfig::default(), None).unwrap();
        let mut out = frame.clone();
        r.render(&mut out, &lm, &MouthLayers::default()).unwrap();
        let luma = |y: u32| {
            let q = out.get_pixel(256, y).0;
            0.299 * f32::from(q[0]) + 0.587 * f32::from(q[1]) + 0.114 * f32::from(q[2])
        };
        let lip_luma = 0.299 * lip[0] + 0.587 * lip[1] + 0.114 * lip[2];
        let (top, bottom) = (luma(291) / lip_luma, luma(309) / lip_luma);
        assert!((0.5..0.8).contains(&top), "top {top}");
        assert!((0.85..1.15).contains(&bottom), "bottom {bottom}");
    }

    #[test]
    fn a_closed_mouth_is_left_as_it_is_and_an_open_one_is_filled() {
        let mut r = FrameRenderer::new(RenderConfig::default(), None).unwrap();
        let layers = MouthLayers::default();
        let frame = RgbImage::from_fn(512, 512, |x, y| {
            Rgb([(x % 200) as u8, (y % 180) as u8, ((x + y) % 90) as u8])
        });
        let mut closed = frame.clone();
        r.render(&mut closed, &face(0.5), &layers).unwrap();
        assert!(closed == frame, "a closed mouth was changed");
        let mut open = frame.clone();
        r.render(&mut open, &face(20.0), &layers).unwrap();
        assert!(open != frame, "an open mouth was not filled");
        assert_eq!(open_weight(0.0), 0.0);
        assert_eq!(open_weight(10.0), 1.0);
        let (a, b) = (open_weight(1.5), open_weight(2.0));
        assert!(0.0 < a && a < b && b < 1.0);
    }

    #[test]
    fn the_tongue_is_relit_from_what_of_it_is_seen() {
        let (w, h) = (20, 20);
        // A bright top half behind the upper teeth, a dark bottom half seen.
        let tongue = RgbaImage::from_fn(w, h, |_, y| {
            if y < 10 {
                image::Rgba([240, 200, 200, 255])
            } else {
                image::Rgba([120, 60, 70, 255])
            }
        });
        let teeth = RgbaImage::from_fn(w, h, |_, y| {
            image::Rgba([230, 220, 200, if y < 10 { 255 } else { 0 }])
        });
        let open = GrayImage::from_pixel(w, h, image::Luma([255]));
        let seen = seen_mean(&tongue, &open, [Some(&teeth), None], None, 40.0).unwrap();
        for (k, v) in seen.iter().enumerate() {
            assert!((v - [120.0, 60.0, 70.0][k]).abs() < 1e-3, "{seen:?}");
        }
        // Only the opening counts, and a handful of pixels is too few.
        let left = GrayImage::from_fn(w, h, |x, _| image::Luma([if x < 3 { 255 } else { 0 }]));
        assert!(seen_mean(&tongue, &left, [Some(&teeth), None], None, 40.0).is_none());
        let seen = seen_mean(&tongue, &left, [Some(&teeth), None], None, 20.0).unwrap();
        assert!((seen[0] - 120.0).abs() < 1e-3);
        // The shade it lies in is part of what is seen.
        let half = vec![0.5f32; (w * h) as usize];
        let shaded = seen_mean(&tongue, &open, [Some(&teeth), None], Some(&half), 40.0).unwrap();
        assert!(shaded[0] < 0.6 * 120.0, "{shaded:?}");
        // Layers of another size are not measured.
        let small = GrayImage::new(5, 5);
        assert!(seen_mean(&tongue, &small, [None, None], None, 1.0).is_none());
    }

    #[test]
    fn the_tongue_ends_at_the_lower_teeth_where_they_show() {
        let (w, h) = (20, 30);
        let tongue = RgbaImage::from_pixel(w, h, image::Rgba([200, 90, 100, 255]));
        // Lower teeth from row 18 down in the left half only (the right
        // half's are behind the lower lip).
        let lower = RgbaImage::from_fn(w, h, |x, y| {
            image::Rgba([230, 230, 220, if x < w / 2 && y >= 18 { 255 } else { 0 }])
        });
        let out = behind_lower_teeth(&tongue, Some(&lower));
        for (x, y, p) in out.enumerate_pixels() {
            let hidden = x < w / 2 && y >= 18;
            assert_eq!(p.0[3] == 0, hidden, "({x}, {y})");
        }
        // Without lower teeth the tongue is kept whole.
        assert_eq!(behind_lower_teeth(&tongue, None), tongue);
    }

    #[test]
    fn a_bright_tongue_comes_out_lit_like_the_lips_and_under_them() {
        let lm = face(24.0);
        let (w, h) = (512, 512);
        let outer = mask::polygon(w, h, &lm.outer_lip());
        let inner = mask::polygon(w, h, &lm.inner_lip());
        let frame = RgbImage::from_fn(w, h, |x, y| {
            if inner.get_pixel(x, y).0[0] >= 128 {
                Rgb([30, 12, 14])
            } else if outer.get_pixel(x, y).0[0] >= 128 {
                Rgb([150, 80, 82])
            } else {
                Rgb([200, 160, 140])
            }
        });
        let luma = |c: [f64; 3]| 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
        let mean = |img: &RgbImage, m: &GrayImage| {
            let mut s = [0f64; 3];
            let mut n = 0.0;
            for (p, q) in img.pixels().zip(m.pixels()) {
                if q.0[0] >= 128 {
                    for (a, &v) in s.iter_mut().zip(&p.0) {
                        *a += f64::from(v);
                    }
                    n += 1.0;
                }
            }
            s.map(|v| v / n)
        };
        // A glowing tongue over the whole lower half of the crop.
        let g = MouthGeometry::default();
        let mut tongue = RgbaImage::new(g.width, g.height);
        for (_, y, p) in tongue.enumerate_pixels_mut() {
            if y > g.height / 2 - 10 {
                *p = image::Rgba([240, 205, 205, 255]);
            }
        }
        let layers = MouthLayers {
            tongue: Some(tongue),
            tongue_reference: Some([240.0, 205.0, 205.0]),
            ..MouthLayers::default()
        };
        let render = |config: RenderConfig| {
            let mut r = FrameRenderer::new(config, None).unwrap();
            let mut out = frame.clone();
            r.render(&mut out, &lm, &layers).unwrap();
            mean(&out, &inner)
        };
        let lit = render(RenderConfig::default());
        let lips = luma([150.0, 80.0, 82.0]);
        assert!(luma(lit) <= lips, "tongue {lit:?} brighter than the lips");
        assert!(
            luma(lit) > luma([30.0, 12.0, 14.0]) + 20.0,
            "tongue {lit:?} not seen"
        );
        assert!(
            lit[2] / lit[0] > 82.0 / 150.0,
            "tongue {lit:?} not bluer than the lips"
        );
        // Unlit (the paper preset's way), the same layer glows.
        let unlit = render(RenderConfig {
            tongue_lit: false,
            ..RenderConfig::default()
        });
        assert!(luma(unlit) > lips, "{unlit:?}");
    }

    #[test]
    fn the_upper_teeth_stand_in_front_of_the_lower_ones() {
        let lm = face(24.0);
        let frame = dark_mouth_frame(&lm, &mask::polygon(512, 512, &lm.inner_lip()));
        let g = MouthGeometry::default();
        // Both rows over the whole crop: where they overlap the upper row
        // is what shows.
        let row = |c: [u8; 3]| {
            RgbaImage::from_pixel(g.width, g.height, image::Rgba([c[0], c[1], c[2], 255]))
        };
        let render = |layers: &MouthLayers| {
            let mut r = FrameRenderer::new(RenderConfig::default(), None).unwrap();
            let mut out = frame.clone();
            r.render(&mut out, &lm, layers).unwrap();
            out
        };
        let upper_only = render(&MouthLayers {
            upper_teeth: Some(row([230, 228, 220])),
            ..MouthLayers::default()
        });
        let both = render(&MouthLayers {
            upper_teeth: Some(row([230, 228, 220])),
            lower_teeth: Some(row([90, 90, 200])),
            ..MouthLayers::default()
        });
        let differ =
            |a: &RgbImage, b: &RgbImage| a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
        // Inside the opening (its soft rim blends both rows by coverage).
        let centre =
            |img: &RgbImage| RgbImage::from_fn(40, 8, |x, y| *img.get_pixel(236 + x, 296 + y));
        assert_eq!(differ(&centre(&both), &centre(&upper_only)), 0);
        // The lower row alone does show.
        let lower_only = render(&MouthLayers {
            lower_teeth: Some(row([90, 90, 200])),
            ..MouthLayers::default()
        });
        assert!(differ(&lower_only, &upper_only) > 1000);
    }

    #[test]
    fn a_lit_layer_is_scaled_and_a_full_light_one_is_unchanged() {
        let dst = RgbImage::from_pixel(2, 1, Rgb([10, 20, 30]));
        let mut layer = RgbaImage::from_pixel(2, 1, image::Rgba([200, 100, 50, 255]));
        layer.put_pixel(1, 0, image::Rgba([200, 100, 50, 0]));
        let clip = GrayImage::from_pixel(2, 1, image::Luma([255]));
        let mut full = dst.clone();
        over(&mut full, &layer, &clip, [1.0; 3], None, None);
        assert_eq!(*full.get_pixel(0, 0), Rgb([200, 100, 50]));
        assert_eq!(*full.get_pixel(1, 0), Rgb([10, 20, 30]));
        let mut half = dst.clone();
        over(&mut half, &layer, &clip, [0.5; 3], None, None);
        assert_eq!(*half.get_pixel(0, 0), Rgb([100, 50, 25]));
    }
}
