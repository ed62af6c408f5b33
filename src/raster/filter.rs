//! Box means over float planes: the one neighbourhood filter the mouth
//! segmentation, the tongue's texture measurement and the built-in
//! tongue's texture synthesis share, so that what is synthesised is
//! measured by the same filter that measured the photos.

/// Mean over a (2r+1)^2 box, edges clamped; separable running sums.
#[must_use]
pub fn box_mean(src: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    if r == 0 {
        return src.to_vec();
    }
    let pass = |src: &[f32], len: usize, count: usize, stride: usize, step: usize| {
        let mut out = vec![0f32; src.len()];
        for line in 0..count {
            let at = |k: isize| {
                let k = k.clamp(0, len as isize - 1) as usize;
                src[line * stride + k * step]
            };
            let mut acc: f32 = (-(r as isize)..=r as isize).map(at).sum();
            for k in 0..len {
                out[line * stride + k * step] = acc / (2 * r + 1) as f32;
                acc += at(k as isize + r as isize + 1) - at(k as isize - r as isize);
            }
        }
        out
    };
    let horizontal = pass(src, w, h, w, 1);
    pass(&horizontal, h, w, 1, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn box_mean_slow(src: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
        let r = r as isize;
        (0..src.len())
            .map(|i| {
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                let mut s = 0.0;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let nx = (x + dx).clamp(0, w as isize - 1) as usize;
                        let ny = (y + dy).clamp(0, h as isize - 1) as usize;
                        s += src[ny * w + nx];
                    }
                }
                s / ((2 * r + 1) * (2 * r + 1)) as f32
            })
            .collect()
    }

    proptest! {
        #[test]
        fn box_mean_matches_brute_force(
            w in 1usize..10, h in 1usize..10, r in 0usize..4, vals in prop::collection::vec(0f32..100.0, 100)
        ) {
            let v = &vals[..w * h];
            let fast = box_mean(v, w, h, r);
            let slow = box_mean_slow(v, w, h, r);
            for (a, b) in fast.iter().zip(&slow) {
                prop_assert!((a - b).abs() < 1e-2, "{} vs {}", a, b);
            }
        }
    }
}
