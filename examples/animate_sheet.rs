//! Renders a row of visemes from one photo with the built-in speech
//! animation generator: `cargo run --release --example animate_sheet PHOTO OUT.png`.

use innermouth::animate::{viseme_for, Animator};
use innermouth::face::DlibLandmarks;
use innermouth::raster::{read_rgb, write_png, RgbImage};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (photo, out) = (args.get(1).ok_or("PHOTO")?, args.get(2).ok_or("OUT.png")?);
    let img = read_rgb(photo)?;
    let mut dlib = DlibLandmarks::new(None)?;
    let face = *dlib.faces(&img).first().ok_or("no face")?;
    let anim = Animator::new(img, face.landmarks);
    let phones = ["sil", "AA", "IY", "UW", "OW", "F", "EH"];
    let (w, h) = anim.dimensions();
    let c = face.landmarks.centroid(48..68);
    let side = (face.landmarks.inter_eye_distance() * 2.2) as u32;
    let (x0, y0) = (
        (c.x as u32).saturating_sub(side / 2),
        (c.y as u32).saturating_sub(side / 2),
    );
    let side = side.min(w - x0).min(h - y0);
    let mut sheet = RgbImage::new(side * phones.len() as u32, side);
    let mut frame = RgbImage::new(w, h);
    for (k, p) in phones.iter().enumerate() {
        anim.render_into(viseme_for(p).unwrap_or_default(), &mut frame);
        let crop = image::imageops::crop_imm(&frame, x0, y0, side, side).to_image();
        image::imageops::replace(&mut sheet, &crop, (k as u32 * side) as i64, 0);
    }
    write_png(out, &sheet)?;
    Ok(())
}
