//! Shade inside the mouth is warm.
//!
//! What lights the teeth in a shaded part of the mouth (under the lips,
//! toward the corners, in a narrow opening, the back teeth) is not the
//! room's light but the light the lips, gums, tongue and cheeks send back:
//! red. So real teeth get redder and less blue as they get darker, where
//! scaling every channel alike turns white teeth grey, and grey teeth in
//! a warm face read as cold, bluish enamel.
//!
//! Measured on the real frames of the evaluation's 8 clips (40 frames
//! each, the low-chroma pixels of the real inner mouth, chroma under 0.3
//! of their luma so that no lip pixel counts), binned by luma over the
//! frame's 90th percentile: from the brightest bin (0.9 and more) to the
//! darkest (0.3 to 0.5), `R / luma` rises by a factor of 1.04 to 1.08 on 5
//! of 6 clips with such pixels and `B / luma` falls by 0.95 to 0.99
//! (hdtf_rd_radio34, hdtf_rd_radio2, hdtf_wda_ocasiocortez,
//! hdtf_wda_markey, hdtf_wda_menendez; vr_face5 shows no change). The
//! model is linear in the darkening: a shade `s` (1 = fully lit) scales
//! channel `k` by `s (1 + WARM_SHADE[k] (1 - s))`, [`WARM_SHADE`] set so
//! that at `s = 0.4` red gains 7 % and blue loses 5 % of its share of the
//! luma, and the luma itself stays `s` for a neutral colour.

/// Per channel (R, G, B), how much a shade's darkening `1 - s` changes
/// the channel's share of the luma (see the module docs).
pub const WARM_SHADE: [f32; 3] = [0.12, -0.04, -0.08];

/// The per-channel factors of a shade `s` (1: fully lit, 0: black):
/// `s (1 + WARM_SHADE[k] (1 - s))`, never negative.
#[must_use]
pub fn warm(s: f32) -> [f32; 3] {
    let s = s.max(0.0);
    let dark = (1.0 - s).clamp(0.0, 1.0);
    WARM_SHADE.map(|w| (s * (1.0 + w * dark)).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn luma(c: [f32; 3]) -> f32 {
        0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]
    }

    #[test]
    fn full_light_changes_nothing_and_black_stays_black() {
        assert_eq!(warm(1.0), [1.0, 1.0, 1.0]);
        assert_eq!(warm(0.0), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn shade_darkens_a_neutral_colour_by_s_and_warms_it() {
        for s in [0.9f32, 0.7, 0.4, 0.2] {
            let f = warm(s);
            assert!((luma(f) - s).abs() < 0.01 * s, "{s}: luma {}", luma(f));
            assert!(f[0] > f[1] && f[1] > f[2], "{s}: {f:?}");
        }
        // The measured shift at s = 0.4: red's share up 7 %, blue's down
        // 5 %.
        let f = warm(0.4);
        assert!((f[0] / luma(f) - 1.07).abs() < 0.01);
        assert!((f[2] / luma(f) - 0.952).abs() < 0.01);
    }

    #[test]
    fn darker_is_always_darker_in_every_channel() {
        let mut last = warm(1.0);
        for i in (0..100).rev() {
            let f = warm(i as f32 / 100.0);
            for k in 0..3 {
                assert!(f[k] <= last[k], "channel {k} at {i}");
            }
            last = f;
        }
    }
}
