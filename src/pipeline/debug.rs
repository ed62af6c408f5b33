//! `apply --debug DIR`: what the filter did to each frame, as PNG files a
//! user can page through when a result looks wrong.
//!
//! Per frame `NNNNNN`:
//! * `NNNNNN_landmarks.png`: the input frame with its 68 landmarks (jaw,
//!   lips, inner lip drawn as polylines) and the mouth crop's outline;
//! * `NNNNNN_layers.png`: a strip in crop coordinates, left to right: the
//!   input crop, the tongue layer, the upper and lower teeth layers (both
//!   over a checkerboard, so transparency shows), the composite clipped by
//!   the inner lip, the re-synthesised crop, and the output crop.

use std::path::Path;

use super::filter::MouthFilter;
use crate::error::Result;
use crate::face::Landmarks;
use crate::raster::{draw, write_png, Point, Rgb, RgbImage, RgbaImage};

const GAP: u32 = 4;

fn checker_under(layer: &RgbaImage) -> RgbImage {
    RgbImage::from_fn(layer.width(), layer.height(), |x, y| {
        let c = if ((x / 8) + (y / 8)) % 2 == 0 {
            200u32
        } else {
            150
        };
        let p = layer.get_pixel(x, y).0;
        let a = p[3] as u32;
        let mix = |v: u8| ((v as u32 * a + c * (255 - a) + 127) / 255) as u8;
        Rgb([mix(p[0]), mix(p[1]), mix(p[2])])
    })
}

fn layers_over(upper: Option<&RgbaImage>, lower: Option<&RgbaImage>, w: u32, h: u32) -> RgbaImage {
    let mut out = RgbaImage::new(w, h);
    for l in [upper, lower].into_iter().flatten() {
        if l.dimensions() == (w, h) {
            image::imageops::overlay(&mut out, l, 0, 0);
        }
    }
    out
}

/// Writes frame `index`'s two debug PNGs into `dir`.
pub fn write_frame(
    dir: &Path,
    index: u64,
    input: &RgbImage,
    output: &RgbImage,
    lm: &Landmarks,
    filter: &MouthFilter,
) -> Result<()> {
    let crop = filter.renderer().crop_of(lm);
    // Landmarks on the input frame.
    let mut marked = input.clone();
    let green = Rgb([40, 230, 60]);
    let pts = &lm.0;
    draw::polyline(&mut marked, &pts[0..17], false, green);
    draw::polyline(&mut marked, &pts[48..60], true, Rgb([240, 200, 40]));
    draw::polyline(&mut marked, &pts[60..68], true, Rgb([240, 60, 200]));
    for p in pts.iter() {
        draw::dot(&mut marked, *p, 1, green);
    }
    let (w, h) = (crop.geometry.width as f32, crop.geometry.height as f32);
    let to_frame = crop.to_frame();
    let outline = [
        Point::new(0.0, 0.0),
        Point::new(w, 0.0),
        Point::new(w, h),
        Point::new(0.0, h),
    ]
    .map(|p| to_frame.apply(p));
    draw::polyline(&mut marked, &outline, true, Rgb([80, 160, 255]));
    write_png(dir.join(format!("{index:06}_landmarks.png")), &marked)?;

    // The layer strip.
    let (cw, ch) = (crop.geometry.width, crop.geometry.height);
    let layers = filter.last_layers();
    let mut tiles: Vec<RgbImage> = vec![crop.extract(input)];
    tiles.push(checker_under(
        &layers
            .tongue
            .clone()
            .unwrap_or_else(|| RgbaImage::new(cw, ch)),
    ));
    tiles.push(checker_under(&layers_over(
        layers.upper_teeth.as_ref(),
        layers.lower_teeth.as_ref(),
        cw,
        ch,
    )));
    if let Some((composited, synth)) = filter.last_stages() {
        tiles.push(composited.clone());
        tiles.push(synth.clone());
    }
    tiles.push(crop.extract(output));
    let n = tiles.len() as u32;
    let mut strip = RgbImage::from_pixel(n * cw + (n - 1) * GAP, ch, Rgb([255, 255, 255]));
    for (i, t) in tiles.iter().enumerate() {
        image::imageops::replace(&mut strip, t, i64::from(i as u32 * (cw + GAP)), 0);
    }
    write_png(dir.join(format!("{index:06}_layers.png")), &strip)
}
