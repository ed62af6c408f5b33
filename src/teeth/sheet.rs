//! Contact sheets of a teeth database, for looking at what was cut.
//!
//! Tile 1 is the photo's mouth crop, tile 2 its segmentation (class colours
//! blended over the crop, edge centres as white ticks), tiles 3 and 4 the
//! upper and lower layers alone, then every `every`-th database image. Layers
//! are shown over a flat teal that no mouth contains, so any lip, gum or
//! skin left inside a layer stands out.

use crate::raster::{Rgb, RgbImage, RgbaImage};

use super::db::TeethDb;
use super::segment::MouthClass;

/// Background of layer tiles.
pub const SHEET_BACKGROUND: [u8; 3] = [0, 96, 110];
/// Tiles per row.
pub const SHEET_COLUMNS: u32 = 8;

fn over(bg: &mut RgbImage, layer: &RgbaImage) {
    for (p, q) in bg.pixels_mut().zip(layer.pixels()) {
        let a = q.0[3] as u32;
        for k in 0..3 {
            p.0[k] = ((p.0[k] as u32 * (255 - a) + q.0[k] as u32 * a + 127) / 255) as u8;
        }
    }
}

fn blit(sheet: &mut RgbImage, tile: &RgbImage, n: u32) {
    let (tw, th) = (tile.width() + 4, tile.height() + 4);
    let (ox, oy) = ((n % SHEET_COLUMNS) * tw + 2, (n / SHEET_COLUMNS) * th + 2);
    for (x, y, p) in tile.enumerate_pixels() {
        sheet.put_pixel(ox + x, oy + y, *p);
    }
    // A tick per tile index along the top edge: n marks in groups of ten.
    for i in 0..n.min(60) {
        let x = ox + 2 + i * 3 + (i / 10) * 3;
        if x < ox + tile.width() {
            sheet.put_pixel(x, oy + 1, Rgb([255, 255, 255]));
        }
    }
}

/// The centre `1 / zoom` of `tile` around `(cx, cy)`, enlarged `zoom`
/// times by pixel repetition (so single pixels stay visible).
fn zoomed(tile: &RgbImage, zoom: u32, cx: f32, cy: f32) -> RgbImage {
    if zoom <= 1 {
        return tile.clone();
    }
    let (w, h) = (tile.width(), tile.height());
    let (zw, zh) = (w / zoom, h / zoom);
    let x0 = ((cx - zw as f32 / 2.0).round().max(0.0) as u32).min(w - zw);
    let y0 = ((cy - zh as f32 / 2.0).round().max(0.0) as u32).min(h - zh);
    RgbImage::from_fn(zw * zoom, zh * zoom, |x, y| {
        *tile.get_pixel(x0 + x / zoom, y0 + y / zoom)
    })
}

/// The contact sheet of `db` with every `every`-th image (`every` >= 1);
/// `zoom` > 1 shows the centre of each tile (around the teeth) enlarged.
#[must_use]
pub fn contact_sheet(db: &TeethDb, every: usize, zoom: u32) -> RgbImage {
    let every = every.max(1);
    let zoom = zoom.clamp(1, 8);
    let (cx, cy) = (
        db.meta.upper_edge.x,
        db.meta.upper_edge.y + 4.0 * db.meta.inter_eye / crate::face::mouth::WORKING_INTER_EYE,
    );
    let z = |t: &RgbImage| zoomed(t, zoom, cx, cy);
    let (w, h) = (db.meta.width / zoom * zoom, db.meta.height / zoom * zoom);
    let picked: Vec<usize> = (0..db.len()).step_by(every).collect();
    let tiles = 4 + picked.len() as u32;
    let rows = tiles.div_ceil(SHEET_COLUMNS);
    let mut sheet =
        RgbImage::from_pixel(SHEET_COLUMNS * (w + 4), rows * (h + 4), Rgb([30, 30, 30]));
    blit(&mut sheet, &z(&db.source_crop), 0);
    let mut seg = db.source_crop.clone();
    for (p, c) in seg.pixels_mut().zip(db.classes.pixels()) {
        let class = MouthClass::from_code(c.0[0]);
        if class != MouthClass::Outside {
            for (v, c) in p.0.iter_mut().zip(class.colour()) {
                *v = ((*v as u32 + c as u32) / 2) as u8;
            }
        }
    }
    let tick = |img: &mut RgbImage, x: f32, y: f32| {
        let (x, y) = (x.round() as i64, y.round() as i64);
        for dx in -6..=6 {
            crate::raster::draw::put(img, x + dx, y, Rgb([255, 255, 255]));
        }
    };
    tick(&mut seg, db.meta.upper_edge.x, db.meta.upper_edge.y);
    if let Some(l) = db.meta.lower_edge {
        tick(&mut seg, l.x, l.y);
    }
    blit(&mut sheet, &z(&seg), 1);
    let bg = RgbImage::from_pixel(db.meta.width, db.meta.height, Rgb(SHEET_BACKGROUND));
    if let Some(first) = db.images.first() {
        let mut t = bg.clone();
        over(&mut t, &first.upper);
        blit(&mut sheet, &z(&t), 2);
        let mut t = bg.clone();
        // The lower layer at the photo's own opening.
        let i = db
            .meta
            .lower_edge
            .map_or(0, |l| db.nearest(l.y - db.meta.upper_edge.y));
        over(&mut t, &db.images[i].lower);
        blit(&mut sheet, &z(&t), 3);
    }
    for (n, &i) in picked.iter().enumerate() {
        let mut t = bg.clone();
        over(&mut t, &db.images[i].lower);
        over(&mut t, &db.images[i].upper);
        blit(&mut sheet, &z(&t), 4 + n as u32);
    }
    sheet
}
