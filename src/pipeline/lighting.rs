//! The footage's light on the inserted teeth and tongue.
//!
//! The teeth come from one photo, taken under its own light: a studio
//! portrait is brighter and warmer than a dim interview, a generator's
//! output may carry a blue cast. Pasted as they are, the photo's teeth
//! glow in a dark face or stay warm in a cold one. Both the photo and every
//! frame show skin around the mouth, so the skin is the light meter: the
//! ratio of the frame's skin colour to the photo's
//! ([`crate::face::mouth::skin_around_mouth`], a median per channel) is
//! the footage's light relative to the photo's, and the teeth and tongue
//! are multiplied by it (a von Kries adaptation, per channel).
//!
//! The ratio is split into a brightness gain (of the luma) and a colour
//! cast (each channel's share of the luma against the photo's), held to
//! [`GAIN_RANGE`] and [`CAST_RANGE`]. The photo may be of another person,
//! whose skin differs from the footage's for reasons other than light: a
//! pale generated face against a ruddy portrait reads as a blue-green
//! cast, and turned the portrait's white teeth grey-green on
//! sadtalker_art2_RD_Radio31. So the cast comes from the whites of the
//! eyes when both images show them
//! ([`crate::face::mouth::sclera_colour`]), which are near-white on
//! everyone, and half from the skin when they cannot be measured. It is
//! smoothed over time ([`SMOOTHING`]) so that landmark jitter moving the
//! samples does not make the teeth flicker.

/// Share of the new frame's ratio in the smoothed one (an exponential
/// moving average: at 25 frames/s the light settles within about a third
/// of a second).
pub const SMOOTHING: f32 = 0.15;

/// Bounds of the brightness gain, frame skin luma over photo skin luma.
pub const GAIN_RANGE: (f32, f32) = (0.35, 1.3);

/// Bounds of each channel's colour cast.
pub const CAST_RANGE: (f32, f32) = (0.7, 1.4);

/// Rec. 601 luma of an RGB triple.
#[must_use]
pub fn luma(c: [f32; 3]) -> f32 {
    0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]
}

/// The brightness gain of a frame whose skin is `frame` over a photo whose
/// skin is `photo`: their lumas' ratio, held to [`GAIN_RANGE`].
#[must_use]
pub fn brightness_gain(photo: [f32; 3], frame: [f32; 3]) -> f32 {
    (luma(frame).max(1.0) / luma(photo).max(1.0)).clamp(GAIN_RANGE.0, GAIN_RANGE.1)
}

/// The colour cast from `photo` to `frame` (two measures of the same
/// surface): each channel's share of the luma against the photo's, held
/// to [`CAST_RANGE`].
#[must_use]
pub fn colour_cast(photo: [f32; 3], frame: [f32; 3]) -> [f32; 3] {
    let (yp, yf) = (luma(photo).max(1.0), luma(frame).max(1.0));
    std::array::from_fn(|k| {
        ((frame[k].max(1.0) / yf) / (photo[k].max(1.0) / yp)).clamp(CAST_RANGE.0, CAST_RANGE.1)
    })
}

/// The per-channel light of a frame whose skin is `frame` on teeth from a
/// photo whose skin is `photo` (see the module docs).
#[must_use]
pub fn light_ratio(photo: [f32; 3], frame: [f32; 3]) -> [f32; 3] {
    light_ratio_with_cast(photo, frame, photo, frame)
}

/// As [`light_ratio`], with the colour cast from `cast_photo` to
/// `cast_frame` (the whites of the eyes) instead of the skin's.
#[must_use]
pub fn light_ratio_with_cast(
    photo: [f32; 3],
    frame: [f32; 3],
    cast_photo: [f32; 3],
    cast_frame: [f32; 3],
) -> [f32; 3] {
    let gain = brightness_gain(photo, frame);
    colour_cast(cast_photo, cast_frame).map(|c| gain * c)
}

/// What the light is measured from in one image: the skin around the
/// mouth and, when visible, the whites of the eyes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightProbe {
    /// The skin's colour ([`crate::face::mouth::skin_around_mouth`]).
    pub skin: [f32; 3],
    /// The whites of the eyes ([`crate::face::mouth::sclera_colour`]).
    pub sclera: Option<[f32; 3]>,
}

impl LightProbe {
    /// The probe of the face `lm` in `img` (None: no skin sample inside
    /// the image).
    #[must_use]
    pub fn measure(img: &crate::raster::RgbImage, lm: &crate::face::Landmarks) -> Option<Self> {
        Some(LightProbe {
            skin: crate::face::mouth::skin_around_mouth(img, lm)?,
            sclera: crate::face::mouth::sclera_colour(img, lm),
        })
    }

    /// The light of a frame measured by `frame` on teeth from a photo
    /// measured by `self`: the cast from the whites of the eyes when both
    /// show them, else half the skin's (its square root: a real cast is
    /// then followed part of the way, another person's skin tone tints
    /// the teeth only half as much).
    #[must_use]
    pub fn ratio_to(&self, frame: &LightProbe) -> [f32; 3] {
        match (self.sclera, frame.sclera) {
            (Some(a), Some(b)) => light_ratio_with_cast(self.skin, frame.skin, a, b),
            _ => {
                let gain = brightness_gain(self.skin, frame.skin);
                colour_cast(self.skin, frame.skin).map(|c| gain * c.sqrt())
            }
        }
    }
}

/// The footage's light over a clip, smoothed frame to frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FootageLight {
    photo: Option<LightProbe>,
    current: Option<[f32; 3]>,
}

impl FootageLight {
    /// Light relative to a photo measured by `photo` (None: unknown, e.g. a
    /// database written before it was recorded; the light is then always 1).
    #[must_use]
    pub fn new(photo: Option<LightProbe>) -> Self {
        FootageLight {
            photo,
            current: None,
        }
    }

    /// The light for a frame measured by `frame` (None: not measured; the
    /// last light is kept).
    pub fn update(&mut self, frame: Option<LightProbe>) -> [f32; 3] {
        if let (Some(p), Some(f)) = (&self.photo, &frame) {
            let r = p.ratio_to(f);
            self.current = Some(match self.current {
                None => r,
                Some(c) => {
                    let mut o = c;
                    for k in 0..3 {
                        o[k] += SMOOTHING * (r[k] - c[k]);
                    }
                    o
                }
            });
        }
        self.current.unwrap_or([1.0; 3])
    }

    /// Forgets the smoothed light (after a cut).
    pub fn reset(&mut self) {
        self.current = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_skin_gives_no_change() {
        let r = light_ratio([180.0, 140.0, 120.0], [180.0, 140.0, 120.0]);
        for v in r {
            assert!((v - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn a_darker_bluer_frame_darkens_and_cools_the_teeth() {
        // The frame's skin: the photo's at 70 % and shifted to blue.
        let photo = [180.0, 140.0, 120.0];
        let frame = [0.7 * 150.0, 0.7 * 140.0, 0.7 * 150.0];
        let r = light_ratio(photo, frame);
        let teeth = [230.0f32, 225.0, 210.0];
        let lit: Vec<f32> = teeth.iter().zip(r).map(|(t, g)| t * g).collect();
        assert!(luma([lit[0], lit[1], lit[2]]) < luma(teeth));
        assert!(lit[2] > lit[0], "blue over red: {lit:?}");
        // Exactly the per-channel ratio while within the bounds.
        for k in 0..3 {
            assert!((r[k] - frame[k] / photo[k]).abs() < 1e-4, "{r:?}");
        }
    }

    #[test]
    fn extreme_ratios_are_held_to_their_bounds() {
        let r = light_ratio([200.0, 200.0, 200.0], [20.0, 20.0, 200.0]);
        let y = luma(r.map(|v| v * 100.0)) / 100.0;
        assert!(y >= GAIN_RANGE.0 * CAST_RANGE.0 - 1e-4, "{r:?}");
        for v in r {
            assert!(v <= GAIN_RANGE.1 * CAST_RANGE.1 + 1e-4);
        }
    }

    fn skin(v: f32) -> Option<LightProbe> {
        Some(LightProbe {
            skin: [v; 3],
            sclera: None,
        })
    }

    #[test]
    fn the_light_settles_smoothly_and_holds_without_a_measure() {
        let mut l = FootageLight::new(skin(100.0));
        assert_eq!(l.update(skin(100.0)), [1.0; 3]);
        let a = l.update(skin(80.0))[0];
        assert!(a < 1.0 && a > 0.8, "{a}");
        let b = l.update(None)[0];
        assert_eq!(a, b);
        for _ in 0..60 {
            l.update(skin(80.0));
        }
        assert!((l.update(skin(80.0))[0] - 0.8).abs() < 1e-3);
        assert_eq!(FootageLight::new(None).update(skin(1.0)), [1.0; 3]);
    }

    #[test]
    fn another_persons_skin_does_not_tint_the_teeth_when_the_eyes_show() {
        // A ruddy portrait against a pale face under the same white light:
        // the skin alone reads a cast, the whites of the eyes do not.
        let photo = LightProbe {
            skin: [190.0, 130.0, 110.0],
            sclera: Some([220.0, 215.0, 210.0]),
        };
        let frame = LightProbe {
            skin: [230.0, 205.0, 195.0],
            sclera: Some([225.0, 220.0, 215.0]),
        };
        let r = photo.ratio_to(&frame);
        assert!((r[0] - r[2]).abs() < 0.02, "{r:?}");
        let skin_only = light_ratio(photo.skin, frame.skin);
        assert!(skin_only[2] - skin_only[0] > 0.1, "{skin_only:?}");
    }
}
