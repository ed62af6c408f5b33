//! Teeth placement: eq. (1), face-aligned constancy under head rotation and
//! scale, and the accuracy bound on a photo warped with known jaw openings.

mod common;

use innermouth::face::{DlibLandmarks, Landmarks, MouthCrop, MouthGeometry};
use innermouth::raster::warp::{warp_into, Similarity};
use innermouth::raster::{read_rgb, Point, RgbImage, RgbaImage};
use innermouth::teeth::accuracy::{measure_frame, segment_frame};
use innermouth::teeth::place::TeethAnchoring;
use innermouth::teeth::{build_from_photo, SkullAnchors, TeethDb, TeethPlacer};
use proptest::prelude::*;

/// Jaw points (lower jaw line, lower lip, chin) that move when the mouth opens.
fn jaw_points() -> Vec<usize> {
    let mut v: Vec<usize> = (4..=12).collect();
    v.extend(55..=59);
    v.extend(65..=67);
    v
}

/// `lm` with the jaw opened by `k` px of the crop at `g` (along the face's down).
fn open_jaw(lm: &Landmarks, g: MouthGeometry, k: f32) -> Landmarks {
    let crop = MouthCrop::new(lm, g);
    let back = crop.to_frame();
    let mut out = *lm;
    for i in jaw_points() {
        let c = crop.to_crop.apply(lm.get(i));
        out.0[i] = back.apply(Point::new(c.x, c.y + k));
    }
    out
}

fn moved(lm: &Landmarks, t: &Similarity) -> Landmarks {
    let mut out = *lm;
    for p in out.0.iter_mut() {
        *p = t.apply(*p);
    }
    out
}

fn photo_db() -> Option<&'static (TeethDb, Landmarks)> {
    static DB: std::sync::OnceLock<Option<(TeethDb, Landmarks)>> = std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let photo = common::shared("data/teeth/fgnet_franck_04117.jpg")?;
        let mut f = common::landmarks()?;
        let (db, _) = build_from_photo(&photo, &mut f, None).unwrap();
        let lm = f.faces(&read_rgb(&photo).unwrap())[0].landmarks;
        Some((db, lm))
    })
    .as_ref()
}

#[test]
fn eq1_chooses_the_image_of_the_jaw_opening() {
    let Some((db, lm)) = photo_db().map(|(d, l)| (d, *l)) else {
        return;
    };
    let g = db.geometry();
    // Reference: the lips closed onto their centre line.
    let mut closed = lm;
    for (u, l) in [(61, 67), (62, 66), (63, 65)] {
        let m = closed.0[u].midpoint(closed.0[l]);
        closed.0[u] = m;
        closed.0[l] = m;
    }
    let mut placer = TeethPlacer::new(db.clone(), &closed);
    let (mut up, mut lo) = (RgbaImage::new(1, 1), RgbaImage::new(1, 1));
    // The lower teeth drop a share of the chin's drop: the jaw is opened
    // by what gives a teeth opening of k px.
    let of_chin = innermouth::teeth::place::LOWER_TEETH_OF_CHIN;
    for k in 0..=50 {
        let frame = open_jaw(&closed, g, k as f32 / of_chin);
        let crop = placer.crop_for(&frame);
        let p = placer.place_into(&frame, &crop, &mut up, &mut lo).unwrap();
        assert!((p.opening - k as f32).abs() < 0.05, "k {k}: {p:?}");
        assert_eq!(p.index, k, "k {k}: {p:?}");
        assert_eq!(p.db_opening, k as f32);
    }
    // Wider than the database: the last image.
    let frame = open_jaw(&closed, g, 70.0 / of_chin);
    let crop = placer.crop_for(&frame);
    assert_eq!(
        placer
            .place_into(&frame, &crop, &mut up, &mut lo)
            .unwrap()
            .index,
        50
    );
    // A crop of another geometry is refused, not misplaced.
    let other = MouthCrop::new(&frame, MouthGeometry { width: 101, ..g });
    let e = placer
        .place_into(&frame, &other, &mut up, &mut lo)
        .unwrap_err();
    assert!(e.to_string().contains("mouth crop geometry"), "{e}");
}

#[test]
fn placed_teeth_stay_inside_the_inner_lips() {
    let Some((db, lm)) = photo_db().map(|(d, l)| (d, *l)) else {
        return;
    };
    let mut placer = TeethPlacer::new(db.clone(), &lm);
    let frame = open_jaw(&lm, db.geometry(), 8.0);
    let crop = placer.crop_for(&frame);
    let (mut up, mut lo) = (RgbaImage::new(1, 1), RgbaImage::new(1, 1));
    placer.place_into(&frame, &crop, &mut up, &mut lo).unwrap();
    let inner = innermouth::raster::mask::polygon(
        up.width(),
        up.height(),
        &crop.landmarks_in_crop(&frame).inner_lip(),
    );
    let opaque = up.pixels().filter(|p| p.0[3] > 0).count();
    assert!(opaque > 300, "{opaque}");
    for (p, m) in up
        .pixels()
        .chain(lo.pixels())
        .zip(inner.pixels().chain(inner.pixels()))
    {
        assert!(
            p.0[3] <= m.0[0],
            "alpha {} over coverage {}",
            p.0[3],
            m.0[0]
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// A head that tilts, comes closer or moves in the image does not open
    /// or shift the teeth (everything is measured in the face-aligned frame).
    #[test]
    fn head_rotation_and_scale_do_not_change_the_opening(
        angle in -0.5f32..0.5,
        scale in 0.5f32..2.0,
        tx in -80.0f32..80.0,
        ty in -80.0f32..80.0,
        k in 0.0f32..40.0,
    ) {
        let Some((db, lm)) = photo_db().map(|(d, l)| (d, *l)) else { return Ok(()) };
        let g = db.geometry();
        let anchors = SkullAnchors::from_closed_mouth(&lm, g);
        let frame = open_jaw(&lm, g, k);
        let base = anchors.predict(&frame, &MouthCrop::new(&frame, g));
        let t = Similarity::about(Point::new(300.0, 300.0), angle, scale, Point::new(300.0 + tx, 300.0 + ty));
        let head = moved(&frame, &t);
        let got = anchors.predict(&head, &MouthCrop::new(&head, g));
        prop_assert!((got.opening - base.opening).abs() < 0.02, "{got:?} vs {base:?}");
        prop_assert!(got.upper.distance(base.upper) < 0.02);
        prop_assert!(got.lower.distance(base.lower) < 0.02);
        prop_assert_eq!(db.nearest(got.opening), db.nearest(base.opening));
    }
}

/// The photo with its jaw opened by `k` px of the photo: everything below
/// the cut line `cut_y` moves down; the gap is cavity inside the mouth
/// (`x0..x1`) and stretched skin outside it.
fn open_jaw_image(img: &RgbImage, cut_y: f32, x0: f32, x1: f32, k: u32) -> RgbImage {
    let cut = cut_y.round() as u32;
    RgbImage::from_fn(img.width(), img.height(), |x, y| {
        if y < cut {
            *img.get_pixel(x, y)
        } else if y >= cut + k {
            *img.get_pixel(x, y - k)
        } else if (x as f32) > x0 && (x as f32) < x1 {
            image::Rgb([22, 12, 12])
        } else {
            *img.get_pixel(x, cut)
        }
    })
}

#[test]
fn synthetic_jaw_openings_are_predicted_within_bounds() {
    let Some(photo) = common::shared("data/teeth/biden_official_portrait.jpg") else {
        return;
    };
    let Some(mut f) = common::landmarks() else {
        return;
    };
    let full = read_rgb(&photo).unwrap();
    let img = image::imageops::resize(&full, 600, 600, image::imageops::FilterType::Triangle);
    let lm = f.faces(&img)[0].landmarks;
    let g = MouthGeometry::default();
    let (crop, seg) = segment_frame(&img, &lm, g);
    let edge = seg.upper_edge.expect("upper teeth in the photo");
    let per_crop = 1.0 / crop.to_crop.scale();
    let cut_y = crop.to_frame().apply(Point::new(edge.x, edge.y + 0.5)).y;
    let xs: Vec<f32> = lm.outer_lip().iter().map(|p| p.x).collect();
    let (x0, x1) = (
        xs.iter().copied().fold(f32::MAX, f32::min),
        xs.iter().copied().fold(f32::MIN, f32::max),
    );
    let frame_at = |k_crop: f32, f: &mut DlibLandmarks, tilt: &Similarity| {
        let k = (k_crop * per_crop).round() as u32;
        let opened = open_jaw_image(&img, cut_y, x0, x1, k);
        let mut out = RgbImage::new(opened.width(), opened.height());
        warp_into(&opened, &mut out, &tilt.inverse());
        let lm = f.faces(&out)[0].landmarks;
        (out, lm, k as f32 / per_crop)
    };
    let level = Similarity::IDENTITY;
    // The reference: the jaw a little open, so that the lower tooth showing
    // under the incisors separates; its edges are measured.
    let (ref_img, ref_lm, ref_k) = frame_at(0.0, &mut f, &level);
    let (_, ref_seg) = segment_frame(&ref_img, &ref_lm, g);
    let u = ref_seg.upper_edge.expect("reference upper edge");
    // Where the lower teeth are not separated, their edge is taken at the
    // upper one (the lip-boundary assumption of a closed bite).
    let l = ref_seg.lower_edge.unwrap_or(u);
    let anchors = SkullAnchors::from_edges(&ref_lm, g, u, l);
    let tilt = Similarity::about(
        Point::new(300.0, 300.0),
        0.12,
        0.9,
        Point::new(290.0, 310.0),
    );
    let (mut worst_upper, mut worst_opening) = (0f32, 0f32);
    for (k_crop, t) in [
        (10.0, &level),
        (16.0, &level),
        (22.0, &level),
        (14.0, &tilt),
        (20.0, &tilt),
    ] {
        let (frame, lm, k) = frame_at(k_crop, &mut f, t);
        let c = measure_frame(0, &frame, &lm, &anchors, g);
        let predicted_opening = c.predicted_lower - c.predicted_upper;
        let known = (l.y - u.y) + (k - ref_k);
        eprintln!(
            "jaw +{k:.1} px: opening predicted {predicted_opening:.2}, known {known:.2}; \
             upper error {:?}, lower error {:?}",
            c.upper_error(),
            c.lower_error()
        );
        let up = c.upper_error().expect("upper teeth measured");
        worst_upper = worst_upper.max(up);
        worst_opening = worst_opening.max((predicted_opening - known).abs());
        if let Some(lo) = c.lower_error() {
            worst_upper = worst_upper.max(lo);
        }
    }
    // The upper teeth follow the nose to within 2 px of where the
    // segmentation sees them. The opening comes from the detected chin,
    // which dlib places 2-5 px too low on these stretched synthetic faces
    // (measured: 2.0-4.9 px over the known opening); the bound holds that.
    assert!(worst_upper < 2.0, "upper edge error {worst_upper:.2} px");
    assert!(worst_opening < 5.5, "opening error {worst_opening:.2} px");
}

#[test]
fn photo_anchors_put_the_teeth_where_the_photo_shows_them() {
    let Some((db, lm)) = photo_db().map(|(d, l)| (d, *l)) else {
        return;
    };
    let g = db.geometry();
    // The franck photo shows upper teeth only: give it a lower edge.
    let mut meta = db.meta.clone();
    assert!(meta.lower_edge.is_none() && meta.photo_nose_chin.is_some());
    let lower = Point::new(meta.upper_edge.x + 1.0, meta.upper_edge.y + 20.0);
    meta.lower_edge = Some(lower);
    // Closed-frame anchors far off: the photo's own vectors replace both.
    let off = SkullAnchors {
        nose_to_upper: Point::new(0.0, 100.0),
        chin_to_lower: Point::new(0.0, -100.0),
        inter_eye: g.inter_eye,
        rest_chin: None,
    };
    let a = TeethAnchoring::Photo.anchors(off, &meta, 4.6);
    // The photo's face, however it lies in the image, gets its own edges.
    for t in [
        Similarity::about(Point::new(0.0, 0.0), 0.0, 1.0, Point::new(0.0, 0.0)),
        Similarity::about(Point::new(300.0, 300.0), 0.2, 1.3, Point::new(-40.0, 25.0)),
    ] {
        let face = moved(&lm, &t);
        let crop = MouthCrop::new(&face, g);
        let e = a.predict(&face, &crop);
        let d = |p: Point, q: Point| (p.x - q.x).hypot(p.y - q.y);
        assert!(
            d(e.upper, db.meta.upper_edge) < 0.05,
            "{e:?} vs {:?}",
            db.meta
        );
        assert!(d(e.lower, lower) < 0.05, "{e:?} vs {:?}", db.meta);
    }
    // Closed anchoring keeps the closed frames' vectors (and the rest display).
    let c = TeethAnchoring::Closed.anchors(off, &meta, 4.6);
    assert_eq!(c.chin_to_lower, off.chin_to_lower);
    assert!(
        (c.nose_to_upper.y - (100.0 + 4.6 * g.inter_eye / 110.0)).abs() < 1e-3,
        "{c:?}"
    );
    // Without the photo's landmarks (an older database) or lower teeth,
    // the closed frames' vectors stay.
    meta.lower_edge = None;
    assert_eq!(
        TeethAnchoring::Photo.anchors(off, &meta, 0.0).chin_to_lower,
        off.chin_to_lower
    );
    meta.photo_nose_chin = None;
    assert_eq!(TeethAnchoring::Photo.anchors(off, &meta, 0.0), off);
}

#[test]
fn a_photo_without_lower_teeth_keeps_them_behind_its_lower_lip() {
    let Some((db, lm)) = photo_db().map(|(d, l)| (d, *l)) else {
        return;
    };
    let g = db.geometry();
    // The franck photo: an open, laughing mouth, upper teeth only.
    assert!(!db.meta.has_lower && db.meta.photo_lower_lip.is_some());
    // Anchors from the photo's own face with its lips closed onto their
    // centre line, as a clip of this face would give them.
    let mut closed = lm;
    for (u, l) in [(61, 67), (62, 66), (63, 65)] {
        let m = closed.0[u].midpoint(closed.0[l]);
        closed.0[u] = m;
        closed.0[l] = m;
    }
    let anchors = SkullAnchors::from_closed_mouth(&closed, g);
    let crop = MouthCrop::new(&lm, g);
    let lip = crop.landmarks_in_crop(&lm).get(66).y;
    // The closed lip line puts the lower teeth in view at the photo's
    // opening, where the photo shows none.
    let before = anchors.predict(&lm, &crop).lower.y;
    assert!(before < lip - 2.0, "lower edge {before:.1} vs lip {lip:.1}");
    let bounded = anchors.with_lower_hidden_as_in(&db.meta);
    let after = bounded.predict(&lm, &crop).lower.y;
    assert!(
        (after - lip).abs() < 0.05,
        "lower edge {after:.2} vs lip {lip:.2}"
    );
    // Lower already, or with lower teeth in the photo: unchanged.
    assert_eq!(bounded.with_lower_hidden_as_in(&db.meta), bounded);
    let mut with_lower = db.meta.clone();
    with_lower.has_lower = true;
    assert_eq!(anchors.with_lower_hidden_as_in(&with_lower), anchors);
    // The default preset bounds them, the paper's does not.
    use innermouth::pipeline::settings::Preset;
    let default = Preset::Improved.settings().teeth_anchors(anchors, &db.meta);
    assert!(default.chin_to_lower.y > anchors.chin_to_lower.y);
    let paper = Preset::Paper.settings().teeth_anchors(anchors, &db.meta);
    assert_eq!(paper.chin_to_lower, anchors.chin_to_lower);
}
