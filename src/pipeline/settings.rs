//! The filter's settings as one value: a [`Preset`] yields a
//! [`FilterSettings`], and the user's choices ([`Overrides`]) change it.
//!
//! `apply`, the evaluation and the frame filter all start from
//! [`Preset::settings`] and apply the same [`Overrides::apply_to`], so the
//! command line, the evaluation and a program using the library cannot
//! disagree about what a flag does to a preset.

use super::render::{Cavity, RenderConfig, TeethShading, CAVITY_COLOUR};
use crate::error::Result;
use crate::face::smooth::OneEuroParams;
use crate::face::TrackerConfig;
use crate::synthesis::{Seam, SearchMode, SynthesisParams};
use crate::teeth::place::{TeethAnchoring, REST_INCISAL_DISPLAY};
use crate::tongue::procedural::TongueStyle;

/// The default's teeth anchoring: the closed frames' lip line (the paper's).
///
/// [`TeethAnchoring::Photo`] is right only for a photo of the same face at
/// the same head pose, such as the photo an animation was made from; with
/// another person's photo it is far off (measurements:
/// `docs/measurements.md`, "Teeth anchoring").
pub const DEFAULT_TEETH_ANCHORING: TeethAnchoring = TeethAnchoring::Closed;

/// A named set of settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Preset {
    /// The paper's settings (METHOD 4.4, 4.5): the near-exact indexed patch
    /// search, patches averaged in their overlaps, every frame alone (no
    /// temporal term, no boundary smoothing), the whole blend ellipse
    /// re-synthesised, the upper teeth hidden behind the closed lips.
    Paper,
    /// The improved default: the propagation search
    /// ([`default_search`](super::render::default_search)), minimum-error
    /// seams, the temporal term, boundary smoothing, a re-synthesised
    /// ellipse inside the blend one (so the Poisson boundary lies in the
    /// frame's own pixels), the upper incisors' rest display, the footage's
    /// light on teeth and tongue, landmarks smoothed over time (One-Euro:
    /// on the 8-clip evaluation the temporal error fell from 27.4 to 25.9,
    /// 1.09x Telea's, for 0.07 dB of inner PSNR).
    #[default]
    Improved,
}

impl Preset {
    /// Every preset with its name.
    pub const ALL: [(&'static str, Preset); 2] =
        [("paper", Preset::Paper), ("default", Preset::Improved)];

    /// The preset called `name` (`paper` or `default`).
    pub fn from_name(name: &str) -> Result<Preset> {
        crate::error::by_name(&Preset::ALL, name, "preset", "paper or default")
    }

    /// Its name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Improved => "default",
        }
    }

    /// Everything it sets.
    #[must_use]
    pub fn settings(self) -> FilterSettings {
        match self {
            Preset::Improved => FilterSettings {
                render: RenderConfig::default(),
                teeth_anchoring: DEFAULT_TEETH_ANCHORING,
                rest_incisal_display: REST_INCISAL_DISPLAY,
                lower_hidden_as_in_photo: true,
                tracker: TrackerConfig {
                    smoothing: Some(OneEuroParams::default()),
                    ..TrackerConfig::default()
                },
                tongue_style: TongueStyle::default(),
                tongue_hue: 0.0,
            },
            Preset::Paper => FilterSettings {
                render: RenderConfig {
                    synthesis: SynthesisParams {
                        seam: Seam::Average,
                        temporal: None,
                        ..SynthesisParams::default()
                    },
                    boundary_smoothing: None,
                    synthesis_of_blend: 1.0,
                    cavity: Cavity::Flat(CAVITY_COLOUR),
                    teeth_shading: None,
                    deflicker: None,
                    lip_colour: false,
                    inner_shade: false,
                    teeth_kept: 0.0,
                    colour_normalised: false,
                    native_detail: false,
                    grow_opening: false,
                    opening_display: 0.0,
                    occlusal_shade: false,
                    tongue_placed: false,
                    tongue_lit: false,
                    lip_floor: 0.0,
                    lip_edge: 0.0,
                    input_teeth: false,
                    tongue_mapping: crate::tongue::plan::Mapping::Group,
                    ..RenderConfig::default()
                },
                teeth_anchoring: TeethAnchoring::Closed,
                rest_incisal_display: 0.0,
                lower_hidden_as_in_photo: false,
                tracker: TrackerConfig::default(),
                tongue_style: TongueStyle::default(),
                tongue_hue: 0.0,
            },
        }
    }
}

/// Everything the filter's look and behaviour depend on, apart from its
/// inputs: what a [`Preset`] sets and the user's [`Overrides`] change.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct FilterSettings {
    /// Per-frame render settings.
    pub render: RenderConfig,
    /// Where the teeth's skull anchors come from.
    pub teeth_anchoring: TeethAnchoring,
    /// Upper teeth shown below the closed lip line, px at the working scale
    /// (see [`REST_INCISAL_DISPLAY`]; 0 is the paper's setting).
    pub rest_incisal_display: f32,
    /// Keep the lower teeth as hidden as a teeth photo without lower teeth
    /// shows them at its opening
    /// ([`SkullAnchors::with_lower_hidden_as_in`](crate::teeth::place::SkullAnchors::with_lower_hidden_as_in));
    /// off in the paper's setting, whose lower teeth start at the closed
    /// lip line.
    pub lower_hidden_as_in_photo: bool,
    /// Face tracking (its frame rate is the video's, set by the job).
    pub tracker: TrackerConfig,
    /// Look of the built-in tongue; its brightness also scales a tongue
    /// database's images (METHOD 5).
    pub tongue_style: TongueStyle,
    /// Hue turn of the tongue in degrees (METHOD 5), built-in or database.
    pub tongue_hue: f32,
}

impl FilterSettings {
    /// The skull anchors the teeth of `meta` are placed with, from the
    /// anchors `measured` on the clip's closed frames.
    #[must_use]
    pub fn teeth_anchors(
        &self,
        measured: crate::teeth::place::SkullAnchors,
        meta: &crate::teeth::db::TeethDbMeta,
    ) -> crate::teeth::place::SkullAnchors {
        let a = self
            .teeth_anchoring
            .anchors(measured, meta, self.rest_incisal_display);
        if self.lower_hidden_as_in_photo {
            a.with_lower_hidden_as_in(meta)
        } else {
            a
        }
    }
}

impl Default for FilterSettings {
    fn default() -> Self {
        Preset::default().settings()
    }
}

impl FilterSettings {
    /// These settings with `overrides` applied.
    #[must_use]
    pub fn with(mut self, overrides: &Overrides) -> Self {
        overrides.apply_to(&mut self);
        self
    }
}

/// What a user changes in a preset's settings; `None` and `false` keep the
/// preset's.
#[derive(Debug, Clone, Default, PartialEq)]
#[non_exhaustive]
pub struct Overrides {
    /// The lip-database patch search.
    pub search: Option<SearchMode>,
    /// Where the teeth's skull anchors come from.
    pub teeth_anchoring: Option<TeethAnchoring>,
    /// Darken the teeth in narrow openings.
    pub teeth_shading: Option<TeethShading>,
    /// Render every frame alone: no temporal smoothing of the re-generated
    /// mouth.
    pub no_deflicker: bool,
    /// Smooth the landmarks over time.
    pub smoothing: Option<OneEuroParams>,
    /// Follow every frame's landmarks as found (no smoothing, whatever
    /// the preset's).
    pub no_smoothing: bool,
    /// Brightness of the tongue (1 = as built or captured).
    pub tongue_brightness: Option<f32>,
    /// Hue turn of the tongue in degrees.
    pub tongue_hue: Option<f32>,
}

impl Overrides {
    /// Changes `s` as these overrides say.
    pub fn apply_to(&self, s: &mut FilterSettings) {
        if let Some(m) = self.search {
            s.render.synthesis.search = m;
        }
        if let Some(a) = self.teeth_anchoring {
            s.teeth_anchoring = a;
        }
        if let Some(t) = self.teeth_shading {
            s.render.teeth_shading = Some(t);
        }
        if self.no_deflicker {
            s.render.deflicker = None;
        }
        if let Some(o) = self.smoothing {
            s.tracker.smoothing = Some(o);
        }
        if self.no_smoothing {
            s.tracker.smoothing = None;
        }
        if let Some(b) = self.tongue_brightness {
            s.tongue_style.brightness = b;
        }
        if let Some(h) = self.tongue_hue {
            s.tongue_hue = h;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_change_every_preset_alike_and_nothing_else() {
        let o = Overrides {
            teeth_anchoring: Some(TeethAnchoring::Photo),
            no_deflicker: true,
            tongue_hue: Some(-10.0),
            ..Overrides::default()
        };
        for (_, p) in Preset::ALL {
            let base = p.settings();
            let s = base.clone().with(&o);
            assert_eq!(s.teeth_anchoring, TeethAnchoring::Photo, "{}", p.name());
            assert!(s.render.deflicker.is_none());
            assert_eq!(s.tongue_hue, -10.0);
            assert_eq!(s.render.synthesis, base.render.synthesis);
            assert_eq!(s.rest_incisal_display, base.rest_incisal_display);
            assert_eq!(base.clone().with(&Overrides::default()), base);
        }
    }

    #[test]
    fn the_paper_preset_turns_off_every_improvement() {
        let paper = Preset::Paper.settings();
        let default = FilterSettings::default();
        assert_eq!(default, Preset::Improved.settings());
        assert_eq!(paper.rest_incisal_display, 0.0);
        assert!(default.rest_incisal_display > 0.0);
        assert!(paper.render.deflicker.is_none() && default.render.deflicker.is_some());
        assert!(!paper.render.tongue_lit && default.render.tongue_lit);
        assert!(paper.tracker.smoothing.is_none() && default.tracker.smoothing.is_some());
        let raw = Overrides {
            no_smoothing: true,
            ..Overrides::default()
        };
        assert!(default.clone().with(&raw).tracker.smoothing.is_none());
        assert_eq!(Preset::from_name("paper").unwrap(), Preset::Paper);
        assert!(Preset::from_name("papr").is_err());
    }
}
