//! The filter's per-frame step, apart from video I/O and tracking: given a
//! frame and its landmarks, build the inner-mouth layers (teeth placed by the
//! skull anchors, the tongue image the plan gives this frame) and render them
//! ([`FrameRenderer`]: composite, re-synthesise, Poisson).
//!
//! `innermouth apply` drives it from a decoded video; the evaluation drives
//! it from emptied real frames. Keeping the step in one place means both
//! measure and ship the same code.

use std::sync::Arc;

use super::render::{FrameRenderer, MouthLayers};
use super::tongue_source::TongueSource;
use crate::error::Result;
use crate::face::Landmarks;
use crate::raster::{RgbImage, RgbaImage};
use crate::teeth::{SkullAnchors, TeethDb, TeethPlacer};
use crate::tongue::TonguePlan;

/// What one frame got.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FrameOutcome {
    /// Teeth were inserted.
    pub teeth: bool,
    /// A tongue image was inserted (its group name and image index).
    pub tongue: Option<(String, u32)>,
    /// The frame could not be rendered and passes through as it was (why:
    /// e.g. a blend region that covers the whole frame). One frame's
    /// failure never costs the video; the job counts them.
    pub failed: Option<String>,
}

/// The per-frame filter with its temporal state.
#[derive(Debug)]
pub struct MouthFilter {
    renderer: FrameRenderer,
    placer: Option<TeethPlacer>,
    plan: Option<TonguePlan>,
    tongue: TongueSource,
    layers: MouthLayers,
    /// The footage's light against the teeth photo's.
    light: super::lighting::FootageLight,
    /// The crop before re-synthesis and after it, of the last frame
    /// rendered (for debugging output).
    stages: Option<(RgbImage, RgbImage)>,
}

impl MouthFilter {
    /// A filter rendering with `renderer`, placing teeth with `placer` (None:
    /// no teeth) and showing the tongue images of `plan` from `tongue`
    /// (None: no tongue).
    #[must_use]
    pub fn new(
        renderer: FrameRenderer,
        placer: Option<TeethPlacer>,
        plan: Option<TonguePlan>,
        tongue: TongueSource,
    ) -> Self {
        let mut filter = MouthFilter {
            renderer,
            placer: None,
            plan,
            tongue,
            layers: MouthLayers::default(),
            light: super::lighting::FootageLight::new(None),
            stages: None,
        };
        filter.set_placer(placer);
        filter
    }

    /// Places the teeth of `db` at `anchors` from the next frame on.
    pub fn set_teeth(&mut self, db: Arc<TeethDb>, anchors: SkullAnchors) {
        match &mut self.placer {
            Some(p) if std::ptr::eq(p.db(), &*db) => p.set_anchors(anchors),
            _ => self.set_placer(Some(TeethPlacer::with_anchors(db, anchors))),
        }
    }

    fn set_placer(&mut self, placer: Option<TeethPlacer>) {
        let mut placer = placer;
        if let Some(p) = &mut placer {
            p.set_opening_display(self.renderer.config().opening_display);
            p.set_unclipped(self.renderer.config().grow_opening);
            p.set_occlusal_shade(self.renderer.config().occlusal_shade);
        }
        let photo_light = placer.as_ref().and_then(|p| {
            let m = &p.db().meta;
            Some(super::lighting::LightProbe {
                skin: m.photo_skin?,
                sclera: m.photo_sclera,
            })
        });
        self.light = super::lighting::FootageLight::new(photo_light);
        self.layers.lips = placer.as_ref().and_then(|p| p.db().meta.photo_lips);
        self.placer = placer;
    }

    /// Forgets temporal state (after a frame without a face or a cut).
    pub fn reset(&mut self) {
        self.renderer.reset();
        self.light.reset();
    }

    /// The renderer (its crop geometry, settings).
    #[must_use]
    pub fn renderer(&self) -> &FrameRenderer {
        &self.renderer
    }

    /// The layers of the last frame rendered.
    #[must_use]
    pub fn last_layers(&self) -> &MouthLayers {
        &self.layers
    }

    /// The crop of the last frame before and after re-synthesis.
    #[must_use]
    pub fn last_stages(&self) -> Option<&(RgbImage, RgbImage)> {
        self.stages.as_ref()
    }

    /// Renders frame `index` (its landmarks `lm`) in place.
    pub fn frame(
        &mut self,
        frame: &mut RgbImage,
        index: u64,
        lm: &Landmarks,
    ) -> Result<FrameOutcome> {
        let mut outcome = FrameOutcome::default();
        let g = self.renderer.crop_of(lm).geometry;
        if super::render::open_weight(crate::teeth::place::normalized_opening(lm)) == 0.0 {
            // A closed mouth is left as it is: nothing is inserted.
            self.renderer.reset();
            self.stages = None;
            self.layers.tongue = None;
            self.layers.upper_teeth = None;
            self.layers.lower_teeth = None;
            return Ok(outcome);
        }
        // The teeth first: their edges place the built-in tongue.
        let mut edges = None;
        match &mut self.placer {
            Some(p) => {
                let crop = self.renderer.crop_of(lm);
                let upper = self
                    .layers
                    .upper_teeth
                    .get_or_insert_with(|| RgbaImage::new(g.width, g.height));
                let lower = self
                    .layers
                    .lower_teeth
                    .get_or_insert_with(|| RgbaImage::new(g.width, g.height));
                let input = self
                    .renderer
                    .config()
                    .input_teeth
                    .then(|| crate::teeth::place::input_upper_edge(frame, &crop, lm))
                    .flatten();
                self.layers.input_teeth = input.is_some();
                p.set_input_edge(input);
                edges = Some(p.place_into(lm, &crop, upper, lower)?.edges);
                self.layers.teeth_light = self.renderer.config().teeth_shading.map_or(1.0, |s| {
                    s.light(
                        crate::teeth::place::normalized_opening(lm),
                        p.db().meta.photo_opening,
                    )
                });
                outcome.teeth = true;
            }
            None => {
                self.layers.upper_teeth = None;
                self.layers.lower_teeth = None;
                self.layers.input_teeth = false;
            }
        }
        let tongue_image = self.plan.as_ref().and_then(|p| {
            let mapping = self.renderer.config().tongue_mapping;
            let ft = p.at_frame_by(u32::try_from(index).ok()?, mapping)?;
            let g = &p.groups[ft.group];
            Some((g.entry.clone(), ft.image, g.used.tip_between_teeth()))
        });
        self.layers.tongue_over_lower_teeth = false;
        let mut shown = false;
        if let Some((group, image, tip_between_teeth)) = &tongue_image {
            let placement =
                self.renderer.config().tongue_placed.then(|| {
                    tongue_placement(&self.renderer.crop_of(lm).landmarks_in_crop(lm), edges)
                });
            if self.renderer.config().tongue_lit && self.layers.tongue_reference.is_none() {
                self.layers.tongue_reference = Some(self.tongue.reference_colour()?);
            }
            let layer = self
                .layers
                .tongue
                .get_or_insert_with(|| RgbaImage::new(g.width, g.height));
            if self
                .tongue
                .placed_layer_into(group, *image, placement.as_ref(), layer)?
            {
                // The tongue tip goes in front of the lower teeth for /th/.
                self.layers.tongue_over_lower_teeth = *tip_between_teeth;
                // Behind the upper teeth, it lies in their shadow as the
                // lower teeth do.
                if let (true, Some(upper)) = (
                    self.renderer.config().occlusal_shade && !*tip_between_teeth,
                    self.layers.upper_teeth.as_ref(),
                ) {
                    use crate::teeth::place::{shade_under_upper, OCCLUSAL_LIGHT, OCCLUSAL_REACH};
                    let k = g.inter_eye / crate::face::mouth::WORKING_INTER_EYE;
                    shade_under_upper(upper, layer, OCCLUSAL_LIGHT, OCCLUSAL_REACH * k);
                }
                outcome.tongue = Some((group.clone(), *image));
                shown = true;
            }
        }
        if !shown {
            self.layers.tongue = None;
        }
        self.layers.light = self
            .light
            .update(super::lighting::LightProbe::measure(frame, lm));
        match self.renderer.render(frame, lm, &self.layers) {
            Ok(stages) => self.stages = Some(stages),
            Err(crate::error::Error::Cancelled) => return Err(crate::error::Error::Cancelled),
            Err(e) => {
                // The render checks its region before it writes into the
                // frame, so the frame is still the input.
                self.renderer.reset();
                self.stages = None;
                outcome = FrameOutcome {
                    failed: Some(e.to_string()),
                    ..FrameOutcome::default()
                };
            }
        }
        Ok(outcome)
    }
}

/// Where the built-in tongue goes in a frame whose crop landmarks are `l`:
/// between the placed teeth's edges, or between the inner lips when there
/// are no teeth.
fn tongue_placement(
    l: &Landmarks,
    edges: Option<crate::teeth::place::TeethEdges>,
) -> crate::tongue::procedural::Placement {
    use crate::face::idx;
    let (upper, lower) = edges.map_or_else(
        || (l.get(idx::INNER_UPPER_MID), l.get(idx::INNER_LOWER_MID)),
        |e| (e.upper, e.lower),
    );
    let half_mouth = 0.5
        * l.get(idx::MOUTH_CORNER_L)
            .distance(l.get(idx::MOUTH_CORNER_R));
    crate::tongue::procedural::Placement::between(upper, lower, half_mouth)
}
