//! The report of a run: `eval.json`, `eval.md` and the contact sheets
//! ([`EvalReport`]), every measure per clip and method and each method's
//! mean over the clips.

use std::fmt::Write as _;
use std::path::Path;

use serde::ser::{SerializeMap, SerializeStruct};
use serde::{Serialize, Serializer};

use super::c2st::{Reference, REFERENCE_LIGHT, REFERENCE_NUDGE, REFERENCE_SHIFT};
use super::job::Method;
use super::measure::{Mean, MethodScores};
use super::tongue::{TONGUE_MIN_PIXELS, TONGUE_VISIBLE_FRACTION};
use crate::error::{Error, Result};
use crate::face::{Landmarks, MouthGeometry};
use crate::output::write_atomic;
use crate::raster::{write_png, RgbImage};
use crate::teeth::place;

/// The result of one clip.
#[derive(Debug, Clone)]
pub struct ClipReport {
    /// The clip's file name.
    pub clip: String,
    /// Its person.
    pub person: String,
    /// Frames measured.
    pub frames: u64,
    /// Frames skipped: no face in the real frame.
    pub frames_without_face: u64,
    /// Frames the filter passed through: no face found in the emptied frame.
    pub frames_without_emptied_face: u64,
    /// Frames whose teeth edges were measured (real teeth visible).
    pub teeth_frames: u64,
    /// Frames where a filter method inserted a tongue (0 without timing).
    pub tongue_frames: u64,
    /// Frames where the real frame shows a tongue ([`super::tongue`];
    /// `None`: the clip has no timing, so the tongue is not measured).
    pub real_tongue_frames: Option<u64>,
    /// Lip crops used (after leaving the person out).
    pub lip_crops: usize,
    /// Where the teeth came from, anchors, warnings.
    pub notes: Vec<String>,
    /// Scores per method, in the job's order.
    pub methods: Vec<(Method, MethodScores)>,
    /// The realism test's accuracy on known small changes of the real
    /// frames ([`Reference`]), the scale its methods' accuracies read on.
    pub c2st_references: Vec<(Reference, f64)>,
}

struct MethodMap<'a, T>(&'a [(Method, T)]);

impl<T: Serialize> Serialize for MethodMap<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0 {
            m.serialize_entry(k.name(), v)?;
        }
        m.end()
    }
}

impl Serialize for ClipReport {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("ClipReport", 12)?;
        st.serialize_field("clip", &self.clip)?;
        st.serialize_field("person", &self.person)?;
        st.serialize_field("frames", &self.frames)?;
        st.serialize_field("frames_without_face", &self.frames_without_face)?;
        st.serialize_field(
            "frames_without_emptied_face",
            &self.frames_without_emptied_face,
        )?;
        st.serialize_field("teeth_frames", &self.teeth_frames)?;
        st.serialize_field("tongue_frames", &self.tongue_frames)?;
        st.serialize_field("real_tongue_frames", &self.real_tongue_frames)?;
        st.serialize_field("lip_crops", &self.lip_crops)?;
        st.serialize_field("notes", &self.notes)?;
        st.serialize_field("methods", &MethodMap(&self.methods))?;
        let references: std::collections::BTreeMap<&str, f64> = self
            .c2st_references
            .iter()
            .map(|(r, v)| (r.name(), *v))
            .collect();
        st.serialize_field("c2st_references", &references)?;
        st.end()
    }
}

/// A method's measures averaged over the clips, each over the clips where
/// it is defined (`NaN`, JSON `null`: in none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodMeans {
    /// Clips evaluated.
    pub clips: usize,
    /// Mean of [`MethodScores::psnr`], dB.
    pub psnr: f64,
    /// Mean of [`MethodScores::ssim`].
    pub ssim: f64,
    /// Mean of [`MethodScores::psnr_ellipse`], dB.
    pub psnr_ellipse: f64,
    /// Mean of [`MethodScores::ssim_ellipse`].
    pub ssim_ellipse: f64,
    /// Mean of [`MethodScores::sharpness_ratio`].
    pub sharpness_ratio: f64,
    /// Mean of [`MethodScores::temporal_error`].
    pub temporal_error: f64,
    /// Mean of [`MethodScores::teeth_edge_px`] over the clips with real
    /// teeth (`None`: no clip has).
    pub teeth_edge_px: Option<f64>,
    /// Mean of [`MethodScores::teeth_edge_median_px`] over the clips with
    /// real teeth (`None`: no clip has).
    pub teeth_edge_median_px: Option<f64>,
    /// Mean of [`MethodScores::c2st_accuracy`].
    pub c2st_accuracy: f64,
    /// Clips whose tongue was measured (they have timing).
    pub tongue_clips: usize,
    /// Mean of the tongue's [`TongueAgreement::accuracy`](super::tongue::TongueAgreement::accuracy) over those clips.
    pub tongue_accuracy: f64,
    /// Mean of [`TongueAgreement::precision`](super::tongue::TongueAgreement::precision) (over the clips where the
    /// output shows a tongue).
    pub tongue_precision: f64,
    /// Mean of [`TongueAgreement::recall`](super::tongue::TongueAgreement::recall) (over the clips where the real
    /// frames show one).
    pub tongue_recall: f64,
    /// Mean of [`TongueAgreement::delta_e`](super::tongue::TongueAgreement::delta_e) (over the clips where both
    /// show one).
    pub tongue_delta_e: f64,
}

impl MethodMeans {
    /// The means of `scores` (one per clip).
    #[must_use]
    pub fn of(scores: &[MethodScores]) -> Self {
        let mean = |f: &dyn Fn(&MethodScores) -> f64| {
            let mut m = Mean::default();
            for s in scores {
                m.push(f(s));
            }
            m.get()
        };
        let teeth = mean(&|s| s.teeth_edge_px.unwrap_or(f64::NAN));
        let teeth_median = mean(&|s| s.teeth_edge_median_px.unwrap_or(f64::NAN));
        MethodMeans {
            clips: scores.len(),
            psnr: mean(&|s| s.psnr),
            ssim: mean(&|s| s.ssim),
            psnr_ellipse: mean(&|s| s.psnr_ellipse),
            ssim_ellipse: mean(&|s| s.ssim_ellipse),
            sharpness_ratio: mean(&|s| s.sharpness_ratio),
            temporal_error: mean(&|s| s.temporal_error),
            teeth_edge_px: teeth.is_finite().then_some(teeth),
            teeth_edge_median_px: teeth_median.is_finite().then_some(teeth_median),
            c2st_accuracy: mean(&|s| s.c2st_accuracy),
            tongue_clips: scores.iter().filter(|s| s.tongue.is_some()).count(),
            tongue_accuracy: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.accuracy)),
            tongue_precision: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.precision)),
            tongue_recall: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.recall)),
            tongue_delta_e: mean(&|s| s.tongue.map_or(f64::NAN, |t| t.delta_e)),
        }
    }
}

/// The whole run.
#[derive(Debug, Clone)]
pub struct EvalReport {
    /// Per clip.
    pub clips: Vec<ClipReport>,
    /// The methods, in order (the sheet's columns after the real frame).
    pub methods: Vec<Method>,
    /// The contact sheet: per clip, sampled frames as rows of mouth crops,
    /// real | each method.
    pub sheet: RgbImage,
    /// The job's settings, for the record.
    pub settings: String,
    /// The clips with timing: per sampled frame the working-scale mouth
    /// crops, real | each method, the tongue found tinted (green: visible,
    /// yellow: too little to count) and the inner lip outlined; `None`
    /// when no clip has timing.
    pub tongue_sheet: Option<RgbImage>,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    clips: &'a [ClipReport],
    means: MethodMap<'a, MethodMeans>,
    methods: Vec<&'static str>,
    settings: &'a str,
}

impl EvalReport {
    /// Each method's means over the clips, in the job's order.
    #[must_use]
    pub fn means(&self) -> Vec<(Method, MethodMeans)> {
        self.methods
            .iter()
            .map(|m| {
                let scores: Vec<MethodScores> = self
                    .clips
                    .iter()
                    .filter_map(|c| c.methods.iter().find(|(k, _)| k == m).map(|(_, v)| *v))
                    .collect();
                (*m, MethodMeans::of(&scores))
            })
            .collect()
    }

    /// `eval.json`: `{"clips": [{"clip", "frames", "tongue_frames",
    /// "methods": {NAME: {"psnr", "ssim", "psnr_ellipse",
    /// "sharpness_ratio", "temporal_error", "teeth_edge_px",
    /// "c2st_accuracy", ...}}, ...}], "means": {NAME: {"clips", "psnr",
    /// ..., "c2st_accuracy"}}, ...}`.
    #[must_use]
    pub fn to_json(&self) -> String {
        let means = self.means();
        let r = JsonReport {
            clips: &self.clips,
            means: MethodMap(&means),
            methods: self.methods.iter().map(|m| m.name()).collect(),
            settings: &self.settings,
        };
        // Serialising plain structs and floats cannot fail (non-finite
        // floats become null).
        serde_json::to_string_pretty(&r).unwrap_or_default()
    }

    /// The markdown table: clip x method x measures.
    #[must_use]
    pub fn markdown(&self) -> String {
        let f = table_cell;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| clip | frames | method | PSNR in (dB) | SSIM in | PSNR ellipse (dB) | SSIM ellipse \
             | sharpness ratio | temporal error | motion out / real | teeth edge (px) | c2st |"
        );
        let _ = writeln!(
            s,
            "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        );
        for c in &self.clips {
            for (m, v) in &c.methods {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} |",
                    c.clip,
                    c.frames,
                    m.name(),
                    f(v.psnr, 2),
                    f(v.ssim, 3),
                    f(v.psnr_ellipse, 2),
                    f(v.ssim_ellipse, 3),
                    f(v.sharpness_ratio, 2),
                    f(v.temporal_error, 2),
                    f(v.motion, 2),
                    f(v.real_motion, 2),
                    v.teeth_edge_px.map_or("-".into(), |t| f(t, 1)),
                    f(v.c2st_accuracy, 2),
                );
            }
        }
        let _ = writeln!(
            s,
            "\nMean over clips (each measure over the clips where it is defined):\n"
        );
        let _ = writeln!(
            s,
            "| method | clips | PSNR in (dB) | temporal error | sharpness ratio | teeth edge (px) \
             | teeth edge median (px) | c2st |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|");
        for (m, v) in self.means() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                m.name(),
                v.clips,
                f(v.psnr, 2),
                f(v.temporal_error, 2),
                f(v.sharpness_ratio, 2),
                v.teeth_edge_px.map_or("-".into(), |t| f(t, 1)),
                v.teeth_edge_median_px.map_or("-".into(), |t| f(t, 1)),
                f(v.c2st_accuracy, 2),
            );
        }
        self.c2st_references_markdown(&mut s);
        self.teeth_rows_markdown(&mut s);
        if self.clips.iter().any(|c| c.real_tongue_frames.is_some()) {
            self.tongue_markdown(&mut s);
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Contact sheet columns: real | {}. Settings: {}.",
            self.methods
                .iter()
                .map(|m| m.name())
                .collect::<Vec<_>>()
                .join(" | "),
            self.settings
        );
        for c in &self.clips {
            let _ = writeln!(
                s,
                "\n{} (person {}): {} frames, {} skipped without a face, {} passed through \
                 (no face in the emptied frame), {} with real teeth measured, {} with a tongue \
                 inserted, {} lip crops.",
                c.clip,
                c.person,
                c.frames,
                c.frames_without_face,
                c.frames_without_emptied_face,
                c.teeth_frames,
                c.tongue_frames,
                c.lip_crops
            );
            for n in &c.notes {
                let _ = writeln!(s, "- {n}");
            }
        }
        s
    }

    /// The realism test's scale in [`Self::markdown`]: its accuracy on the
    /// real frames against themselves a little changed.
    fn c2st_references_markdown(&self, s: &mut String) {
        if self.clips.iter().all(|c| c.c2st_references.is_empty()) {
            return;
        }
        let _ = writeln!(
            s,
            "\nThe c2st's scale: its accuracy on the real frames against themselves with the \
             compared hole a little changed (moved {REFERENCE_NUDGE} or {REFERENCE_SHIFT} px \
             down at the working scale, or at {REFERENCE_LIGHT} of its light). The two crops of a frame are cut at \
             the same place, so what a method does differently at one place in every frame \
             is what the test sees:\n"
        );
        let _ = write!(s, "| clip |");
        for r in Reference::ALL {
            let _ = write!(s, " {} |", r.name());
        }
        let _ = writeln!(s, "\n|---|{}", "---:|".repeat(Reference::ALL.len()));
        let mut means: Vec<Mean> = Reference::ALL.iter().map(|_| Mean::default()).collect();
        for c in &self.clips {
            let _ = write!(s, "| {} |", c.clip);
            for (r, m) in Reference::ALL.iter().zip(means.iter_mut()) {
                let v = c
                    .c2st_references
                    .iter()
                    .find(|(k, _)| k == r)
                    .map_or(f64::NAN, |(_, v)| *v);
                m.push(v);
                let _ = write!(s, " {} |", table_cell(v, 2));
            }
            let _ = writeln!(s);
        }
        let _ = write!(s, "| mean |");
        for m in &means {
            let _ = write!(s, " {} |", table_cell(m.get(), 2));
        }
        let _ = writeln!(s);
    }

    /// The tongue tables of [`Self::markdown`].
    fn tongue_markdown(&self, s: &mut String) {
        let f = table_cell;
        let _ = writeln!(
            s,
            "\nTongue visible (at least {:.0} % of the opening and {TONGUE_MIN_PIXELS} px at \
             the working scale, the crate's tongue segmentation), per clip with timing: frames \
             where the real frame shows one, where the output does, where both do; agreement \
             of \"tongue visible\" (the real frames as truth) and the colour difference \
             ΔE*ab of the mean tongue colours where both show one:\n",
            TONGUE_VISIBLE_FRACTION * 100.0
        );
        let _ = writeln!(
            s,
            "| clip | frames | real tongue | method | output tongue | both | accuracy | \
             precision | recall | ΔE |"
        );
        let _ = writeln!(s, "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|");
        for c in &self.clips {
            let Some(real) = c.real_tongue_frames else {
                continue;
            };
            for (m, v) in &c.methods {
                let Some(t) = v.tongue else { continue };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    c.clip,
                    t.frames,
                    real,
                    m.name(),
                    t.visible_frames,
                    t.both_frames,
                    f(t.accuracy, 2),
                    f(t.precision, 2),
                    f(t.recall, 2),
                    f(t.delta_e, 1),
                );
            }
        }
        let _ = writeln!(
            s,
            "\n| method | clips | tongue accuracy | precision | recall | ΔE |\n\
             |---|---:|---:|---:|---:|---:|"
        );
        for (m, v) in self.means() {
            if v.tongue_clips == 0 {
                continue;
            }
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                m.name(),
                v.tongue_clips,
                f(v.tongue_accuracy, 2),
                f(v.tongue_precision, 2),
                f(v.tongue_recall, 2),
                f(v.tongue_delta_e, 1),
            );
        }
    }

    /// The teeth-edge error by row, per clip and method (the clips with
    /// real teeth).
    fn teeth_rows_markdown(&self, s: &mut String) {
        let f = table_cell;
        let pct = |v: f64| {
            if v.is_finite() {
                format!("{:.0} %", 100.0 * v)
            } else {
                "-".into()
            }
        };
        let _ = writeln!(
            s,
            "\nTeeth edges by row (frame px; bias: the output's edge minus the real one, \
             positive when lower in the image; missing: columns where the output shows \
             none of the row, counted from the opening's top, resp. bottom; shown bias: \
             the bias over the other columns):\n"
        );
        let _ = writeln!(
            s,
            "| clip | method | upper columns | upper bias | upper error | upper missing \
             | upper shown bias | lower columns | lower bias | lower error | lower missing \
             | lower shown bias |"
        );
        let _ = writeln!(
            s,
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        );
        for c in &self.clips {
            for (m, v) in &c.methods {
                let Some(t) = v.teeth_rows else {
                    continue;
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    c.clip,
                    m.name(),
                    t.upper.columns,
                    f(t.upper.bias_px, 1),
                    f(t.upper.error_px, 1),
                    pct(t.upper.missing),
                    f(t.upper.shown_bias_px, 1),
                    t.lower.columns,
                    f(t.lower.bias_px, 1),
                    f(t.lower.error_px, 1),
                    pct(t.lower.missing),
                    f(t.lower.shown_bias_px, 1),
                );
            }
        }
    }

    /// Writes `eval.json`, `eval.md` and `sheet.png` into `dir` (created),
    /// and `tongue_sheet.png` when the tongue was measured.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io("creating", dir, e))?;
        write_atomic(dir.join("eval.json"), self.to_json().as_bytes())?;
        write_atomic(dir.join("eval.md"), self.markdown().as_bytes())?;
        if let Some(t) = &self.tongue_sheet {
            write_png(dir.join("tongue_sheet.png"), t)?;
        }
        write_png(dir.join("sheet.png"), &self.sheet)
    }
}

/// A table cell of `v` with `d` decimals, or `-` when it is not measurable
/// (`NaN`).
fn table_cell(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "-".into()
    }
}

/// Tile geometry of the contact sheet: the mouth at the working scale.
pub(super) const TILE: MouthGeometry = MouthGeometry {
    width: 161,
    height: 111,
    inter_eye: crate::face::mouth::WORKING_INTER_EYE,
};

/// The frames shown in the sheet: at evenly spaced quantiles of the
/// opening among the open-mouth half of the frames, never the teeth photo.
pub(super) fn sheet_frames(
    lms: &[Option<Landmarks>],
    rows: usize,
    exclude: Option<usize>,
) -> Vec<usize> {
    let mut open: Vec<(usize, f32)> = lms
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != exclude)
        .filter_map(|(i, l)| l.as_ref().map(|l| (i, place::normalized_opening(l))))
        .collect();
    open.sort_by(|a, b| b.1.total_cmp(&a.1));
    let half = open.len().div_ceil(2);
    let mut out: Vec<usize> = (0..rows.min(half))
        .map(|k| open[(k * half) / rows.max(1)].0)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Rows of equally sized tiles on white (`cols` tiles per row).
pub(super) fn contact_sheet(rows: &[Vec<RgbImage>], cols: usize) -> RgbImage {
    const GAP: u32 = 3;
    let (tw, th) = rows
        .iter()
        .flatten()
        .next()
        .map_or((TILE.width, TILE.height), RgbImage::dimensions);
    let w = cols as u32 * (tw + GAP) + GAP;
    let h = (rows.len().max(1) as u32) * (th + GAP) + GAP;
    let mut sheet = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    for (r, row) in rows.iter().enumerate() {
        for (c, t) in row.iter().enumerate() {
            let x = GAP + c as u32 * (tw + GAP);
            let y = GAP + r as u32 * (th + GAP);
            image::imageops::replace(&mut sheet, t, i64::from(x), i64::from(y));
        }
    }
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::measure::tests::face;

    #[test]
    fn sheet_frames_are_open_mouths_and_never_the_teeth_photo() {
        let lms: Vec<Option<Landmarks>> = (0..10)
            .map(|i| (i != 3).then(|| face(100.0, 100.0, i as f32 * 2.0)))
            .collect();
        let f = sheet_frames(&lms, 2, Some(9));
        assert_eq!(f.len(), 2);
        assert!(!f.contains(&9) && !f.contains(&3));
        // The open-mouth half: openings 8..16 px (frames 4..8).
        assert!(f.iter().all(|&i| (4..9).contains(&i)), "{f:?}");
    }
}
