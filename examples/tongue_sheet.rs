//! A sheet of the built-in tongue's key poses over a dark mouth, next to
//! crops of the real tongue photos when `shared/data/tongue` is given.
//!
//! `cargo run --release --example tongue_sheet -- OUT.png [DATA_DIR]`

use image::{imageops, Rgb, RgbImage};
use innermouth::tongue::procedural::{render, Pose, TongueStyle};

const PHOTOS: [&str; 4] = ["2018101001_0", "276786_0", "276850_0", "277000_0"];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args
        .next()
        .ok_or("usage: tongue_sheet OUT.png [DATA_DIR]")?;
    let data = args.next();
    let poses = [
        Pose::DENTAL,
        Pose::ALVEOLAR,
        Pose::RETROFLEX,
        Pose::PALATAL,
        Pose::VOWEL_E,
        Pose::VELAR,
    ];
    let style = TongueStyle::default();
    let (tw, th) = (241u32, 201u32);
    let cols = poses.len().max(PHOTOS.len()) as u32;
    let rows = if data.is_some() { 2 } else { 1 };
    let mut sheet = RgbImage::from_pixel(cols * tw, rows * th, Rgb([255, 255, 255]));
    for (i, p) in poses.iter().enumerate() {
        let layer = render(p, &style);
        let mut tile = RgbImage::from_pixel(tw, th, Rgb([40, 18, 20]));
        for (t, l) in tile.pixels_mut().zip(layer.pixels()) {
            let a = u32::from(l.0[3]);
            for k in 0..3 {
                t.0[k] = ((u32::from(t.0[k]) * (255 - a) + u32::from(l.0[k]) * a) / 255) as u8;
            }
        }
        imageops::replace(&mut sheet, &tile, i64::from(i as u32 * tw), 0);
    }
    if let Some(dir) = data {
        for (i, id) in PHOTOS.iter().enumerate() {
            let img = image::open(format!("{dir}/tongueseg_{id}_img.png"))?.to_rgb8();
            let tile = imageops::resize(&img, th, th, imageops::FilterType::Triangle);
            imageops::replace(&mut sheet, &tile, i64::from(i as u32 * tw), i64::from(th));
        }
    }
    sheet.save(&out)?;
    Ok(())
}
