//! Teeth database from real photos: segmentation against hand-drawn masks,
//! the 51-image database, storage, bad inputs.

mod common;

use std::path::Path;

use innermouth::face::{DlibLandmarks, MouthCrop};
use innermouth::raster::{mask, read_rgb, GrayImage, Point, RgbImage};
use innermouth::teeth::{build_from_photo, TeethDb, TeethDbConfig, TEETH_DB_LEN};
use innermouth::Error;

const PHOTOS: [&str; 4] = [
    "data/teeth/astronaut.png",
    "data/teeth/biden_official_portrait.jpg",
    "data/teeth/lacamoire_smile.jpg",
    "data/teeth/fgnet_franck_04117.jpg",
];

fn faces() -> Option<DlibLandmarks> {
    common::landmarks()
}

fn iou(a: &GrayImage, b: &GrayImage) -> f64 {
    let (mut i, mut u) = (0usize, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let (x, y) = (p.0[0] >= 128, q.0[0] >= 128);
        i += (x && y) as usize;
        u += (x || y) as usize;
    }
    i as f64 / u.max(1) as f64
}

fn alpha_mask(layer: &innermouth::raster::RgbaImage) -> GrayImage {
    GrayImage::from_fn(layer.width(), layer.height(), |x, y| {
        image::Luma([if layer.get_pixel(x, y).0[3] >= 128 {
            255
        } else {
            0
        }])
    })
}

/// The upper teeth the segmentation cuts from the photo's mouth crop (the
/// database's layers are whole rows made from them).
fn photo_cut(db: &TeethDb, photo: &Path, f: &mut DlibLandmarks) -> GrayImage {
    let img = read_rgb(photo).unwrap();
    let face = f.faces(&img)[0];
    let crop = MouthCrop::new(&face.landmarks, db.geometry());
    let lmc = crop.landmarks_in_crop(&face.landmarks);
    let s = db.meta.inter_eye / innermouth::face::mouth::WORKING_INTER_EYE;
    let seg = innermouth::teeth::segment::segment_mouth(
        &db.source_crop,
        &lmc.inner_lip(),
        &lmc.outer_lip(),
        (db.meta.width as f32 - 1.0) / 2.0,
        &innermouth::teeth::SegmentParams::at_scale(s),
    );
    seg.upper
}

#[test]
fn segmentation_matches_hand_drawn_upper_teeth() {
    let Some(mut f) = faces() else { return };
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/teeth/upper_teeth_masks.json"
        ))
        .unwrap(),
    )
    .unwrap();
    for m in doc["masks"].as_array().unwrap() {
        let Some(photo) = common::shared(m["photo"].as_str().unwrap()) else {
            return;
        };
        let pts: Vec<Point> = m["upper_teeth"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| Point::new(p[0].as_f64().unwrap() as f32, p[1].as_f64().unwrap() as f32))
            .collect();
        let (db, _) = build_from_photo(&photo, &mut f, None).unwrap();
        let hand = mask::polygon(db.meta.width, db.meta.height, &pts);
        let cut = photo_cut(&db, &photo, &mut f);
        let score = iou(&hand, &cut);
        // Precision: what was cut lies in the drawn teeth (2 px tolerance).
        let grown = mask::morph(&hand, 2);
        let inside = cut
            .pixels()
            .zip(grown.pixels())
            .filter(|(c, g)| c.0[0] >= 128 && g.0[0] >= 128)
            .count();
        let precision = inside as f64 / mask::count(&cut).max(1) as f64;
        eprintln!(
            "{}: IoU {score:.3}, precision {precision:.3}",
            photo.display()
        );
        // Teeth in deep shadow at the mouth's ends are left out (cut
        // conservatively), which costs IoU, not precision.
        assert!(score >= 0.55, "{}: IoU {score:.3} < 0.55", photo.display());
        assert!(
            precision >= 0.97,
            "{}: precision {precision:.3}",
            photo.display()
        );
        // The measured edge is the drawn outline's lower edge at the centre.
        let cx = db.meta.upper_edge.x.round() as u32;
        let drawn = (0..db.meta.height)
            .rev()
            .find(|&y| hand.get_pixel(cx, y).0[0] >= 128)
            .unwrap() as f32
            + 0.5;
        assert!(
            (db.meta.upper_edge.y - drawn).abs() <= 2.0,
            "{}: edge {} vs drawn {drawn}",
            photo.display(),
            db.meta.upper_edge.y
        );
    }
}

#[test]
fn every_photo_gives_51_clean_images() {
    let Some(mut f) = faces() else { return };
    let conv = innermouth::teeth::lab::LabConverter::default();
    for rel in PHOTOS {
        let Some(photo) = common::shared(rel) else {
            return;
        };
        let (db, report) = build_from_photo(&photo, &mut f, None).unwrap();
        assert_eq!(db.len(), TEETH_DB_LEN, "{rel}");
        assert_eq!((db.meta.width, db.meta.height), (241, 201));
        assert!(report.upper_area > 300, "{rel}: {report:?}");
        for (i, im) in db.images.iter().enumerate() {
            assert!((im.opening - i as f32).abs() < 1e-4);
            assert!((im.lower_edge.y - im.upper_edge.y - i as f32).abs() < 1e-4);
            assert_eq!(
                im.upper, db.images[0].upper,
                "{rel}: upper teeth move with the skull only"
            );
        }
        // No lip, gum, skin or cavity inside the layer: the opaque pixels are
        // bright and low in redness, unlike the lip band.
        let up = &db.images[0].upper;
        let photo_img = read_rgb(&photo).unwrap();
        let face = f.faces(&photo_img)[0];
        let crop = MouthCrop::new(&face.landmarks, db.geometry());
        let lmc = crop.landmarks_in_crop(&face.landmarks);
        let (wd, ht) = (db.meta.width, db.meta.height);
        let inner = mask::polygon(wd, ht, &lmc.inner_lip());
        // Within the photo's opening (beyond it the row's copies recede
        // into shadow by design).
        let (mut n, mut l, mut a) = (0f32, 0f32, 0f32);
        for p in up
            .pixels()
            .zip(inner.pixels())
            .filter(|(p, m)| p.0[3] >= 200 && m.0[0] >= 128)
            .map(|(p, _)| p)
        {
            let c = conv.lab([p.0[0], p.0[1], p.0[2]]);
            n += 1.0;
            l += c[0];
            a += c[1];
        }
        let (l, a) = (l / n, a / n);
        let band = mask::polygon(wd, ht, &lmc.outer_lip());
        let grown = mask::morph(&inner, 2);
        let (mut ln, mut ll, mut la) = (0f32, 0f32, 0f32);
        for ((p, b), g) in db
            .source_crop
            .pixels()
            .zip(band.pixels())
            .zip(grown.pixels())
        {
            if b.0[0] >= 128 && g.0[0] < 128 {
                let c = conv.lab(p.0);
                ln += 1.0;
                ll += c[0];
                la += c[1];
            }
        }
        let (ll, la) = (ll / ln, la / ln);
        eprintln!("{rel}: teeth L* {l:.1} a* {a:.1} ({n} px); lips L* {ll:.1} a* {la:.1}");
        assert!(
            l > ll + 5.0 && a < la - 5.0,
            "{rel}: teeth L* {l:.1} a* {a:.1} vs lips L* {ll:.1} a* {la:.1}"
        );
        // Soft alpha: a ramp exists at the border.
        let soft = up.pixels().filter(|p| p.0[3] > 0 && p.0[3] < 255).count();
        assert!(soft > 20, "{rel}: no soft border");
        // Whole rows: wider than the photo's opening shows them.
        let width =
            |m: &dyn Fn(u32, u32) -> bool| (0..wd).filter(|&x| (0..ht).any(|y| m(x, y))).count();
        let row = width(&|x, y| up.get_pixel(x, y).0[3] >= 128);
        let shown = width(&|x, y| up.get_pixel(x, y).0[3] >= 128 && inner.get_pixel(x, y).0[0] > 0);
        assert!(
            row >= shown + 6,
            "{rel}: a row {row} px wide, {shown} px in the photo's opening"
        );
        // And a lower row, from the photo's or made from the upper one.
        assert!(
            db.images[10]
                .lower
                .pixels()
                .filter(|p| p.0[3] >= 128)
                .count()
                > 200,
            "{rel}: no lower row"
        );
    }
}

#[test]
fn save_and_open_round_trip_and_damage_is_reported() {
    let Some(mut f) = faces() else { return };
    let Some(photo) = common::shared(PHOTOS[0]) else {
        return;
    };
    let (db, _) = build_from_photo(&photo, &mut f, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.imdb");
    db.save(&p).unwrap();
    let back = TeethDb::open(&p).unwrap();
    assert_eq!(back, db);
    let bytes = std::fs::read(&p).unwrap();
    let q = dir.path().join("bad.imdb");
    std::fs::write(&q, &bytes[..bytes.len() - 7]).unwrap();
    let e = TeethDb::open(&q).unwrap_err().to_string();
    assert!(e.contains("bad.imdb") && e.contains("truncated"), "{e}");
    let mut wrong = bytes.clone();
    wrong[0] = b'X';
    std::fs::write(&q, &wrong).unwrap();
    let e = TeethDb::open(&q).unwrap_err().to_string();
    assert!(e.contains("magic"), "{e}");
    let mut ver = bytes;
    ver[8] = 9;
    std::fs::write(&q, &ver).unwrap();
    let e = TeethDb::open(&q).unwrap_err().to_string();
    assert!(e.contains("version 9"), "{e}");
}

fn write_tmp(dir: &Path, name: &str, img: &RgbImage) -> std::path::PathBuf {
    let p = dir.join(name);
    img.save(&p).unwrap();
    p
}

#[test]
fn bad_photos_are_clear_errors() {
    let Some(mut f) = faces() else { return };
    let Some(photo) = common::shared("data/teeth/fgnet_franck_04117.jpg") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let img = read_rgb(&photo).unwrap();

    // No face.
    let blank = write_tmp(
        dir.path(),
        "blank.png",
        &RgbImage::from_pixel(200, 150, image::Rgb([90, 120, 140])),
    );
    let e = build_from_photo(&blank, &mut f, None).unwrap_err();
    assert!(matches!(e, Error::NoFace { .. }), "{e}");

    // Two faces of the same size: an error naming both boxes.
    let (w, h) = img.dimensions();
    let mut two = RgbImage::new(2 * w, h);
    image::imageops::replace(&mut two, &img, 0, 0);
    image::imageops::replace(&mut two, &img, w as i64, 0);
    let p = write_tmp(dir.path(), "two.png", &two);
    let e = build_from_photo(&p, &mut f, None).unwrap_err().to_string();
    assert!(e.contains("2 faces of similar size"), "{e}");

    // A clearly smaller second face: the largest is used and that is reported.
    let small = image::imageops::resize(&img, w / 2, h / 2, image::imageops::FilterType::Triangle);
    let mut big_small = RgbImage::new(w + w / 2, h);
    image::imageops::replace(&mut big_small, &img, 0, 0);
    image::imageops::replace(&mut big_small, &small, w as i64, 0);
    let p = write_tmp(dir.path(), "big_small.png", &big_small);
    let (_, report) = build_from_photo(&p, &mut f, None).unwrap();
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("using the largest")),
        "{report:?}"
    );

    // Teeth painted over with lip colour: no visible teeth.
    let face = f.faces(&img)[0];
    let mut painted = img.clone();
    let inner = mask::polygon(w, h, &face.landmarks.inner_lip());
    let inner = mask::morph(&inner, 3);
    for (x, y, p) in painted.enumerate_pixels_mut() {
        if inner.get_pixel(x, y).0[0] > 0 {
            *p = image::Rgb([150, 70, 75]);
        }
    }
    let e = TeethDb::build(
        &painted,
        &face.landmarks,
        &TeethDbConfig::default(),
        "painted",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no upper teeth visible"), "{e}");

    // Closed lips (inner contour collapsed onto its centre line).
    let mut closed = face.landmarks;
    for (up, lo) in [(61, 67), (62, 66), (63, 65)] {
        let m = closed.0[up].midpoint(closed.0[lo]);
        closed.0[up] = m;
        closed.0[lo] = m;
    }
    let e = TeethDb::build(&img, &closed, &TeethDbConfig::default(), "closed")
        .unwrap_err()
        .to_string();
    assert!(e.contains("lips are closed"), "{e}");

    // A reference at a wildly different scale: a warning with the factor.
    let cfg = TeethDbConfig::for_inter_eye(400.0);
    let (db, report) = TeethDb::build(&img, &face.landmarks, &cfg, "big").unwrap();
    assert!(db.meta.width > 800);
    let w = report
        .warnings
        .iter()
        .find(|w| w.contains("resampled by a factor of"))
        .expect("scale warning");
    assert!(
        w.contains(&format!("{:.2}", db.meta.resample_factor)),
        "{w}"
    );
}

#[test]
fn painted_lower_teeth_become_a_lower_layer_that_moves_with_the_opening() {
    let Some(mut f) = faces() else { return };
    let Some(photo) = common::shared("data/teeth/fgnet_franck_04117.jpg") else {
        return;
    };
    let img = read_rgb(&photo).unwrap();
    let face = f.faces(&img)[0];
    let lm = face.landmarks;
    // Paint lower incisors into the bottom of the dark opening: a band
    // 6 px high above the inner lower lip, cut into teeth by dark gaps.
    let inner = mask::polygon(img.width(), img.height(), &lm.inner_lip());
    let lip_y = lm.get(66).y;
    let mut painted = img.clone();
    for (x, y, p) in painted.enumerate_pixels_mut() {
        if inner.get_pixel(x, y).0[0] >= 128 && (y as f32) > lip_y - 7.0 {
            *p = if x % 11 == 0 {
                image::Rgb([60, 40, 40])
            } else {
                image::Rgb([222, 205, 170])
            };
        }
    }
    let (db, report) = TeethDb::build(&painted, &lm, &TeethDbConfig::default(), "painted").unwrap();
    assert!(db.meta.has_lower, "{report:?}");
    if let Some(dir) = std::env::var_os("INNERMOUTH_TEETH_SHEETS") {
        let sheet = innermouth::teeth::sheet::contact_sheet(&db, 5, 2);
        innermouth::raster::write_png(Path::new(&dir).join("painted_lower.png"), &sheet).unwrap();
    }
    let le = db.meta.lower_edge.unwrap();
    let gap = le.y - db.meta.upper_edge.y;
    assert!(gap > 5.0, "photo opening {gap}");
    // Image i: the lower layer's top sits i px below the upper edge.
    for i in [0usize, 10, 30, 50] {
        let im = &db.images[i];
        let lower = alpha_mask(&im.lower);
        let cx = le.x.round() as u32;
        let top = (0..db.meta.height)
            .find(|&y| lower.get_pixel(cx, y).0[0] >= 128 || lower.get_pixel(cx + 1, y).0[0] >= 128)
            .expect("lower teeth at the centre") as f32
            - 0.5;
        assert!(
            (top - (db.meta.upper_edge.y + i as f32)).abs() <= 1.5,
            "image {i}: lower top {top}, expected {}",
            db.meta.upper_edge.y + i as f32
        );
    }
    // The upper layer holds no lower teeth.
    let up = alpha_mask(&db.images[0].upper);
    let below = (0..db.meta.width)
        .flat_map(|x| (0..db.meta.height).map(move |y| (x, y)))
        .filter(|&(x, y)| up.get_pixel(x, y).0[0] >= 128 && y as f32 > le.y + 0.5)
        .count();
    assert_eq!(below, 0);
}

/// hdtf_rd_radio34's frame 89 shows upper teeth, a lit tongue and lower
/// teeth in front of it. The tongue is redder than the lips' Otsu split
/// expects of lips, so it used to become "lower teeth"; it must not.
#[test]
fn a_lit_tongue_is_not_taken_for_lower_teeth() {
    let Some(mut f) = faces() else { return };
    let Some(clip) = common::shared("data/talking/hdtf_rd_radio34.mp4") else {
        return;
    };
    let mut src = innermouth::video::open(&clip, innermouth::video::FrameRate::new(25, 1)).unwrap();
    let mut img = RgbImage::new(1, 1);
    for _ in 0..=89 {
        assert!(
            src.read_frame(&mut img).unwrap(),
            "{} is too short",
            clip.display()
        );
    }
    let lm = f.faces(&img)[0].landmarks;
    let (db, report) =
        TeethDb::build(&img, &lm, &TeethDbConfig::default(), "radio34 frame 89").unwrap();
    let lab = innermouth::teeth::lab::LabConverter::default();
    let mean_a = |layer: &innermouth::raster::RgbaImage| {
        let (mut sum, mut n) = (0.0, 0usize);
        // The layer's own colours: whole rows reach beyond the photo's
        // teeth, with the teeth's texture.
        for p in layer.pixels() {
            if p.0[3] >= 128 {
                sum += lab.lab([p.0[0], p.0[1], p.0[2]])[1];
                n += 1;
            }
        }
        (sum / n.max(1) as f32, n)
    };
    // The layers at the photo's own opening lie over the source crop.
    let own = db.nearest(
        db.meta
            .lower_edge
            .map_or(0.0, |l| l.y - db.meta.upper_edge.y),
    );
    let (upper_a, upper_n) = mean_a(&db.images[own].upper);
    let (lower_a, lower_n) = mean_a(&db.images[own].lower);
    assert!(upper_n > 100, "{report:?}");
    // Enamel's a* stays low; the tongue's is about 21.
    assert!(
        upper_a < 12.0,
        "upper teeth a* {upper_a:.1} over {upper_n} px"
    );
    // A lower row is there (the frame's own or one made from the upper
    // row), and it is enamel, not the tongue.
    assert!(lower_n > 100, "lower layer of {lower_n} px: {report:?}");
    assert!(
        lower_a < 14.0,
        "lower teeth a* {lower_a:.1} over {lower_n} px: the tongue?"
    );
    assert!(report.lower_area < 400, "{report:?}");
}
