//! Whole rows of teeth from the part a photo shows.
//!
//! A smiling photo shows the teeth only between its lips: the upper teeth
//! from under the upper lip down to their edge, the front ones only, and
//! often no lower teeth at all. A frame whose mouth opens wider or taller
//! than the photo's would then show a dark hole around a narrow sliver of
//! teeth. So the database's layers are whole rows:
//!
//! * **up to the gum line**: every column of teeth is extended from the
//!   photo's topmost visible pixel to a crown height of [`CROWN_HEIGHT`]
//!   above its edge, with the column's own texture mirrored upward, back
//!   and forth when the crown is more than twice what the photo shows
//!   (skipping the top pixel, tinted by the lip or gum it borders; a pixel
//!   much redder than the column's median enamel takes that median), lit
//!   as the best-lit enamel of the column and its neighbours and darkened
//!   toward the gum only by [`GUM_LIGHT`], from where the photo's teeth
//!   end (a ramp from the incisal edge made the crown a grey slab over
//!   them): the photo's lip shadow on the
//!   top of its teeth belongs to the photo's opening, and a crown mirrored
//!   from a few shaded rows was a dark, striped band (so was one column's
//!   edge pixel repeated up the crown, or one column's lit colour);
//! * **out to the mouth corners**: beyond the photo's outermost teeth
//!   columns, back teeth painted with the enamel of the photo's outermost
//!   tooth and the copied texture's grain: each [`FORESHORTEN`] as wide
//!   as the one before it (from [`TOOTH_WIDTH`]), darker toward its sides
//!   by [`SEPARATION`] and rounded at its corners, darker by [`RECEDE`]
//!   per tooth width (back teeth lie deeper in the mouth's shadow) and
//!   shorter, along the photo's edge curve (a quadratic fit of the
//!   incisal edge, so the arch rises toward the back), until [`ROW_REACH`]
//!   from the teeth centre. Copying the photo's last tooth outward instead
//!   repeated its lip-lit pixels and its cut-off shape as a grey plaid;
//! * **a lower row when the photo shows none**, made from the photo's own
//!   upper row ([`lower_from_upper`]): mirrored about its edge, narrower by
//!   [`LOWER_WIDTH`] and darker by [`LOWER_LIGHT`] (the lower incisors are
//!   narrower and lie in the upper lip's and teeth's shade). It is the same
//!   person's enamel, colour and grain, which another person's photo would
//!   not be.
//!
//! Gaps inside the photo's rows (a lip highlight, an interdental shadow
//! the segmentation left out) take the nearest teeth column. All lengths
//! are px at the working scale ([`crate::face::mouth::WORKING_INTER_EYE`]
//! between the eyes) and scale with the database's face size. The frame's
//! inner lips clip the rows when they are placed, so only what the frame's
//! opening shows is seen.

use crate::raster::RgbaImage;

/// Crown height of the upper teeth at the working scale, px: a central
/// incisor's crown is about 10.5 mm tall and the eyes about 63 mm apart,
/// i.e. 18 px at 110 px between the eyes; 20 px leaves room for the gum.
pub const CROWN_HEIGHT: f32 = 20.0;
/// Crown height of the lower teeth at the working scale, px (about 9 mm).
pub const LOWER_CROWN_HEIGHT: f32 = 16.0;
/// Width of one back tooth as seen from the front, px at the working scale
/// (premolars are about 7 mm wide, foreshortened by the arch).
pub const TOOTH_WIDTH: f32 = 10.0;
/// Light kept per tooth width beyond the photo's teeth.
pub const RECEDE: f32 = 0.8;
/// Half-width of a whole row from the teeth centre, px at the working scale:
/// wider than the widest smile's inner lips (about 55 px) so that the lips,
/// not the row's end, bound what is seen.
pub const ROW_REACH: f32 = 66.0;
/// Darkening toward the gum line: the light at the crown's top, falling
/// from 1 where the photo's teeth end.
pub const GUM_LIGHT: f32 = 0.8;
/// Width of a lower row made from the upper one, relative to it.
pub const LOWER_WIDTH: f32 = 0.86;
/// Light of a lower row made from the upper one, relative to it.
pub const LOWER_LIGHT: f32 = 0.82;

/// Fewest enamel columns, in tooth widths, a row is made whole from.
pub const MIN_COLUMNS: f32 = 1.5;

/// Alpha from which a layer pixel counts as teeth.
const SOLID: u8 = 128;

/// One column of a layer: its lowest and highest teeth pixel.
#[derive(Debug, Clone, Copy)]
struct Column {
    bottom: u32,
    top: u32,
}

/// The layer's teeth columns: those with at least two solid pixels whose
/// mean colour looks like the row's enamel (see [`enamel_like`]).
fn columns(layer: &RgbaImage) -> Vec<Option<Column>> {
    let (w, h) = layer.dimensions();
    let raw: Vec<Option<(Column, [f32; 2])>> = (0..w)
        .map(|x| {
            let on: Vec<u32> = (0..h)
                .filter(|&y| layer.get_pixel(x, y).0[3] >= SOLID)
                .collect();
            match (on.first(), on.last()) {
                (Some(&top), Some(&bottom)) if bottom > top => {
                    let mut c = [0f32; 3];
                    for &y in &on {
                        let p = layer.get_pixel(x, y).0;
                        for k in 0..3 {
                            c[k] += f32::from(p[k]);
                        }
                    }
                    let n = on.len() as f32;
                    let (r, g, b) = (c[0] / n, c[1] / n, c[2] / n);
                    let lum = 0.299 * r + 0.587 * g + 0.114 * b;
                    let red = redness([r as u8, g as u8, b as u8, 255]);
                    Some((Column { bottom, top }, [lum, red]))
                }
                _ => None,
            }
        })
        .collect();
    let stats: Vec<[f32; 2]> = raw.iter().flatten().map(|c| c.1).collect();
    raw.into_iter()
        .map(|c| c.filter(|c| enamel_like(c.1, &stats)).map(|c| c.0))
        .collect()
}

/// Whether a column of mean luminance and redness `v` is enamel among the
/// row's columns `all`: not much darker than the row's median (an
/// interdental shadow, the cavity seen between teeth) and not much redder
/// (a lip or gum pixel the segmentation let in), so that no such column
/// is copied along the row.
fn enamel_like(v: [f32; 2], all: &[[f32; 2]]) -> bool {
    let median = |k: usize| {
        let mut s: Vec<f32> = all.iter().map(|c| c[k]).collect();
        s.sort_by(f32::total_cmp);
        s[s.len() / 2]
    };
    v[0] >= 0.8 * median(0) && v[1] <= median(1) + 0.12
}

/// Least-squares `y = a + b u + c u^2` (u = x - centre) through the
/// columns' bottoms, with `c` held between `-max_curve` and 0 (an upper
/// row's edge rises toward the corners). Falls back to a flat line.
fn edge_curve(cols: &[Option<Column>], centre: f32, max_curve: f32) -> (f32, f32, f32) {
    let pts: Vec<(f64, f64)> = cols
        .iter()
        .enumerate()
        .filter_map(|(x, c)| c.map(|c| (f64::from(x as f32 - centre), f64::from(c.bottom))))
        .collect();
    if pts.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
    if pts.len() < 6 {
        return (mean as f32, 0.0, 0.0);
    }
    // Normal equations of the 3x3 least-squares problem.
    let mut m = [[0f64; 4]; 3];
    for &(u, y) in &pts {
        let v = [1.0, u, u * u];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += v[i] * v[j];
            }
            m[i][3] += v[i] * y;
        }
    }
    let Some(s) = solve3(m) else {
        return (mean as f32, 0.0, 0.0);
    };
    let c = (s[2] as f32).clamp(-max_curve, 0.0);
    if (c - s[2] as f32).abs() < 1e-9 {
        return (s[0] as f32, s[1] as f32, c);
    }
    // The curvature was clamped: refit a and b with c fixed.
    let mut m2 = [[0f64; 3]; 2];
    for &(u, y) in &pts {
        let r = y - f64::from(c) * u * u;
        m2[0][0] += 1.0;
        m2[0][1] += u;
        m2[1][1] += u * u;
        m2[0][2] += r;
        m2[1][2] += u * r;
    }
    m2[1][0] = m2[0][1];
    let det = m2[0][0] * m2[1][1] - m2[0][1] * m2[1][0];
    if det.abs() < 1e-9 {
        return (mean as f32, 0.0, c);
    }
    let a = (m2[0][2] * m2[1][1] - m2[0][1] * m2[1][2]) / det;
    let b = (m2[0][0] * m2[1][2] - m2[1][0] * m2[0][2]) / det;
    (a as f32, b as f32, c)
}

fn solve3(mut m: [[f64; 4]; 3]) -> Option<[f64; 3]> {
    for i in 0..3 {
        let p = (i..3).max_by(|&a, &b| m[a][i].abs().total_cmp(&m[b][i].abs()))?;
        if m[p][i].abs() < 1e-12 {
            return None;
        }
        m.swap(i, p);
        let pivot = m[i];
        for (r, row) in m.iter_mut().enumerate() {
            if r != i {
                let f = row[i] / pivot[i];
                for (v, pv) in row.iter_mut().zip(pivot).skip(i) {
                    *v -= f * pv;
                }
            }
        }
    }
    Some([m[0][3] / m[0][0], m[1][3] / m[1][1], m[2][3] / m[2][2]])
}

/// The upper row of `layer` (an upper-teeth layer, straight alpha) made
/// whole, as the module docs describe; `centre_x` is the teeth centre and
/// `scale` the database's size relative to the working scale. A layer
/// without teeth comes back unchanged.
#[must_use]
pub fn whole_upper_row(layer: &RgbaImage, centre_x: f32, scale: f32) -> RgbaImage {
    whole_row(layer, centre_x, scale, CROWN_HEIGHT)
}

/// The lower row of `layer` (a lower-teeth layer) made whole: the upper
/// row's construction on the layer turned upside down.
#[must_use]
pub fn whole_lower_row(layer: &RgbaImage, centre_x: f32, scale: f32) -> RgbaImage {
    let flipped = image::imageops::flip_vertical(layer);
    image::imageops::flip_vertical(&whole_row(&flipped, centre_x, scale, LOWER_CROWN_HEIGHT))
}

/// A lower row made from a whole upper row whose edge centre is at
/// `edge_y`: mirrored about the edge (so its upper edge lies on `edge_y`),
/// narrowed by [`LOWER_WIDTH`] about `centre_x`, darkened by
/// [`LOWER_LIGHT`] and cut to [`LOWER_CROWN_HEIGHT`].
#[must_use]
pub fn lower_from_upper(upper: &RgbaImage, centre_x: f32, edge_y: f32, scale: f32) -> RgbaImage {
    let (w, h) = upper.dimensions();
    let mut out = RgbaImage::new(w, h);
    let crown = LOWER_CROWN_HEIGHT * scale;
    for y in 0..h {
        // Mirror about the edge line: y' = 2 e - y (the edge row itself
        // maps onto the upper row's edge pixel).
        let sy = (2.0 * edge_y - y as f32).round();
        let depth = y as f32 - edge_y;
        if sy < 0.0 || sy >= h as f32 || depth < -1.0 || depth > crown {
            continue;
        }
        let fade = if depth > crown - 2.0 {
            ((crown - depth) / 2.0).clamp(0.0, 1.0)
        } else {
            1.0
        };
        for x in 0..w {
            let sx = (centre_x + (x as f32 - centre_x) / LOWER_WIDTH).round();
            if sx < 0.0 || sx >= w as f32 {
                continue;
            }
            let p = upper.get_pixel(sx as u32, sy as u32).0;
            if p[3] == 0 {
                continue;
            }
            let f = super::shade::warm(LOWER_LIGHT);
            let l = |k: usize| (f32::from(p[k]) * f[k]).round().clamp(0.0, 255.0) as u8;
            out.put_pixel(
                x,
                y,
                image::Rgba([l(0), l(1), l(2), (p[3] as f32 * fade) as u8]),
            );
        }
    }
    out
}

fn whole_row(layer: &RgbaImage, centre_x: f32, scale: f32, crown: f32) -> RgbaImage {
    let (w, h) = layer.dimensions();
    let cols = columns(layer);
    let present: Vec<u32> = (0..w).filter(|&x| cols[x as usize].is_some()).collect();
    let s = scale.max(1e-3);
    let tooth = (TOOTH_WIDTH * s).max(2.0);
    // Too little enamel to copy from: a row of it would be a few columns
    // repeated.
    if (present.len() as f32) < MIN_COLUMNS * tooth {
        return layer.clone();
    }
    let (Some(&xl), Some(&xr)) = (present.first(), present.last()) else {
        return layer.clone();
    };
    // The arch: the edge rises at most 4 px 40 px from the centre at the
    // working scale, the curvature of a broad smile.
    let (a, b, c) = edge_curve(&cols, centre_x, 1.0 / (400.0 * s));
    let fit = |x: f32| {
        let u = x - centre_x;
        a + b * u + c * u * u
    };
    // A column's own edge where it is close to the fit (the scallops of
    // real teeth), the fit elsewhere.
    let tol = 4.0 * s;
    let edge_of = |x: u32| -> f32 {
        match cols[x as usize] {
            Some(col) if (col.bottom as f32 - fit(x as f32)).abs() <= tol => col.bottom as f32,
            _ => fit(x as f32),
        }
    };
    let nearest_present = |x: u32| -> u32 {
        let i = present.partition_point(|&p| p < x);
        match (i.checked_sub(1).map(|j| present[j]), present.get(i)) {
            (Some(l), Some(&r)) => {
                if x - l <= r - x {
                    l
                } else {
                    r
                }
            }
            (Some(l), None) => l,
            (None, Some(&r)) => r,
            (None, None) => x,
        }
    };
    let reach = ROW_REACH * s;
    let medians: Vec<[u8; 4]> = (0..w).map(|x| column_median(layer, x)).collect();
    let own_lit: Vec<Option<Lit>> = (0..w)
        .map(|x| lit_enamel(layer, x, medians[x as usize]))
        .collect();
    // The photo's shaded pixels are lifted toward their own column's light
    // (its texture across the row stays), the crown above is painted with
    // the neighbourhood's.
    let lit = smoothed_lit(&own_lit, (LIT_SPAN * s).round().max(1.0) as usize);
    let crown_px = crown * s;
    // The enamel the back teeth are painted with on each side: the lit
    // enamel of the photo's outermost tooth there.
    let end_enamel = |from: u32, to: u32| mean_lit(&lit[from as usize..=to as usize]);
    let end_l = end_enamel(xl, (xl + tooth as u32).min(xr));
    let end_r = end_enamel(xr.saturating_sub(tooth as u32).max(xl), xr);
    let mut out = RgbaImage::new(w, h);
    let x_from = (centre_x - reach).floor().max(0.0) as u32;
    let x_to = ((centre_x + reach).ceil() as u32).min(w - 1);
    for x in x_from..=x_to {
        // The source column and how far beyond the photo's teeth this is.
        let (sx, beyond) = if x < xl {
            let d = (xl - x) as f32;
            (reflect(xl, x, tooth, true).min(xr), d)
        } else if x > xr {
            let d = (x - xr) as f32;
            (reflect(xr, x, tooth, false).max(xl), d)
        } else {
            (nearest_present(x), 0.0)
        };
        let sx = nearest_present(sx);
        let Some(src) = cols[sx as usize] else {
            continue;
        };
        let light_col = RECEDE.powf(beyond / tooth);
        let e = if beyond > 0.0 {
            fit(x as f32)
        } else {
            edge_of(x)
        };
        let e_src = edge_of(sx);
        let first = (src.top + 1).min(src.bottom);
        let height = crown_px * (1.0 - 0.25 * (beyond / reach.max(1.0)).min(1.0));
        // Alpha fading out over half a tooth at the row's ends.
        let end_fade = ((reach - (x as f32 - centre_x).abs()) / (0.5 * tooth)).clamp(0.0, 1.0);
        let y_top = (e - height).floor().max(0.0) as i64;
        let y_bot = (e.round() as i64).min(h as i64 - 1);
        for y in y_top..=y_bot {
            if y < 0 {
                continue;
            }
            let k = e - y as f32; // height above the edge
            let mut sy = (e_src - k).round();
            // Above what the photo shows, and its top pixel, which borders
            // the gum or lip: the column mirrored about the pixel below.
            let above = sy < first as f32;
            if above {
                sy = mirror_into(sy, first, src.bottom);
            }
            // The crown darkens toward the gum from where the photo's
            // teeth end, not from their edge: the part the photo shows is
            // lit as it is, and a ramp from the edge made the whole crown
            // above it a grey slab.
            let shown = (e_src - first as f32).clamp(0.0, height);
            let toward_gum = ((k - shown) / (height - shown).max(1.0)).clamp(0.0, 1.0);
            let gum_light = 1.0 - (1.0 - GUM_LIGHT) * toward_gum;
            let mut shade = if above { gum_light } else { 1.0 };
            let sy = sy.clamp(0.0, h as f32 - 1.0) as u32;
            let mut p = layer.get_pixel(sx, sy).0;
            // A gum- or lip-red pixel inside a teeth column: its enamel.
            if redness(p) > redness(medians[sx as usize]) + PIXEL_REDNESS {
                p = medians[sx as usize];
            }
            if p[3] < SOLID {
                // A hole inside the column: take the nearest solid pixel.
                if let Some(q) = (0..h)
                    .filter(|&yy| layer.get_pixel(sx, yy).0[3] >= SOLID)
                    .min_by_key(|&yy| yy.abs_diff(sy))
                {
                    p = layer.get_pixel(sx, q).0;
                } else {
                    continue;
                }
            }
            if beyond > 0.0 {
                // A back tooth: the row's end enamel, shaded across the
                // tooth and toward the gum, with the copied pixel's grain.
                let (colour, lit_luma) = if x < xl { end_l } else { end_r };
                let t = tooth_phase(beyond, tooth);
                let round = 1.0 - (std::f32::consts::PI * t).sin();
                if k < -0.5 + CORNER * s * round {
                    // Below this tooth's rounded corner: the gap between
                    // two teeth's edges.
                    continue;
                }
                let across = 1.0 - SEPARATION * round * round;
                let grain = (0.5 * (luma(p) - luma(medians[sx as usize])))
                    .clamp(-GRAIN * lit_luma, GRAIN * lit_luma);
                let f = (across * gum_light * (1.0 + grain / lit_luma.max(1.0))).max(0.0);
                for (v, c) in p[..3].iter_mut().zip(colour) {
                    *v = (c * f).round().clamp(0.0, 255.0) as u8;
                }
                p[3] = 255;
                shade = 1.0;
            } else if let Some(l) = if above {
                lit[sx as usize]
            } else {
                own_lit[sx as usize]
            }
            .filter(|l| above || sy < l.y)
            {
                // Toward the gum the tooth is lit as its best-lit part,
                // darkening only by the gum's shade: the photo's own lip
                // shadow there belongs to the photo's opening, not to the
                // tooth, and a crown mirrored from a few shaded rows is a
                // dark band. The copied pixel keeps half its grain, the
                // fine texture: at most GRAIN of the lit luma.
                let grain = (0.5 * (luma(p) - luma(medians[sx as usize])))
                    .clamp(-GRAIN * l.luma, GRAIN * l.luma);
                let target = ((l.luma + grain) * gum_light).max(1.0);
                if above || luma(p) < target {
                    let base = if above { l.colour } else { p };
                    let r = (target / luma(base).max(1.0)).min(MAX_LIFT);
                    p = [base[0], base[1], base[2], 255];
                    for v in &mut p[..3] {
                        *v = (f32::from(*v) * r).round().clamp(0.0, 255.0) as u8;
                    }
                }
                shade = 1.0;
            }
            let light = light_col * shade;
            let top_fade = ((y as f32 - (e - height)) / 2.0).clamp(0.0, 1.0);
            // The incisal edge keeps its own soft alpha inside the photo.
            let edge_alpha = if y == y_bot && beyond == 0.0 {
                layer.get_pixel(x, y as u32).0[3].max(160) as f32 / 255.0
            } else {
                1.0
            };
            let alpha = 255.0 * top_fade * end_fade * edge_alpha;
            let f = super::shade::warm(light);
            let l = |k: usize| (f32::from(p[k]) * f[k]).round().clamp(0.0, 255.0) as u8;
            out.put_pixel(
                x,
                y as u32,
                image::Rgba([l(0), l(1), l(2), alpha.round() as u8]),
            );
        }
    }
    // The photo's own teeth pixels stay as they are wherever the row did
    // not reach them (a tooth longer than the crown, a stray edge pixel).
    for (o, p) in out.pixels_mut().zip(layer.pixels()) {
        if o.0[3] < p.0[3] {
            *o = *p;
        }
    }
    out
}

/// `(r - (g + b) / 2) / luminance` of a pixel: about 0 for enamel, 0.3 and
/// more for lips and gums.
pub(super) fn redness(p: [u8; 4]) -> f32 {
    let (r, g, b) = (f32::from(p[0]), f32::from(p[1]), f32::from(p[2]));
    (r - 0.5 * (g + b)) / (0.299 * r + 0.587 * g + 0.114 * b).max(1.0)
}

/// How much redder than its column's median enamel a copied pixel may be.
const PIXEL_REDNESS: f32 = 0.1;

/// The best-lit enamel of a column: the colour at [`LIT_SHARE`] of its
/// solid, enamel-coloured pixels by luminance, and that pixel's row.
#[derive(Debug, Clone, Copy)]
struct Lit {
    colour: [u8; 4],
    luma: f32,
    y: u32,
}

/// Where in a column's enamel pixels, ordered by luminance, its best-lit
/// colour lies (not the brightest: a specular glint or a stray pixel).
const LIT_SHARE: f32 = 0.75;

/// Most a shaded or mirrored pixel is brightened toward its column's lit
/// enamel.
const MAX_LIFT: f32 = 2.0;

/// Largest share of the lit luma a relit pixel's own grain may move it by
/// (enamel's fine texture is a few per cent; more is shade).
const GRAIN: f32 = 0.1;

/// The luma of a pixel (Rec. 601 weights).
pub(super) fn luma(p: [u8; 4]) -> f32 {
    0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])
}

fn lit_enamel(layer: &RgbaImage, x: u32, median: [u8; 4]) -> Option<Lit> {
    let mut px: Vec<(f32, u32, [u8; 4])> = (0..layer.height())
        .map(|y| (y, layer.get_pixel(x, y).0))
        .filter(|(_, p)| p[3] >= SOLID && redness(*p) <= redness(median) + PIXEL_REDNESS)
        .map(|(y, p)| (luma(p), y, p))
        .collect();
    if px.is_empty() {
        return None;
    }
    px.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (l, y, c) = px[((px.len() - 1) as f32 * LIT_SHARE).round() as usize];
    Some(Lit {
        colour: [c[0], c[1], c[2], 255],
        luma: l,
        y,
    })
}

/// The median colour of a column's solid pixels (alpha 255; clear when it
/// has none), by luminance.
fn column_median(layer: &RgbaImage, x: u32) -> [u8; 4] {
    let mut px: Vec<[u8; 4]> = (0..layer.height())
        .map(|y| layer.get_pixel(x, y).0)
        .filter(|p| p[3] >= SOLID)
        .collect();
    if px.is_empty() {
        return [0; 4];
    }
    px.sort_by_key(|p| 299 * u32::from(p[0]) + 587 * u32::from(p[1]) + 114 * u32::from(p[2]));
    let m = px[px.len() / 2];
    [m[0], m[1], m[2], 255]
}

/// `y` mirrored back and forth into `lo..=hi` (reflection about each end,
/// the end pixels not repeated): a crown taller than twice what the photo
/// shows of a column keeps that column's texture, where clamping would
/// repeat its one edge pixel up the crown as a vertical stripe.
fn mirror_into(y: f32, lo: u32, hi: u32) -> f32 {
    if hi <= lo {
        return lo as f32;
    }
    let (lo, hi) = (lo as f32, hi as f32);
    let period = 2.0 * (hi - lo);
    let m = (y - lo).rem_euclid(period);
    lo + if m <= hi - lo { m } else { period - m }
}

/// How much darker a back tooth is at its sides than at its middle (the
/// interdental shadow between two teeth, which the row's end would
/// otherwise not show: copied texture there repeated the photo's last
/// tooth, lip pixels and all, as a plaid).
pub const SEPARATION: f32 = 0.35;
/// Width of each back tooth relative to the one in front of it: the arch
/// turns away from the viewer, so the teeth are seen ever more edge-on.
pub const FORESHORTEN: f32 = 0.9;
/// How far a back tooth's incisal corners are rounded up, px at the working
/// scale.
pub const CORNER: f32 = 1.5;

/// Where `d` px beyond the photo's outermost teeth falls across its back
/// tooth, 0 to 1, the first of them `tooth` px wide and each further one
/// [`FORESHORTEN`] as wide as the one before.
fn tooth_phase(d: f32, tooth: f32) -> f32 {
    let (mut start, mut width) = (0.0, tooth.max(1.0));
    while d >= start + width && width > 1.0 {
        start += width;
        width *= FORESHORTEN;
    }
    ((d - start) / width).clamp(0.0, 1.0)
}

/// Half-width, px at the working scale, of the window over which the
/// columns' best-lit enamel is averaged ([`smoothed_lit`]).
const LIT_SPAN: f32 = 2.0;

/// Every column's best-lit enamel averaged with its neighbours' within
/// `span` columns: one column's is an order statistic of a few pixels, and
/// the crown above the photo's teeth is painted from it, so unsmoothed
/// its noise became a vertical stripe per column. The row keeps the lit
/// pixel's `y` of its own column; a column without enamel stays `None`.
fn smoothed_lit(lit: &[Option<Lit>], span: usize) -> Vec<Option<Lit>> {
    (0..lit.len())
        .map(|x| {
            let own = lit[x]?;
            let (c, luma) = mean_lit(&lit[x.saturating_sub(span)..(x + span + 1).min(lit.len())]);
            let v = |k: usize| c[k].round() as u8;
            Some(Lit {
                colour: [v(0), v(1), v(2), 255],
                luma,
                y: own.y,
            })
        })
        .collect()
}

/// The mean colour and luma of the columns of `lit` that have enamel
/// (black when none has).
fn mean_lit(lit: &[Option<Lit>]) -> ([f32; 3], f32) {
    let (mut c, mut l, mut n) = ([0f32; 3], 0f32, 0f32);
    for q in lit.iter().flatten() {
        for (v, q) in c.iter_mut().zip(q.colour) {
            *v += f32::from(q);
        }
        l += q.luma;
        n += 1.0;
    }
    let n = n.max(1.0);
    (c.map(|v| v / n), l / n)
}

/// The source column for column `x` beyond the photo's outermost teeth
/// column `end` (left of it when `left`): the last `tooth` px of texture,
/// mirrored back and forth.
fn reflect(end: u32, x: u32, tooth: f32, left: bool) -> u32 {
    let d = if left { end - x } else { x - end } as f32;
    let period = 2.0 * tooth;
    let m = d % period;
    let off = if m < tooth { m } else { period - m };
    let off = off.round() as u32;
    if left {
        end + off
    } else {
        end.saturating_sub(off)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    /// A narrow block of "teeth": columns 100..=140, rows 90..=100, with a
    /// stripe pattern so copied texture can be traced.
    fn photo_layer() -> RgbaImage {
        let mut l = RgbaImage::new(241, 201);
        for y in 90..=100 {
            for x in 100..=140 {
                let v = if x % 4 == 0 { 200 } else { 240 };
                l.put_pixel(x, y, Rgba([v, v, v - 20, 255]));
            }
        }
        l
    }

    fn solid(l: &RgbaImage, x: u32, y: u32) -> bool {
        l.get_pixel(x, y).0[3] >= SOLID
    }

    #[test]
    fn a_row_reaches_the_gum_line_and_the_corners() {
        let l = photo_layer();
        let row = whole_upper_row(&l, 120.0, 1.0);
        // The photo's pixels are kept (all but the top row, which borders
        // the gum).
        for (x, y) in [(100, 93), (120, 95), (140, 100)] {
            assert_eq!(row.get_pixel(x, y), l.get_pixel(x, y));
        }
        // Up to the crown height above the edge (row 100).
        assert!(solid(&row, 120, 100 - 17));
        assert!(!solid(&row, 120, 100 - 22));
        // Out to the reach, darker the further out.
        assert!(solid(&row, 60, 98) && solid(&row, 180, 98));
        assert!(!solid(&row, 120 - 68, 98) && !solid(&row, 120 + 68, 98));
        let lum = |x: u32| row.get_pixel(x, 96).0[0] as f32 + row.get_pixel(x + 1, 96).0[0] as f32;
        assert!(
            lum(90) < lum(120) && lum(70) < lum(90),
            "{} {} {}",
            lum(70),
            lum(90),
            lum(120)
        );
    }

    #[test]
    fn a_crown_is_lit_as_the_teeth_not_as_their_shaded_top() {
        // Teeth 4 px tall (rows 97..=100) whose top two rows lie in the
        // photo's lip shadow.
        let mut l = RgbaImage::new(241, 201);
        for y in 97..=100 {
            for x in 100..=140 {
                let v = if y < 99 { 110 } else { 220 };
                l.put_pixel(x, y, Rgba([v, v, v - 10, 255]));
            }
        }
        let row = whole_upper_row(&l, 120.0, 1.0);
        let lum = |y: u32| luma(row.get_pixel(120, y).0);
        // The shaded rows and the crown above them are lit near the teeth's
        // 220, the crown darkening toward the gum by at most GUM_LIGHT.
        assert!(lum(98) > 180.0, "shaded row {}", lum(98));
        // (The crown keeps the mirrored rows' grain, at most GRAIN.)
        for y in [94, 88, 84] {
            let v = lum(y);
            assert!(
                v >= 220.0 * GUM_LIGHT * (1.0 - GRAIN) - 2.0 && v <= lum(100) + 1.0,
                "row {y}: {v}"
            );
        }
        assert!(lum(84) < lum(94), "darker toward the gum");
        // The lit rows stay the photo's.
        assert_eq!(row.get_pixel(120, 100), l.get_pixel(120, 100));
    }

    #[test]
    fn the_crown_darkens_toward_the_gum_from_where_the_photos_teeth_end() {
        // Teeth 15 px tall (rows 86..=100): most of the crown is the
        // photo's, and the few rows above it continue its light.
        let mut l = RgbaImage::new(241, 201);
        for y in 86..=100 {
            for x in 100..=140 {
                l.put_pixel(x, y, Rgba([220, 220, 210, 255]));
            }
        }
        let row = whole_upper_row(&l, 120.0, 1.0);
        let lum = |y: u32| luma(row.get_pixel(120, y).0);
        assert!(lum(85) >= 0.9 * lum(92), "{} {}", lum(85), lum(92));
        // Down to GUM_LIGHT at the gum line.
        let top = (81..86).find(|&y| solid(&row, 120, y)).unwrap();
        assert!(lum(top) < lum(85) && lum(top) >= 220.0 * GUM_LIGHT - 3.0);
    }

    #[test]
    fn mirroring_goes_back_and_forth_without_repeating_an_end() {
        // Inside the range: unchanged.
        assert_eq!(mirror_into(12.0, 10, 14), 12.0);
        // Above it (smaller y): reflected about 10, then about 14.
        assert_eq!(mirror_into(9.0, 10, 14), 11.0);
        assert_eq!(mirror_into(6.0, 10, 14), 14.0);
        assert_eq!(mirror_into(5.0, 10, 14), 13.0);
        assert_eq!(mirror_into(2.0, 10, 14), 10.0);
        // Every value stays in range; a one-pixel range is that pixel.
        for y in -40..40 {
            let m = mirror_into(y as f32, 10, 14);
            assert!((10.0..=14.0).contains(&m), "{y} -> {m}");
        }
        assert_eq!(mirror_into(-3.0, 7, 7), 7.0);
    }

    #[test]
    fn a_tall_crown_keeps_the_photos_texture_not_one_pixel_per_column() {
        // Teeth only 3 rows tall (97..=99), each row its own level: a crown
        // of 20 px above them is mostly beyond twice what the photo shows.
        let mut l = RgbaImage::new(241, 201);
        for y in 97..=99 {
            for x in 100..=140 {
                let v = [225, 205, 240][(y - 97) as usize];
                l.put_pixel(x, y, Rgba([v, v, v - 10, 255]));
            }
        }
        let row = whole_upper_row(&l, 120.0, 1.0);
        // High in the crown (5 to 15 px above the photo's top) the rows
        // still alternate as the photo's do: a repeated edge pixel would
        // give a smooth ramp whose second differences vanish.
        let lum = |y: u32| luma(row.get_pixel(120, y).0);
        let curvature: f32 = (82..92)
            .map(|y| (lum(y - 1) - 2.0 * lum(y) + lum(y + 1)).abs())
            .sum::<f32>()
            / 10.0;
        assert!(curvature > 2.0, "crown rows are a smooth ramp: {curvature}");
    }

    #[test]
    fn the_lit_enamel_is_averaged_across_neighbouring_columns() {
        let lit: Vec<Option<Lit>> = (0..20)
            .map(|x| {
                let v = if x % 2 == 0 { 200 } else { 240 };
                (x != 15).then_some(Lit {
                    colour: [v, v, v, 255],
                    luma: f32::from(v),
                    y: x,
                })
            })
            .collect();
        let s = smoothed_lit(&lit, 2);
        for (x, q) in s.iter().enumerate().take(13).skip(3) {
            let q = q.unwrap();
            assert!((q.luma - 220.0).abs() <= 8.0, "column {x}: {}", q.luma);
            assert!((i32::from(q.colour[0]) - 220).abs() <= 8);
            assert_eq!(q.y, x as u32, "the lit row stays the column's own");
        }
        assert!(s[15].is_none());
    }

    #[test]
    fn back_teeth_are_separate_teeth_not_the_photos_last_one_repeated() {
        // Flat enamel whose outermost columns hold a pinkish run, lip
        // light a segmentation lets in at the corners (not red enough to
        // be replaced as a lip pixel).
        let mut l = RgbaImage::new(241, 201);
        for y in 90..=100 {
            for x in 100..=140 {
                let pink = x >= 134 && (92..=95).contains(&y);
                let p = if pink {
                    [230, 205, 200, 255]
                } else {
                    [240, 240, 220, 255]
                };
                l.put_pixel(x, y, Rgba(p));
            }
        }
        let row = whole_upper_row(&l, 120.0, 1.0);
        // No redder than the enamel in the same (warm) shade.
        let enamel = [240u8, 240, 220, 255];
        for x in 141..186 {
            for y in 80..=100 {
                let p = row.get_pixel(x, y).0;
                if p[3] >= SOLID {
                    let f = super::super::shade::warm(luma(p) / luma(enamel));
                    let shaded = [0, 1, 2, 3].map(|k| {
                        if k == 3 {
                            255
                        } else {
                            (f32::from(enamel[k]) * f[k]).round() as u8
                        }
                    });
                    assert!(
                        redness(p) <= redness(shaded) + 0.05,
                        "({x}, {y}) {p:?} against {shaded:?}"
                    );
                }
            }
        }
        // Along the row the light dips between teeth: at least three
        // separations on the 45 px beyond the photo, and it recedes.
        let lum: Vec<f32> = (141..186).map(|x| luma(row.get_pixel(x, 97).0)).collect();
        let dips = (1..lum.len() - 1)
            .filter(|&i| lum[i] < lum[i - 1] && lum[i] <= lum[i + 1])
            .count();
        assert!(dips >= 3, "{dips} separations: {lum:?}");
        let mean = |r: std::ops::Range<usize>| lum[r.clone()].iter().sum::<f32>() / r.len() as f32;
        assert!(mean(30..45) < 0.7 * mean(0..15), "{lum:?}");
    }

    #[test]
    fn an_empty_layer_is_left_alone() {
        let l = RgbaImage::new(50, 40);
        assert_eq!(whole_upper_row(&l, 25.0, 1.0), l);
        assert_eq!(whole_lower_row(&l, 25.0, 1.0), l);
    }

    #[test]
    fn a_lower_row_is_the_upper_turned_down() {
        let upper = whole_upper_row(&photo_layer(), 120.0, 1.0);
        let lower = lower_from_upper(&upper, 120.0, 100.0, 1.0);
        // Below the edge, not above it, and not deeper than its crown.
        assert!(solid(&lower, 120, 104));
        assert!(!solid(&lower, 120, 96));
        assert!(!solid(&lower, 120, 100 + LOWER_CROWN_HEIGHT as u32 + 2));
        // Narrower and darker.
        let width = |l: &RgbaImage, y: u32| (0..241).filter(|&x| solid(l, x, y)).count();
        assert!(width(&lower, 104) < width(&upper, 96));
        assert!(lower.get_pixel(120, 104).0[0] < upper.get_pixel(120, 96).0[0]);
    }

    #[test]
    fn the_edge_fit_recovers_a_parabola() {
        let mut cols = vec![None; 101];
        for (x, c) in cols.iter_mut().enumerate() {
            let u = x as f32 - 50.0;
            let b = (80.0 - 0.002 * u * u).round() as u32;
            *c = Some(Column {
                bottom: b,
                top: b - 5,
            });
        }
        let (a, b, c) = edge_curve(&cols, 50.0, 0.01);
        assert!((a - 80.0).abs() < 0.6 && b.abs() < 0.01 && (c + 0.002).abs() < 5e-4);
        // A curvature beyond the limit is held at it.
        let (_, _, c) = edge_curve(&cols, 50.0, 0.001);
        assert!((c + 0.001).abs() < 1e-6);
    }
}
