//! sRGB -> CIELAB (D65), the colour space the mean-shift segmentation works in.
//!
//! CIELAB is used because Euclidean distance in it is close to perceived
//! colour difference, so one range bandwidth means the same thing for bright
//! low-chroma teeth, red gums and the near-black cavity; and because it puts
//! lightness (`L*`, which shading changes) and redness (`a*`, which separates
//! enamel from lips, gums and tongue) on separate axes the classifier reads.

/// Linear-light value of each 8-bit sRGB code (IEC 61966-2-1).
fn srgb_to_linear(c: u8) -> f32 {
    let v = c as f32 / 255.0;
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB -> CIELAB through a lookup table of the 256 linear-light values.
#[derive(Debug, Clone)]
pub struct LabConverter {
    linear: [f32; 256],
}

impl Default for LabConverter {
    fn default() -> Self {
        let mut linear = [0.0; 256];
        for (i, v) in linear.iter_mut().enumerate() {
            *v = srgb_to_linear(i as u8);
        }
        LabConverter { linear }
    }
}

fn f(t: f32) -> f32 {
    const DELTA: f32 = 6.0 / 29.0;
    if t > DELTA * DELTA * DELTA {
        t.cbrt()
    } else {
        t / (3.0 * DELTA * DELTA) + 4.0 / 29.0
    }
}

impl LabConverter {
    /// `[L*, a*, b*]` of an 8-bit sRGB colour (L* in 0..100).
    #[must_use]
    pub fn lab(&self, rgb: [u8; 3]) -> [f32; 3] {
        let r = self.linear[rgb[0] as usize];
        let g = self.linear[rgb[1] as usize];
        let b = self.linear[rgb[2] as usize];
        // sRGB primaries, D65 white, normalised by the white point.
        let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
        let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
        let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
        let (fx, fy, fz) = (f(x), f(y), f(z));
        [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_colours() {
        let c = LabConverter::default();
        let w = c.lab([255, 255, 255]);
        assert!((w[0] - 100.0).abs() < 0.05 && w[1].abs() < 0.05 && w[2].abs() < 0.05);
        let k = c.lab([0, 0, 0]);
        assert!(k[0].abs() < 1e-3);
        // Pure sRGB red: L 53.24, a 80.09, b 67.20 (CIE reference values).
        let r = c.lab([255, 0, 0]);
        assert!((r[0] - 53.24).abs() < 0.1, "{r:?}");
        assert!((r[1] - 80.09).abs() < 0.2, "{r:?}");
        assert!((r[2] - 67.20).abs() < 0.2, "{r:?}");
        // Mid grey is neutral.
        let g = c.lab([128, 128, 128]);
        assert!((g[0] - 53.59).abs() < 0.1 && g[1].abs() < 0.05);
    }
}
