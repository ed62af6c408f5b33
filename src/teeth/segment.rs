//! Mean-shift segmentation of the mouth opening into teeth, gums/lips,
//! tongue and dark cavity (METHOD 4.1), and the two teeth edges it yields.
//!
//! # Mean shift
//!
//! Every pixel inside the inner-lip polygon is a point `(x, y, L*, a*, b*)`
//! of the joint spatial-range domain (Comaniciu and Meer, *Mean shift: a
//! robust approach toward feature space analysis*, 2002). The kernel is the
//! product of two **Epanechnikov** kernels, one over position with
//! bandwidth `hs` and one over CIELAB colour with bandwidth `hr`. The mean
//! shift of an Epanechnikov kernel is the plain mean of the samples inside
//! its window (its shadow is the flat kernel), so each step moves a pixel's
//! mode to the mean of the inside pixels within `hs` px and `hr` Lab units
//! of it, until it moves less than 1 % of a bandwidth. Neighbouring pixels
//! whose modes lie within `hr / 2` in colour and `hs` in position form one
//! region; regions smaller than [`SegmentParams::min_region`] join their most
//! similar neighbour.
//!
//! * Colour space: CIELAB (see [`super::lab`]): one range bandwidth means
//!   the same colour difference for bright enamel, red gums and the
//!   near-black cavity, and redness sits on its own axis.
//! * `hs` = [`SPATIAL_BANDWIDTH`] = 4 px at the working scale: a front tooth
//!   is 10-14 px wide there, so a window never spans more than one gap
//!   between teeth and the thin dark line between the upper and lower teeth
//!   (2-3 px) stays its own region.
//! * `hr` = [`RANGE_BANDWIDTH`] = 7 Lab units: about three just-noticeable
//!   differences. Shading across one tooth (a few units) is smoothed away,
//!   while enamel and gum (12-25 units apart in `a*` alone) never share a
//!   window.
//!
//! # Classes
//!
//! Regions are classified by their mean colour, with thresholds taken from
//! the photo itself so that warm or dim lighting does not break them: the
//! lip band between the outer and the inner lip contours is the photo's own
//! sample of red tissue. A two-class Otsu split of `a*` over the lip band
//! and the opening separates enamel (low `a*`) from lips, gums and tongue;
//! regions darker than [`CAVITY_REL_L`] of the opening's bright end are
//! cavity. Red regions lying mostly inside the polygon (not on its rim)
//! and below the opening's centre are tongue, other red regions gums/lips.
//! A lit tongue can fall below that split (it is paler than lipstick): when
//! the enamel candidates hold a group redder by [`TONGUE_A_GAP`] and darker
//! by [`TONGUE_L_GAP`] than the rest (a size-weighted Otsu split of their
//! `a*`), its regions that lie where a tongue lies (inside, below the
//! centre) are tongue.
//!
//! # Upper and lower teeth
//!
//! Column by column from the top, teeth pixels belong to the upper teeth
//! until a run of cavity or tongue at least [`BITE_GAP`] px long; teeth
//! after it are lower teeth. A column whose first teeth sit in the lower
//! half of the opening below cavity is lower teeth only. Teeth that touch
//! (no dark line between them) stay one upper run: a bite is not invented.
//! A connected run of teeth whose two labelled parts lie side by side
//! rather than one above the other (a row cut in two by the column rule
//! where the opening is thin and tilted) takes its majority label. The upper teeth's
//! lower edge (and the lower teeth's upper edge) is the median over the
//! columns within [`EDGE_HALF_WIDTH`] of the teeth centre (the midpoint of
//! the mouth corners).

// Parallel per-pixel arrays are indexed together on purpose.
#![allow(clippy::needless_range_loop)]

use crate::raster::{mask, GrayImage, Point, RgbImage};

use super::lab::LabConverter;

/// Spatial bandwidth `hs` at the working scale, px (see the module docs).
pub const SPATIAL_BANDWIDTH: f32 = 4.0;
/// Range bandwidth `hr` in CIELAB units (see the module docs).
pub const RANGE_BANDWIDTH: f32 = 7.0;
/// Smallest region at the working scale, px; smaller ones are merged.
pub const MIN_REGION: usize = 12;
/// Regions darker than this fraction of the opening's 95th-percentile L* are cavity.
pub const CAVITY_REL_L: f32 = 0.45;
/// Regions darker than this L* are always cavity.
pub const CAVITY_ABS_L: f32 = 22.0;
/// Cavity/tongue run separating upper from lower teeth at the working scale, px.
pub const BITE_GAP: f32 = 2.0;
/// Half width of the band of columns around the teeth centre whose edges are
/// averaged, px at the working scale.
pub const EDGE_HALF_WIDTH: f32 = 6.0;
/// Fewest upper-teeth pixels at the working scale for teeth to count as visible.
pub const MIN_TEETH_AREA: f32 = 60.0;

/// Mean-shift and classification parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentParams {
    /// Spatial bandwidth `hs`, px. Default: [`SPATIAL_BANDWIDTH`].
    pub spatial_bandwidth: f32,
    /// Range bandwidth `hr`, CIELAB units. Default: [`RANGE_BANDWIDTH`].
    pub range_bandwidth: f32,
    /// Most mean-shift steps per pixel. Default: 20.
    pub max_iterations: u32,
    /// Smallest region, px. Default: [`MIN_REGION`].
    pub min_region: usize,
    /// Image scale relative to the working scale (inter-eye / the working inter-eye distance):
    /// spatial sizes are multiplied by it. Default: 1.
    pub scale: f32,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            spatial_bandwidth: SPATIAL_BANDWIDTH,
            range_bandwidth: RANGE_BANDWIDTH,
            max_iterations: 20,
            min_region: MIN_REGION,
            scale: 1.0,
        }
    }
}

impl SegmentParams {
    /// The defaults for an image at `scale` times the working scale.
    #[must_use]
    pub fn at_scale(scale: f32) -> Self {
        let s = scale.max(0.05);
        SegmentParams {
            spatial_bandwidth: SPATIAL_BANDWIDTH * s,
            min_region: ((MIN_REGION as f32) * s * s).round().max(2.0) as usize,
            scale: s,
            ..Default::default()
        }
    }
}

/// What a pixel of the mouth shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MouthClass {
    /// Outside the inner-lip polygon.
    Outside = 0,
    /// Enamel.
    Teeth = 1,
    /// Gums or the inner part of the lips.
    GumsLips = 2,
    /// Tongue.
    Tongue = 3,
    /// The dark inside of the mouth.
    Cavity = 4,
}

impl MouthClass {
    /// A display colour for overlays and contact sheets.
    #[must_use]
    pub fn colour(self) -> [u8; 3] {
        match self {
            MouthClass::Outside => [0, 0, 0],
            MouthClass::Teeth => [250, 250, 120],
            MouthClass::GumsLips => [230, 40, 90],
            MouthClass::Tongue => [240, 130, 40],
            MouthClass::Cavity => [40, 60, 200],
        }
    }

    /// From its `u8` code (unknown codes are `Outside`).
    #[must_use]
    pub fn from_code(c: u8) -> Self {
        match c {
            1 => MouthClass::Teeth,
            2 => MouthClass::GumsLips,
            3 => MouthClass::Tongue,
            4 => MouthClass::Cavity,
            _ => MouthClass::Outside,
        }
    }
}

/// The segmentation of one mouth image.
#[derive(Debug, Clone)]
pub struct MouthSegmentation {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Class of each pixel, row-major.
    pub class: Vec<MouthClass>,
    /// Mean-shift region of each pixel (`u32::MAX` outside).
    pub region: Vec<u32>,
    /// Number of regions.
    pub regions: usize,
    /// Upper-teeth pixels (0 or 255).
    pub upper: GrayImage,
    /// Lower-teeth pixels (0 or 255).
    pub lower: GrayImage,
    /// Centre point of the upper teeth's lower edge, if upper teeth are visible.
    pub upper_edge: Option<Point>,
    /// Centre point of the lower teeth's upper edge, if lower teeth are visible.
    pub lower_edge: Option<Point>,
    /// Pixels inside the inner-lip polygon.
    pub opening_area: usize,
}

impl MouthSegmentation {
    /// Number of upper-teeth pixels.
    #[must_use]
    pub fn upper_area(&self) -> usize {
        mask::count(&self.upper)
    }

    /// Number of lower-teeth pixels.
    #[must_use]
    pub fn lower_area(&self) -> usize {
        mask::count(&self.lower)
    }
}

/// Runs mean-shift filtering: the converged mode `(x, y, L, a, b)` of every
/// pixel with `inside[i]` (others get their own position and colour).
///
/// Window sums visit pixels in row-major order, exactly as
/// [`mean_shift_reference`] does, so the two agree bit for bit.
#[must_use]
pub fn mean_shift_filter(
    lab: &[[f32; 3]],
    width: usize,
    height: usize,
    inside: &[bool],
    hs: f32,
    hr: f32,
    max_iterations: u32,
) -> Vec<[f32; 5]> {
    mean_shift_impl(lab, width, height, inside, hs, hr, max_iterations, true)
}

/// The obvious mean shift over all pixels (no window bounds): the reference
/// [`mean_shift_filter`] is tested against.
#[must_use]
pub fn mean_shift_reference(
    lab: &[[f32; 3]],
    width: usize,
    height: usize,
    inside: &[bool],
    hs: f32,
    hr: f32,
    max_iterations: u32,
) -> Vec<[f32; 5]> {
    mean_shift_impl(lab, width, height, inside, hs, hr, max_iterations, false)
}

#[allow(clippy::too_many_arguments)]
fn mean_shift_impl(
    lab: &[[f32; 3]],
    width: usize,
    height: usize,
    inside: &[bool],
    hs: f32,
    hr: f32,
    max_iterations: u32,
    windowed: bool,
) -> Vec<[f32; 5]> {
    let (hs2, hr2) = (hs * hs, hr * hr);
    let mut out = Vec::with_capacity(width * height);
    for i in 0..width * height {
        let (px, py) = ((i % width) as f32, (i / width) as f32);
        let mut m = [px, py, lab[i][0], lab[i][1], lab[i][2]];
        if !inside[i] {
            out.push(m);
            continue;
        }
        for _ in 0..max_iterations {
            let (y0, y1, x0, x1) = if windowed {
                (
                    (m[1] - hs).ceil().max(0.0) as usize,
                    ((m[1] + hs).floor() as i64).min(height as i64 - 1),
                    (m[0] - hs).ceil().max(0.0) as usize,
                    ((m[0] + hs).floor() as i64).min(width as i64 - 1),
                )
            } else {
                (0, height as i64 - 1, 0, width as i64 - 1)
            };
            let mut sum = [0f32; 5];
            let mut n = 0u32;
            if y1 >= 0 && x1 >= 0 {
                for qy in y0..=y1 as usize {
                    for qx in x0..=x1 as usize {
                        let q = qy * width + qx;
                        if !inside[q] {
                            continue;
                        }
                        let (dx, dy) = (qx as f32 - m[0], qy as f32 - m[1]);
                        if dx * dx + dy * dy > hs2 {
                            continue;
                        }
                        let c = lab[q];
                        let (dl, da, db) = (c[0] - m[2], c[1] - m[3], c[2] - m[4]);
                        if dl * dl + da * da + db * db > hr2 {
                            continue;
                        }
                        sum[0] += qx as f32;
                        sum[1] += qy as f32;
                        sum[2] += c[0];
                        sum[3] += c[1];
                        sum[4] += c[2];
                        n += 1;
                    }
                }
            }
            if n == 0 {
                break;
            }
            let inv = 1.0 / n as f32;
            let next = sum.map(|s| s * inv);
            let ds = ((next[0] - m[0]).powi(2) + (next[1] - m[1]).powi(2)) / hs2;
            let dr =
                ((next[2] - m[2]).powi(2) + (next[3] - m[3]).powi(2) + (next[4] - m[4]).powi(2))
                    / hr2;
            m = next;
            if ds + dr < 1e-4 {
                break;
            }
        }
        out.push(m);
    }
    out
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[parent[i as usize] as usize];
        parent[i as usize] = p;
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
}

/// Groups the filtered pixels into regions: returns the region id of every
/// pixel (`u32::MAX` outside) and the number of regions.
fn cluster(
    modes: &[[f32; 5]],
    lab: &[[f32; 3]],
    width: usize,
    height: usize,
    inside: &[bool],
    params: &SegmentParams,
) -> (Vec<u32>, usize) {
    let n = width * height;
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let (hs2, hr2) = (
        params.spatial_bandwidth.powi(2),
        (params.range_bandwidth * 0.5).powi(2),
    );
    let close = |a: &[f32; 5], b: &[f32; 5]| {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) <= hs2
            && (a[2] - b[2]).powi(2) + (a[3] - b[3]).powi(2) + (a[4] - b[4]).powi(2) <= hr2
    };
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            if !inside[i] {
                continue;
            }
            if x + 1 < width && inside[i + 1] && close(&modes[i], &modes[i + 1]) {
                union(&mut parent, i as u32, i as u32 + 1);
            }
            if y + 1 < height && inside[i + width] && close(&modes[i], &modes[i + width]) {
                union(&mut parent, i as u32, (i + width) as u32);
            }
        }
    }
    // Merge small regions into their most similar neighbour (a few passes).
    for _ in 0..4 {
        let mut size = vec![0usize; n];
        let mut sum = vec![[0f32; 3]; n];
        for i in 0..n {
            if inside[i] {
                let r = find(&mut parent, i as u32) as usize;
                size[r] += 1;
                for k in 0..3 {
                    sum[r][k] += lab[i][k];
                }
            }
        }
        let mean = |r: usize| sum[r].map(|s| s / size[r].max(1) as f32);
        let mut best: Vec<Option<(f32, u32)>> = vec![None; n];
        for y in 0..height {
            for x in 0..width {
                let i = y * width + x;
                if !inside[i] {
                    continue;
                }
                let ri = find(&mut parent, i as u32);
                for j in [
                    (x + 1 < width).then(|| i + 1),
                    (y + 1 < height).then(|| i + width),
                ]
                .into_iter()
                .flatten()
                {
                    if !inside[j] {
                        continue;
                    }
                    let rj = find(&mut parent, j as u32);
                    if ri == rj {
                        continue;
                    }
                    let (mi, mj) = (mean(ri as usize), mean(rj as usize));
                    let d =
                        (mi[0] - mj[0]).powi(2) + (mi[1] - mj[1]).powi(2) + (mi[2] - mj[2]).powi(2);
                    for (a, b) in [(ri, rj), (rj, ri)] {
                        if size[a as usize] < params.min_region
                            && best[a as usize].map_or(true, |(bd, _)| d < bd)
                        {
                            best[a as usize] = Some((d, b));
                        }
                    }
                }
            }
        }
        let mut merged = false;
        for r in 0..n {
            if let Some((_, b)) = best[r] {
                union(&mut parent, r as u32, b);
                merged = true;
            }
        }
        if !merged {
            break;
        }
    }
    let mut id = vec![u32::MAX; n];
    let mut remap = vec![u32::MAX; n];
    let mut count = 0u32;
    for i in 0..n {
        if inside[i] {
            let r = find(&mut parent, i as u32) as usize;
            if remap[r] == u32::MAX {
                remap[r] = count;
                count += 1;
            }
            id[i] = remap[r];
        }
    }
    (id, count as usize)
}

/// Smallest `a*` gap between the means of the redder and the whiter part
/// of the enamel candidates for the redder part to be a tongue (a lit
/// tongue's `a*` can fall below the lips' Otsu split): enamel spans a few
/// units (white front teeth to shaded side teeth), a tongue sits 10-15 above.
pub const TONGUE_A_GAP: f32 = 8.0;

/// Smallest `L*` by which that redder part must be darker than the whiter
/// one: a tongue is darker than enamel, while teeth tinted by the lips'
/// reflection are not.
pub const TONGUE_L_GAP: f32 = 8.0;

/// The largest `a*` of enamel when the enamel candidates (regions' mean
/// `a*`, mean `L*`, size) hold a redder, darker group (a tongue the lips'
/// Otsu split let through): the size-weighted Otsu split of their `a*`,
/// taken only when the two groups lie [`TONGUE_A_GAP`] apart in `a*` and
/// the redder one [`TONGUE_L_GAP`] darker. `None`: one group.
fn tongue_split(candidates: &[(f32, f32, usize)]) -> Option<f32> {
    let mut c = candidates.to_vec();
    c.sort_by(|x, y| x.0.total_cmp(&y.0));
    let total: f64 = c.iter().map(|x| x.2 as f64).sum();
    let (mut best, mut best_var) = (None, 0.0);
    let (mut w0, mut sa0, mut sl0) = (0.0f64, 0.0f64, 0.0f64);
    let sa: f64 = c.iter().map(|x| x.0 as f64 * x.2 as f64).sum();
    let sl: f64 = c.iter().map(|x| x.1 as f64 * x.2 as f64).sum();
    for k in 0..c.len().saturating_sub(1) {
        let n = c[k].2 as f64;
        w0 += n;
        sa0 += c[k].0 as f64 * n;
        sl0 += c[k].1 as f64 * n;
        let w1 = total - w0;
        let (m0, m1) = (sa0 / w0, (sa - sa0) / w1);
        let var = w0 * w1 * (m1 - m0) * (m1 - m0);
        if var > best_var {
            best_var = var;
            let (l0, l1) = (sl0 / w0, (sl - sl0) / w1);
            best = Some((c[k].0, m1 - m0, l0 - l1));
        }
    }
    let (split, gap_a, gap_l) = best?;
    (gap_a >= f64::from(TONGUE_A_GAP) && gap_l >= f64::from(TONGUE_L_GAP)).then_some(split)
}

/// Otsu's threshold of `values` over `[lo, hi)` in `bins` bins.
fn otsu(values: &[f32], lo: f32, hi: f32, bins: usize) -> Option<f32> {
    if values.len() < 2 {
        return None;
    }
    let mut hist = vec![0f64; bins];
    let w = (hi - lo) / bins as f32;
    for &v in values {
        let b = (((v - lo) / w).floor().max(0.0) as usize).min(bins - 1);
        hist[b] += 1.0;
    }
    let total: f64 = hist.iter().sum();
    let sum_all: f64 = hist.iter().enumerate().map(|(i, h)| i as f64 * h).sum();
    let (mut w0, mut s0, mut best, mut best_t) = (0.0, 0.0, -1.0, None);
    for (t, h) in hist.iter().enumerate() {
        w0 += h;
        s0 += t as f64 * h;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (s0 / w0, (sum_all - s0) / w1);
        let between = w0 * w1 * (m0 - m1).powi(2);
        if between > best {
            best = between;
            best_t = Some(t);
        }
    }
    best_t.map(|t| lo + (t as f32 + 1.0) * w)
}

fn percentile(v: &mut [f32], p: f32) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let k = ((v.len() - 1) as f32 * p).round() as usize;
    v[k]
}

/// The 8-connected components of the pixels where `on` holds (`w` x `h`,
/// row-major), each as its pixel indices.
fn components(on: &[bool], w: usize, h: usize) -> Vec<Vec<usize>> {
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    for start in 0..w * h {
        if seen[start] || !on[start] {
            continue;
        }
        let mut stack = vec![start];
        let mut comp = Vec::new();
        seen[start] = true;
        while let Some(i) = stack.pop() {
            comp.push(i);
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if !seen[j] && on[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        out.push(comp);
    }
    out
}

/// Removes 8-connected components of `m` smaller than `min` pixels.
fn drop_small_components(m: &mut GrayImage, min: usize) {
    let (w, h) = (m.width() as usize, m.height() as usize);
    let on: Vec<bool> = m.as_raw().iter().map(|&v| v >= 128).collect();
    let raw = m.as_mut();
    for comp in components(&on, w, h) {
        if comp.len() < min {
            for i in comp {
                raw[i] = 0;
            }
        }
    }
}

/// Gives each connected run of teeth whose upper- and lower-labelled parts
/// lie side by side (their rows overlap by more than half the shorter
/// part's height) the label of its majority. The column rule decides each
/// column alone, so a row of teeth seen in a thin, tilted opening can be
/// cut into an "upper" end and a "lower" rest; a real bite (upper part
/// above the lower one) keeps its split.
fn unify_side_by_side_rows(upper: &mut GrayImage, lower: &mut GrayImage) {
    let (w, h) = (upper.width() as usize, upper.height() as usize);
    let on: Vec<bool> = upper
        .as_raw()
        .iter()
        .zip(lower.as_raw())
        .map(|(&u, &l)| u >= 128 || l >= 128)
        .collect();
    for comp in components(&on, w, h) {
        let rows = |m: &GrayImage| {
            let ys = comp
                .iter()
                .filter(|&&i| m.as_raw()[i] >= 128)
                .map(|&i| i / w);
            let n = ys.clone().count();
            (n, ys.clone().min(), ys.max())
        };
        let (nu, Some(u0), Some(u1)) = rows(upper) else {
            continue;
        };
        let (nl, Some(l0), Some(l1)) = rows(lower) else {
            continue;
        };
        let overlap = (u1.min(l1) + 1).saturating_sub(u0.max(l0));
        let shorter = (u1 - u0 + 1).min(l1 - l0 + 1);
        if 2 * overlap <= shorter {
            continue; // stacked: a bite
        }
        let to_upper = nu > nl;
        for &i in &comp {
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            let (u, l) = if to_upper { (255, 0) } else { (0, 255) };
            upper.put_pixel(x, y, image::Luma([u]));
            lower.put_pixel(x, y, image::Luma([l]));
        }
    }
}

/// The median of `v` (the mean of the middle two for an even count), None
/// for none.
pub(super) fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Segments the mouth opening of `img` (any image in which the mouth is
/// upright, normally a face-aligned mouth crop).
///
/// `inner_lip` and `outer_lip` are the lip contours in `img` coordinates;
/// `teeth_centre_x` is the x of the teeth centre (the mouth corners'
/// midpoint). Never fails: a closed mouth gives an empty segmentation with
/// no edges.
#[must_use]
pub fn segment_mouth(
    img: &RgbImage,
    inner_lip: &[Point],
    outer_lip: &[Point],
    teeth_centre_x: f32,
    params: &SegmentParams,
) -> MouthSegmentation {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let n = w * h;
    let inner = mask::polygon(img.width(), img.height(), inner_lip);
    let inside: Vec<bool> = inner.as_raw().iter().map(|&v| v >= 128).collect();
    let opening_area = inside.iter().filter(|&&b| b).count();
    let conv = LabConverter::default();
    let lab: Vec<[f32; 3]> = img.pixels().map(|p| conv.lab(p.0)).collect();

    let modes = mean_shift_filter(
        &lab,
        w,
        h,
        &inside,
        params.spatial_bandwidth,
        params.range_bandwidth,
        params.max_iterations,
    );
    let (region, regions) = cluster(&modes, &lab, w, h, &inside, params);

    // Per-region statistics.
    let s = params.scale;
    let rim_px = (2.5 * s).round().max(1.0) as i32;
    let interior = mask::morph(&inner, -rim_px);
    let mut size = vec![0usize; regions];
    let mut sum = vec![[0f32; 3]; regions];
    let mut rim = vec![0usize; regions];
    let mut sum_y = vec![0f32; regions];
    let (mut open_y, mut open_n) = (0f32, 0usize);
    for i in 0..n {
        if inside[i] {
            open_y += (i / w) as f32;
            open_n += 1;
        }
        let r = region[i];
        if r == u32::MAX {
            continue;
        }
        let r = r as usize;
        size[r] += 1;
        sum_y[r] += (i / w) as f32;
        for k in 0..3 {
            sum[r][k] += lab[i][k];
        }
        if interior.as_raw()[i] < 128 {
            rim[r] += 1;
        }
    }
    let mean: Vec<[f32; 3]> = (0..regions)
        .map(|r| sum[r].map(|v| v / size[r].max(1) as f32))
        .collect();

    // The photo's own red-tissue sample: the lip band.
    let outer = mask::polygon(img.width(), img.height(), outer_lip);
    let inner_grown = mask::morph(&inner, (1.5 * s).round().max(1.0) as i32);
    let mut lip_a = Vec::new();
    let mut lip_l = Vec::new();
    for i in 0..n {
        if outer.as_raw()[i] >= 128 && inner_grown.as_raw()[i] < 128 {
            lip_a.push(lab[i][1]);
            lip_l.push(lab[i][0]);
        }
    }
    let mut open_l: Vec<f32> = (0..n).filter(|&i| inside[i]).map(|i| lab[i][0]).collect();
    let l_ref = percentile(&mut open_l, 0.95);
    let cavity_l = (CAVITY_REL_L * l_ref).max(CAVITY_ABS_L);
    let lip_a_med = percentile(&mut lip_a.clone(), 0.5);
    let lip_l_med = percentile(&mut lip_l, 0.5);
    let mut pool: Vec<f32> = lip_a.clone();
    pool.extend(
        (0..n)
            .filter(|&i| inside[i] && lab[i][0] >= cavity_l)
            .map(|i| lab[i][1]),
    );
    let a_split = otsu(&pool, -20.0, 60.0, 160)
        .unwrap_or(lip_a_med - 8.0)
        .min(lip_a_med - 4.0);

    let open_centre_y = open_y / open_n.max(1) as f32;
    // Mostly inside the polygon (not on its rim) and below the opening's
    // centre: where a tongue lies.
    let tongue_like = |r: usize| {
        (rim[r] as f32) < 0.4 * size[r] as f32 && sum_y[r] / size[r].max(1) as f32 > open_centre_y
    };
    let enamel = |r: usize| {
        let [l, a, _b] = mean[r];
        l >= cavity_l && a < a_split && l >= lip_l_med - 5.0
    };
    let candidates: Vec<(f32, f32, usize)> = (0..regions)
        .filter(|&r| enamel(r))
        .map(|r| (mean[r][1], mean[r][0], size[r]))
        .collect();
    let enamel_a_max = tongue_split(&candidates).unwrap_or(f32::INFINITY);
    let region_class: Vec<MouthClass> = (0..regions)
        .map(|r| {
            let [l, a, _b] = mean[r];
            if l < cavity_l {
                MouthClass::Cavity
            } else if enamel(r) && !(a > enamel_a_max && tongue_like(r)) {
                MouthClass::Teeth
            } else if tongue_like(r) {
                MouthClass::Tongue
            } else {
                MouthClass::GumsLips
            }
        })
        .collect();
    let class: Vec<MouthClass> = region
        .iter()
        .map(|&r| {
            if r == u32::MAX {
                MouthClass::Outside
            } else {
                region_class[r as usize]
            }
        })
        .collect();

    // Upper and lower teeth, column by column.
    let gap_min = (BITE_GAP * s).round().max(1.0) as usize;
    let mut upper = GrayImage::new(img.width(), img.height());
    let mut lower = GrayImage::new(img.width(), img.height());
    for x in 0..w {
        let ys: Vec<usize> = (0..h).filter(|&y| inside[y * w + x]).collect();
        let (Some(&top), Some(&bot)) = (ys.first(), ys.last()) else {
            continue;
        };
        let mid = (top + bot) as f32 / 2.0;
        let mut side: Option<bool> = None; // Some(true) = upper
        let mut gap = 0usize;
        let mut dark_above = 0usize;
        for &y in &ys {
            match class[y * w + x] {
                MouthClass::Teeth => {
                    let s_upper = match side {
                        None => !(y as f32 > mid && dark_above >= gap_min),
                        Some(true) => gap < gap_min,
                        Some(false) => false,
                    };
                    side = Some(s_upper);
                    gap = 0;
                    let m = if s_upper { &mut upper } else { &mut lower };
                    m.put_pixel(x as u32, y as u32, image::Luma([255]));
                }
                MouthClass::Cavity => {
                    if side.is_some() {
                        gap += 1;
                    } else {
                        dark_above += 1;
                    }
                }
                MouthClass::Tongue if side.is_some() => gap += 1,
                _ => {}
            }
        }
    }
    unify_side_by_side_rows(&mut upper, &mut lower);
    let min_comp = 3 * params.min_region;
    drop_small_components(&mut upper, min_comp);
    drop_small_components(&mut lower, min_comp);

    // Edges at the teeth centre.
    let half = (EDGE_HALF_WIDTH * s).max(1.0);
    let x0 = (teeth_centre_x - half).round().max(0.0) as usize;
    let x1 = ((teeth_centre_x + half).round() as i64).clamp(0, w as i64 - 1) as usize;
    let ncols = (x1 + 1).saturating_sub(x0).max(1);
    let mut up_ys = Vec::new();
    let mut lo_ys = Vec::new();
    for x in x0..=x1.min(w.saturating_sub(1)) {
        if let Some(y) = (0..h)
            .rev()
            .find(|&y| upper.get_pixel(x as u32, y as u32).0[0] >= 128)
        {
            up_ys.push(y as f32 + 0.5);
        }
        if let Some(y) = (0..h).find(|&y| lower.get_pixel(x as u32, y as u32).0[0] >= 128) {
            lo_ys.push(y as f32 - 0.5);
        }
    }
    let min_area = (MIN_TEETH_AREA * s * s) as usize;
    let upper_edge = (up_ys.len() * 2 >= ncols && mask::count(&upper) >= min_area)
        .then(|| median(up_ys))
        .flatten()
        .map(|y| Point::new(teeth_centre_x, y));
    let lower_edge = (lo_ys.len() * 2 >= ncols && mask::count(&lower) >= min_area / 2)
        .then(|| median(lo_ys))
        .flatten()
        .map(|y| Point::new(teeth_centre_x, y));

    MouthSegmentation {
        width: img.width(),
        height: img.height(),
        class,
        region,
        regions,
        upper,
        lower,
        upper_edge,
        lower_edge,
        opening_area,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn windowed_mean_shift_equals_the_full_scan(
            seed in proptest::collection::vec(0u8..=255, 3 * 12 * 10),
            hole in 0usize..120,
            hs in 1.0f32..4.0,
            hr in 3.0f32..30.0,
        ) {
            let (w, h) = (12, 10);
            let conv = LabConverter::default();
            let lab: Vec<[f32; 3]> = seed.chunks_exact(3).map(|c| conv.lab([c[0], c[1], c[2]])).collect();
            let inside: Vec<bool> = (0..w * h).map(|i| i != hole && (i % 7 != 3)).collect();
            let fast = mean_shift_filter(&lab, w, h, &inside, hs, hr, 10);
            let slow = mean_shift_reference(&lab, w, h, &inside, hs, hr, 10);
            prop_assert_eq!(fast, slow);
        }
    }

    #[test]
    fn a_redder_darker_group_of_enamel_candidates_is_split_off() {
        // The radio34 frame's regions: enamel (a* 1-12, L 60-93) and a lit
        // tongue (a* 21, L 52) that the lips' split let through.
        let teeth = [
            (1.4, 71.2, 22),
            (2.9, 87.0, 44),
            (11.2, 60.7, 29),
            (7.3, 82.9, 51),
        ];
        let mut c: Vec<(f32, f32, usize)> = teeth.to_vec();
        c.push((21.3, 51.6, 452));
        let split = tongue_split(&c).expect("a tongue");
        assert!((11.2..21.3).contains(&split), "{split}");
        // Enamel alone: no split.
        assert_eq!(tongue_split(&teeth), None);
        // Redder but as light (teeth tinted by the lips): no split.
        let mut tinted = teeth.to_vec();
        tinted.push((21.3, 80.0, 100));
        assert_eq!(tongue_split(&tinted), None);
        // Darker but hardly redder (shaded side teeth): no split.
        let mut shaded = teeth.to_vec();
        shaded.push((10.0, 50.0, 100));
        assert_eq!(tongue_split(&shaded), None);
        assert_eq!(tongue_split(&[]), None);
        assert_eq!(tongue_split(&[(3.0, 80.0, 10)]), None);
    }

    #[test]
    fn two_flat_colours_become_two_regions_and_classes() {
        // A synthetic mouth: white enamel on top, dark cavity below, red lips around.
        let (w, h) = (60u32, 40u32);
        let mut img = RgbImage::from_pixel(w, h, image::Rgb([200, 90, 100]));
        let inner = [
            Point::new(10.0, 10.0),
            Point::new(50.0, 10.0),
            Point::new(50.0, 30.0),
            Point::new(10.0, 30.0),
        ];
        let outer = [
            Point::new(2.0, 2.0),
            Point::new(58.0, 2.0),
            Point::new(58.0, 38.0),
            Point::new(2.0, 38.0),
        ];
        for y in 10..31 {
            for x in 10..51 {
                let c = if y < 20 {
                    [235, 230, 215]
                } else {
                    [25, 10, 12]
                };
                img.put_pixel(x, y, image::Rgb(c));
            }
        }
        let seg = segment_mouth(&img, &inner, &outer, 30.0, &SegmentParams::default());
        assert_eq!(seg.class[(15 * w + 30) as usize], MouthClass::Teeth);
        assert_eq!(seg.class[(25 * w + 30) as usize], MouthClass::Cavity);
        let e = seg.upper_edge.expect("upper edge");
        assert!((e.y - 19.5).abs() < 0.6, "{e:?}");
        assert!(seg.lower_edge.is_none());

        // Lower teeth below the cavity: a second edge, and the two layers apart.
        for y in 26..31 {
            for x in 10..51 {
                img.put_pixel(x, y, image::Rgb([230, 225, 210]));
            }
        }
        let seg = segment_mouth(&img, &inner, &outer, 30.0, &SegmentParams::default());
        let l = seg.lower_edge.expect("lower edge");
        assert!((l.y - 25.5).abs() < 0.6, "{l:?}");
        assert_eq!(seg.upper.get_pixel(30, 27).0[0], 0);
        assert_eq!(seg.lower.get_pixel(30, 27).0[0], 255);
        assert_eq!(seg.lower.get_pixel(30, 15).0[0], 0);
    }

    fn rect(m: &mut GrayImage, x0: u32, x1: u32, y0: u32, y1: u32) {
        for y in y0..y1 {
            for x in x0..x1 {
                m.put_pixel(x, y, image::Luma([255]));
            }
        }
    }

    #[test]
    fn a_row_cut_side_by_side_takes_its_majority_label() {
        let (mut up, mut lo) = (GrayImage::new(40, 20), GrayImage::new(40, 20));
        // One row of teeth at rows 10..14: its left end labelled upper, the
        // (larger) rest lower; a separate upper strip above it.
        rect(&mut up, 5, 12, 10, 14);
        rect(&mut lo, 12, 35, 10, 14);
        rect(&mut up, 10, 30, 3, 5);
        unify_side_by_side_rows(&mut up, &mut lo);
        assert_eq!(mask::count(&lo), 30 * 4);
        assert_eq!(mask::count(&up), 20 * 2);
        assert_eq!(up.get_pixel(6, 11).0[0], 0);
    }

    #[test]
    fn a_touching_bite_keeps_its_split() {
        let (mut up, mut lo) = (GrayImage::new(40, 20), GrayImage::new(40, 20));
        rect(&mut up, 5, 35, 4, 9);
        rect(&mut lo, 5, 35, 9, 16);
        let (u, l) = (up.clone(), lo.clone());
        unify_side_by_side_rows(&mut up, &mut lo);
        assert_eq!(up, u);
        assert_eq!(lo, l);
    }
}
