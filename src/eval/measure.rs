//! The measures: per frame, an output against the real frame in the mouth
//! box of the clip ([`MouthBox`]), accumulated per method over the clip
//! into its [`MethodScores`] (see the protocol's docs for each measure).

use serde::Serialize;

use super::c2st::{c2st_accuracy, MouthPatch};
use super::hole::segment_inner_mouth;
use super::metrics::{laplacian_variance, psnr, ssim, TemporalError};
use super::tongue::{TongueAgreement, TongueTally};
use crate::face::mouth::mouth_ellipse;
use crate::face::Landmarks;
use crate::raster::{GrayImage, Point, RgbImage};
use crate::teeth::{MouthClass, MouthSegmentation};

/// Erosion of the inner-lip polygon for the sharpness measure, px (keeps
/// the lip edge, which every method copies from the frame, out of it).
pub const SHARPNESS_EROSION: i32 = 3;

/// The rectangle the clip's measures run in (frame px).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct MouthBox {
    pub(super) x: u32,
    pub(super) y: u32,
    pub(super) w: u32,
    pub(super) h: u32,
}

impl MouthBox {
    pub(super) fn of_clip(lms: &[Option<Landmarks>], fw: u32, fh: u32) -> MouthBox {
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        let mut eyes: Vec<f32> = Vec::new();
        for lm in lms.iter().flatten() {
            let (c, rx, ry) = mouth_ellipse(lm, 1.25, 4.0);
            x0 = x0.min(c.x - rx);
            x1 = x1.max(c.x + rx);
            y0 = y0.min(c.y - ry);
            y1 = y1.max(c.y + ry);
            eyes.push(lm.inter_eye_distance());
        }
        eyes.sort_by(f32::total_cmp);
        let eye = eyes.get(eyes.len() / 2).copied().unwrap_or(0.0);
        // Room for the SSIM window (radius 5) and the contact sheet's crops.
        let margin = (0.35 * eye).max(8.0);
        let bx0 = (x0 - margin).floor().max(0.0) as u32;
        let by0 = (y0 - margin).floor().max(0.0) as u32;
        let bx1 = ((x1 + margin).ceil().max(0.0) as u32).min(fw);
        let by1 = ((y1 + margin).ceil().max(0.0) as u32).min(fh);
        MouthBox {
            x: bx0.min(fw.saturating_sub(1)),
            y: by0.min(fh.saturating_sub(1)),
            w: bx1.saturating_sub(bx0).max(1),
            h: by1.saturating_sub(by0).max(1),
        }
    }

    pub(super) fn crop(&self, img: &RgbImage) -> RgbImage {
        image::imageops::crop_imm(img, self.x, self.y, self.w, self.h).to_image()
    }

    pub(super) fn landmarks(&self, lm: &Landmarks) -> Landmarks {
        let mut out = *lm;
        for p in out.0.iter_mut() {
            *p = Point::new(p.x - self.x as f32, p.y - self.y as f32);
        }
        out
    }
}

/// The measures of one method on one clip (`NaN`: not measurable, written
/// as JSON `null`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodScores {
    /// Mean PSNR in the hole ([`emptied_region`](crate::eval::protocol::emptied_region)), dB.
    pub psnr: f64,
    /// Mean SSIM in the hole.
    pub ssim: f64,
    /// Mean PSNR in the mouth ellipse, dB.
    pub psnr_ellipse: f64,
    /// Mean SSIM in the mouth ellipse.
    pub ssim_ellipse: f64,
    /// Laplacian variance in the eroded inner-lip polygon, relative to the
    /// real frames'.
    pub sharpness_ratio: f64,
    /// Mean `|(O_t - O_t-1) - (G_t - G_t-1)|` in the hole, 8-bit levels.
    pub temporal_error: f64,
    /// Mean `|O_t - O_t-1|` in the hole.
    pub motion: f64,
    /// Mean `|G_t - G_t-1|` in the hole (the same for every method).
    pub real_motion: f64,
    /// Mean teeth-edge error, frame px (`None`: no teeth in the real frames).
    pub teeth_edge_px: Option<f64>,
    /// Median over the measured frames of each frame's mean teeth-edge
    /// error, frame px (`None`: no teeth in the real frames): a few frames
    /// with the teeth far off weigh less than in the mean.
    pub teeth_edge_median_px: Option<f64>,
    /// The teeth-edge error by row (`None`: no teeth in the real frames).
    pub teeth_rows: Option<TeethRowScores>,
    /// Held-out accuracy of the classifier telling the real inner mouths
    /// from the method's ([`super::c2st`]; 0.5: indistinguishable).
    pub c2st_accuracy: f64,
    /// Where the output shows a tongue against where the real frames do,
    /// and the colour difference where both do ([`super::tongue`]; `None`:
    /// the clip has no timing).
    pub tongue: Option<TongueAgreement>,
}

/// One teeth row's edge compared column by column (see
/// [`teeth_edge_rows`]), in crop px.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RowEdges {
    /// Columns where the real crop shows this row.
    pub columns: usize,
    /// Of those, columns where the output shows none of it (counted from
    /// the searched polygon's top, resp. bottom).
    pub missing: usize,
    /// Sum of the output's edge minus the real one (positive: the output's
    /// edge lies lower in the image).
    pub signed: f64,
    /// Sum of the absolute differences.
    pub abs: f64,
    /// Sum of the output's edge minus the real one over the columns where
    /// the output shows the row (the placement, apart from visibility).
    pub shown_signed: f64,
}

impl RowEdges {
    fn push(&mut self, out: Option<usize>, fallback: usize, real: usize) {
        let d = out.unwrap_or(fallback) as f64 - real as f64;
        self.columns += 1;
        self.missing += usize::from(out.is_none());
        self.signed += d;
        self.abs += d.abs();
        if out.is_some() {
            self.shown_signed += d;
        }
    }

    fn add(&mut self, o: &RowEdges, scale: f64) {
        self.columns += o.columns;
        self.missing += o.missing;
        self.signed += o.signed * scale;
        self.abs += o.abs * scale;
        self.shown_signed += o.shown_signed * scale;
    }

    fn score(&self) -> RowScore {
        let n = self.columns as f64;
        let of = |v: f64| if self.columns > 0 { v / n } else { f64::NAN };
        RowScore {
            columns: self.columns,
            bias_px: of(self.signed),
            error_px: of(self.abs),
            missing: of(self.missing as f64),
            shown_bias_px: if self.columns > self.missing {
                self.shown_signed / (self.columns - self.missing) as f64
            } else {
                f64::NAN
            },
        }
    }
}

/// The upper and the lower teeth rows' edges compared (see
/// [`teeth_edge_rows`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TeethEdgeRows {
    /// The upper teeth's lower edge.
    pub upper: RowEdges,
    /// The lower teeth's upper edge.
    pub lower: RowEdges,
}

/// One row's teeth-edge error over a clip, frame px.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RowScore {
    /// Columns measured (over all measured frames).
    pub columns: usize,
    /// Mean of the output's edge minus the real one, frame px (positive:
    /// the output's edge lies lower in the image; `NaN`: no column).
    pub bias_px: f64,
    /// Mean absolute difference, frame px.
    pub error_px: f64,
    /// Share of the columns where the output shows none of the row.
    pub missing: f64,
    /// Mean of the output's edge minus the real one over the columns where
    /// the output shows the row (`NaN`: it shows it in none).
    pub shown_bias_px: f64,
}

/// The teeth-edge error of a method on a clip by row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TeethRowScores {
    /// The upper teeth's lower (incisal) edge.
    pub upper: RowScore,
    /// The lower teeth's upper edge.
    pub lower: RowScore,
}

/// Column by column, the teeth edges of `out` against `real`
/// (segmentations of the same crop), by row: where `real` shows upper
/// teeth, the lowest upper-teeth pixel of each; where it shows lower teeth,
/// the highest lower-teeth pixel. A column where `out` shows none of the
/// row counts from the top (upper row) or bottom (lower row) of the
/// searched polygon. Empty when the crops differ in size or `real` shows
/// no teeth.
#[must_use]
pub fn teeth_edge_rows(real: &MouthSegmentation, out: &MouthSegmentation) -> TeethEdgeRows {
    let mut rows = TeethEdgeRows::default();
    let (w, h) = (real.width as usize, real.height as usize);
    if (out.width as usize, out.height as usize) != (w, h) {
        return rows;
    }
    let on = |m: &GrayImage, x: usize, y: usize| m.as_raw()[y * w + x] >= 128;
    for x in 0..w {
        let mut opening = (0..h).filter(|&y| real.class[y * w + x] != MouthClass::Outside);
        let Some(top) = opening.next() else {
            continue;
        };
        let bottom = opening.next_back().unwrap_or(top);
        if real.upper_edge.is_some() {
            if let Some(g) = (0..h).rev().find(|&y| on(&real.upper, x, y)) {
                let o = (0..h).rev().find(|&y| on(&out.upper, x, y));
                rows.upper.push(o, top, g);
            }
        }
        if real.lower_edge.is_some() {
            if let Some(g) = (0..h).find(|&y| on(&real.lower, x, y)) {
                let o = (0..h).find(|&y| on(&out.lower, x, y));
                rows.lower.push(o, bottom, g);
            }
        }
    }
    rows
}

/// Column-wise teeth-edge error of `out` against `real` (segmentations of
/// the same crop): (sum of |dy| in crop px, columns counted), `None` when
/// the real crop shows no teeth. Both rows of [`teeth_edge_rows`] together;
/// see the [`protocol`](super::protocol) docs for the definition.
#[must_use]
pub fn teeth_edge_error(real: &MouthSegmentation, out: &MouthSegmentation) -> Option<(f64, usize)> {
    let r = teeth_edge_rows(real, out);
    let n = r.upper.columns + r.lower.columns;
    (n > 0).then_some((r.upper.abs + r.lower.abs, n))
}

#[derive(Default)]
pub(super) struct Mean {
    sum: f64,
    n: u64,
}

impl Mean {
    pub(super) fn push(&mut self, v: f64) {
        if v.is_finite() {
            self.sum += v;
            self.n += 1;
        }
    }
    pub(super) fn get(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.sum / self.n as f64
        }
    }
}

/// The real frame an output is measured against: the clip's mouth box and
/// what the measures compare in it.
pub(super) struct RealFrame<'a> {
    /// The real frame G.
    pub(super) frame: &'a RgbImage,
    /// Its face.
    pub(super) landmarks: &'a Landmarks,
    /// The clip's mouth box.
    pub(super) bx: MouthBox,
    /// G in the box.
    pub(super) mouth: &'a RgbImage,
    /// The hole ([`emptied_region`](crate::eval::protocol::emptied_region)),
    /// the mouth ellipse and the inner-lip polygon eroded by
    /// [`SHARPNESS_EROSION`], in the box.
    pub(super) hole: &'a GrayImage,
    pub(super) ellipse: &'a GrayImage,
    pub(super) eroded: &'a GrayImage,
    /// G's Laplacian variance in `eroded`.
    pub(super) sharpness: f64,
    /// The realism test's patch of the face.
    pub(super) patch: &'a MouthPatch,
    /// G's segmentation, when its teeth edges are measured in this frame.
    pub(super) teeth: Option<&'a MouthSegmentation>,
    /// Frame px per px of the segmentation's crop.
    pub(super) frame_per_crop: f32,
}

pub(super) struct Accumulator {
    psnr: Mean,
    ssim: Mean,
    psnr_e: Mean,
    ssim_e: Mean,
    sharp_out: f64,
    sharp_real: f64,
    pub(super) temporal: TemporalError,
    teeth_sum: f64,
    teeth_n: usize,
    /// Each measured frame's mean teeth-edge error, frame px.
    teeth_frames: Vec<f64>,
    /// The teeth-edge columns by row, frame px.
    teeth_rows: TeethEdgeRows,
    /// The C2ST features of the output, one per measured frame.
    c2st: Vec<Vec<f32>>,
    /// The tongue against the real one (None: not measured).
    pub(super) tongue: Option<TongueTally>,
}

impl Accumulator {
    /// Nothing measured yet; the tongue measured when `tongue`.
    pub(super) fn new(tongue: bool) -> Self {
        Accumulator {
            psnr: Mean::default(),
            ssim: Mean::default(),
            psnr_e: Mean::default(),
            ssim_e: Mean::default(),
            sharp_out: 0.0,
            sharp_real: 0.0,
            temporal: TemporalError::new(),
            teeth_sum: 0.0,
            teeth_n: 0,
            teeth_frames: Vec::new(),
            teeth_rows: TeethEdgeRows::default(),
            c2st: Vec::new(),
            tongue: tongue.then(TongueTally::default),
        }
    }

    /// Adds the measures of an output frame, `o_box` its mouth box, against
    /// `real`; `work` is a buffer of the frame's size.
    pub(super) fn push(&mut self, real: &RealFrame<'_>, o_box: &RgbImage, work: &mut RgbImage) {
        self.psnr.push(psnr(o_box, real.mouth, real.hole));
        self.ssim.push(ssim(o_box, real.mouth, real.hole));
        self.psnr_e.push(psnr(o_box, real.mouth, real.ellipse));
        self.ssim_e.push(ssim(o_box, real.mouth, real.ellipse));
        let s = laplacian_variance(o_box, real.eroded);
        if s.is_finite() && real.sharpness.is_finite() {
            self.sharp_out += s;
            self.sharp_real += real.sharpness;
        }
        self.temporal.push(o_box, real.mouth, real.hole);
        self.c2st.push(real.patch.features(o_box, real.hole));
        if let Some(rs) = real.teeth {
            // O in full-frame coordinates for the segmentation's crop.
            work.clone_from(real.frame);
            image::imageops::replace(work, o_box, i64::from(real.bx.x), i64::from(real.bx.y));
            let os = segment_inner_mouth(work, real.landmarks);
            let rows = teeth_edge_rows(rs, &os);
            let (sum, n) = (
                rows.upper.abs + rows.lower.abs,
                rows.upper.columns + rows.lower.columns,
            );
            if n > 0 {
                let k = f64::from(real.frame_per_crop);
                self.teeth_sum += sum * k;
                self.teeth_n += n;
                self.teeth_frames.push(sum * k / n as f64);
                self.teeth_rows.upper.add(&rows.upper, k);
                self.teeth_rows.lower.add(&rows.lower, k);
            }
        }
    }

    /// The scores, `real` the real frames' C2ST features.
    pub(super) fn scores(&self, real: &[Vec<f32>]) -> MethodScores {
        let (te, mo, mg) = self.temporal.result();
        MethodScores {
            psnr: self.psnr.get(),
            ssim: self.ssim.get(),
            psnr_ellipse: self.psnr_e.get(),
            ssim_ellipse: self.ssim_e.get(),
            sharpness_ratio: if self.sharp_real > 0.0 {
                self.sharp_out / self.sharp_real
            } else {
                f64::NAN
            },
            temporal_error: te,
            motion: mo,
            real_motion: mg,
            teeth_edge_px: (self.teeth_n > 0).then(|| self.teeth_sum / self.teeth_n as f64),
            teeth_edge_median_px: median(&self.teeth_frames),
            teeth_rows: (self.teeth_n > 0).then(|| TeethRowScores {
                upper: self.teeth_rows.upper.score(),
                lower: self.teeth_rows.lower.score(),
            }),
            c2st_accuracy: c2st_accuracy(real, &self.c2st),
            tongue: self.tongue.as_ref().map(TongueTally::result),
        }
    }
}

/// The median of `v` (the mean of the middle two for an even count; None
/// when empty).
pub(super) fn median(v: &[f64]) -> Option<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::eval::metrics::tests::noise;
    use crate::face::mouth::{inner_mouth_mask, mouth_ellipse_mask, EMPTY_DILATION};

    #[test]
    fn the_median_of_odd_and_even_counts_and_none_of_nothing() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[f64::NAN, 5.0]), Some(5.0));
        assert_eq!(median(&[]), None);
    }

    /// A face whose mouth is centred at (`cx`, `cy`), opening `open` px.
    pub(crate) fn face(cx: f32, cy: f32, open: f32) -> Landmarks {
        crate::face::synthetic::face(
            cx,
            cy,
            open,
            crate::face::synthetic::Lips {
                outer: (40.0, 10.0),
                inner_half_width: 30.0,
                eyes: (45.0, 90.0),
            },
        )
    }

    #[test]
    fn measures_in_the_mouth_box_equal_the_whole_frames() {
        // The protocol measures in one box per clip; the box must hold
        // every masked pixel and the SSIM windows around them.
        let (w, h) = (320, 260);
        let lms: Vec<Option<Landmarks>> = vec![
            Some(face(150.0, 170.0, 12.0)),
            None,
            Some(face(170.0, 160.0, 30.0)),
        ];
        let bx = MouthBox::of_clip(&lms, w, h);
        for (seed, lm) in lms.iter().flatten().enumerate() {
            let a = noise(w, h, 2 * seed as u32 + 1);
            let b = image::imageops::blur(&noise(w, h, 2 * seed as u32 + 2), 1.0);
            let lb = bx.landmarks(lm);
            for (full, boxed) in [
                (
                    inner_mouth_mask(w, h, lm, EMPTY_DILATION),
                    inner_mouth_mask(bx.w, bx.h, &lb, EMPTY_DILATION),
                ),
                (
                    mouth_ellipse_mask(w, h, lm),
                    mouth_ellipse_mask(bx.w, bx.h, &lb),
                ),
                (
                    inner_mouth_mask(w, h, lm, -SHARPNESS_EROSION),
                    inner_mouth_mask(bx.w, bx.h, &lb, -SHARPNESS_EROSION),
                ),
            ] {
                let n = crate::raster::mask::count(&full);
                assert!(n > 0);
                assert_eq!(crate::raster::mask::count(&boxed), n, "mask cut by the box");
                let (ab, bb) = (bx.crop(&a), bx.crop(&b));
                let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 * x.abs().max(1.0);
                assert!(close(psnr(&a, &b, &full), psnr(&ab, &bb, &boxed)));
                assert!(close(ssim(&a, &b, &full), ssim(&ab, &bb, &boxed)));
                assert!(close(
                    laplacian_variance(&a, &full),
                    laplacian_variance(&ab, &boxed)
                ));
            }
        }
    }

    /// A segmentation of a `w x h` crop: opening rows `top..=bottom` in
    /// columns `x0..x1`, upper teeth down to `upper` (inclusive) and lower
    /// teeth from `lower`.
    fn seg(top: u32, bottom: u32, upper: Option<u32>, lower: Option<u32>) -> MouthSegmentation {
        let (w, h, x0, x1) = (30u32, 40u32, 5u32, 25u32);
        let mut class = vec![MouthClass::Outside; (w * h) as usize];
        let mut um = GrayImage::new(w, h);
        let mut lmk = GrayImage::new(w, h);
        for y in top..=bottom {
            for x in x0..x1 {
                let i = (y * w + x) as usize;
                class[i] = MouthClass::Cavity;
                if upper.is_some_and(|u| y <= u) {
                    class[i] = MouthClass::Teeth;
                    um.put_pixel(x, y, image::Luma([255]));
                }
                if lower.is_some_and(|l| y >= l) {
                    class[i] = MouthClass::Teeth;
                    lmk.put_pixel(x, y, image::Luma([255]));
                }
            }
        }
        MouthSegmentation {
            width: w,
            height: h,
            class,
            region: vec![u32::MAX; (w * h) as usize],
            regions: 0,
            upper: um,
            lower: lmk,
            upper_edge: upper.map(|u| Point::new(15.0, u as f32)),
            lower_edge: lower.map(|l| Point::new(15.0, l as f32)),
            opening_area: ((bottom - top + 1) * (x1 - x0)) as usize,
        }
    }

    #[test]
    fn teeth_edge_error_measures_the_edge_shift_column_by_column() {
        let real = seg(10, 30, Some(16), Some(26));
        // Identical: zero, over 20 columns x 2 edges.
        assert_eq!(teeth_edge_error(&real, &real), Some((0.0, 40)));
        // Upper edge 3 px lower, lower edge 1 px higher: mean 2 px.
        let (s, n) = teeth_edge_error(&real, &seg(10, 30, Some(19), Some(25))).unwrap();
        assert_eq!(n, 40);
        assert!((s / n as f64 - 2.0).abs() < 1e-9);
        // No teeth at all in the output: counted from the lip line
        // (16 - 10 = 6 px above, 30 - 26 = 4 px below): mean 5 px.
        let (s, n) = teeth_edge_error(&real, &seg(10, 30, None, None)).unwrap();
        assert!((s / n as f64 - 5.0).abs() < 1e-9);
        // No real teeth: nothing to measure.
        assert_eq!(teeth_edge_error(&seg(10, 30, None, None), &real), None);
        // Only upper teeth in the real crop: only the upper edge counts.
        let upper_only = seg(10, 30, Some(16), None);
        assert_eq!(teeth_edge_error(&upper_only, &real).map(|r| r.1), Some(20));
    }

    #[test]
    fn teeth_edge_rows_split_the_error_by_row_and_sign() {
        let real = seg(10, 30, Some(16), Some(26));
        // Upper edge 3 px lower, lower edge 1 px higher.
        let r = teeth_edge_rows(&real, &seg(10, 30, Some(19), Some(25)));
        assert_eq!((r.upper.columns, r.lower.columns), (20, 20));
        assert_eq!((r.upper.signed, r.upper.abs), (60.0, 60.0));
        assert_eq!((r.lower.signed, r.lower.abs), (-20.0, 20.0));
        assert_eq!((r.upper.missing, r.lower.missing), (0, 0));
        // Both rows read as one band (all upper): the upper edge is the
        // band's bottom (30, 14 px low) and the lower row is missing,
        // counted from the bottom (30 - 26 = 4 px low).
        let r = teeth_edge_rows(&real, &seg(10, 30, Some(30), None));
        assert_eq!(r.upper.signed, 20.0 * 14.0);
        assert_eq!((r.lower.missing, r.lower.signed), (20, 20.0 * 4.0));
        // Per row scores, scaled to frame px (2 frame px per crop px).
        let mut acc = TeethEdgeRows::default();
        acc.upper.add(&r.upper, 2.0);
        acc.lower.add(&r.lower, 2.0);
        let (u, l) = (acc.upper.score(), acc.lower.score());
        assert_eq!((u.bias_px, u.error_px, u.missing), (28.0, 28.0, 0.0));
        assert_eq!((l.bias_px, l.missing), (8.0, 1.0));
        // The shown bias leaves the missing columns out: the upper row's is
        // its bias, the lower row shows nowhere.
        assert_eq!(u.shown_bias_px, 28.0);
        assert!(l.shown_bias_px.is_nan());
        // Half the lower columns missing (counted 4 px low), half shown 1 px
        // high: the bias mixes both, the shown bias is the placement's.
        let mut half = seg(10, 30, Some(16), Some(25));
        for y in 0..40 {
            for x in 15..25 {
                half.lower.put_pixel(x, y, image::Luma([0]));
            }
        }
        let l = teeth_edge_rows(&real, &half).lower.score();
        assert_eq!((l.columns, l.missing), (20, 0.5));
        assert_eq!(
            (l.bias_px, l.shown_bias_px),
            ((10.0 * 4.0 - 10.0) / 20.0, -1.0)
        );
        // Nothing measured: no score.
        assert!(RowEdges::default().score().bias_px.is_nan());
        // The total is the one teeth_edge_error gives.
        let (s, n) = teeth_edge_error(&real, &seg(10, 30, Some(30), None)).unwrap();
        assert_eq!((s, n), (20.0 * 14.0 + 20.0 * 4.0, 40));
    }

    #[test]
    fn teeth_edge_error_on_a_segmented_synthetic_mouth() {
        // A drawn mouth: red lips, dark cavity, white upper teeth; the
        // output's teeth end 4 px lower. The teeth module's segmentation
        // finds both edges and the measure is about 4 px.
        let draw = |edge: f32| {
            RgbImage::from_fn(241, 201, |x, y| {
                let (fx, fy) = (x as f32 - 120.0, y as f32 - 100.0);
                let inner = (fx / 40.0).powi(2) + (fy / 20.0).powi(2) <= 1.0;
                let outer = (fx / 55.0).powi(2) + (fy / 32.0).powi(2) <= 1.0;
                if inner {
                    if (y as f32) <= edge {
                        image::Rgb([235, 232, 220])
                    } else {
                        image::Rgb([30, 12, 14])
                    }
                } else if outer {
                    image::Rgb([175, 70, 80])
                } else {
                    image::Rgb([215, 170, 150])
                }
            })
        };
        let ring = |rx: f32, ry: f32, n: usize, phase: f32| -> Vec<Point> {
            (0..n)
                .map(|k| {
                    let a = phase + std::f32::consts::TAU * k as f32 / n as f32;
                    Point::new(120.0 + rx * a.cos(), 100.0 + ry * a.sin())
                })
                .collect()
        };
        // dlib order: outer lip from the left corner clockwise (image y
        // down), inner lip likewise.
        let outer = ring(55.0, 32.0, 12, std::f32::consts::PI);
        let inner = ring(40.0, 20.0, 8, std::f32::consts::PI);
        let segment = |img: &RgbImage| {
            crate::teeth::segment::segment_mouth(
                img,
                &inner,
                &outer,
                120.0,
                &crate::teeth::SegmentParams::default(),
            )
        };
        let real = segment(&draw(95.0));
        let out = segment(&draw(99.0));
        assert!(
            real.upper_edge.is_some(),
            "no teeth found in the drawn mouth"
        );
        let (s, n) = teeth_edge_error(&real, &out).unwrap();
        let mean = s / n as f64;
        assert!((mean - 4.0).abs() < 1.0, "mean edge error {mean:.2} px");
    }
}
