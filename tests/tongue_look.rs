//! The built-in tongue's look against the real tongue photos it was learned
//! from: the constants are what the photos measure, and the rendered tongue
//! measures like them.

mod common;

use image::Luma;
use innermouth::raster::{GrayImage, RgbImage};
use innermouth::tongue::learn::{
    learn, measure_photo, measure_texture, LAYOUT_ACROSS, LAYOUT_ALONG, LEARNED, OUTLINE_BINS,
    TEXTURE_WIDTH,
};
use innermouth::tongue::procedural::{render, Pose, TongueStyle};

const PHOTOS: [&str; 4] = ["2018101001_0", "276786_0", "276850_0", "277000_0"];

#[test]
fn the_learned_constants_are_what_the_photos_measure() {
    let mut looks = Vec::new();
    for id in PHOTOS {
        let Some(img) = common::shared(&format!("data/tongue/tongueseg_{id}_img.png")) else {
            return;
        };
        let Some(mask) = common::shared(&format!("data/tongue/tongueseg_{id}_label.png")) else {
            return;
        };
        let img = image::open(img).unwrap().to_rgb8();
        let mask = image::open(mask).unwrap().to_luma8();
        looks.push(measure_photo(&img, &mask).expect("a tongue in every photo"));
    }
    let l = learn(&looks);
    let close = |a: f32, b: f32| (a - b).abs() < 2e-3;
    for k in 0..3 {
        assert!(close(l.of_lips[k], LEARNED.of_lips[k]), "{:?}", l.of_lips);
        for v in 0..LAYOUT_ALONG {
            for u in 0..LAYOUT_ACROSS {
                assert!(
                    close(l.layout[v][u][k], LEARNED.layout[v][u][k]),
                    "layout[{v}][{u}] {:?}",
                    l.layout[v][u]
                );
            }
        }
    }
    for i in 0..OUTLINE_BINS {
        assert!(
            close(l.outline[i], LEARNED.outline[i]),
            "outline {:?}",
            l.outline
        );
    }
    for (b, (got, want)) in l.texture.iter().zip(&LEARNED.texture).enumerate() {
        assert!(close(got.contrast, want.contrast), "band {b}: {got:?}");
        for k in 0..3 {
            assert!(close(got.colour[k], want.colour[k]), "band {b}: {got:?}");
        }
    }
    // What the figures say about real tongues: bluer than the lips, redder
    // at the tip than in the middle, a faint and pale detail, a tip that
    // tapers over about half the tongue's width.
    assert!(l.of_lips[2] > l.of_lips[0]);
    let rg = |c: [f32; 3]| c[0] / c[1];
    assert!(rg(l.layout[0][0]) > rg(l.layout[2][0]));
    for b in &l.texture {
        assert!((0.01..0.06).contains(&b.contrast), "{b:?}");
        assert!(b.colour[0] < 1.0 && b.colour[1] > 1.0, "{b:?}");
    }
    assert!(l.outline[0] < 0.4 && l.outline[4] > 0.6 && l.outline[OUTLINE_BINS - 1] > 0.9);
}

#[test]
fn the_built_in_tongue_measures_like_the_photos() {
    // The /e/ pose in full light, measured as a photo is: its alpha is the
    // mask, the tip at the top.
    let mut pose = Pose::VOWEL_E;
    pose.depth_shade = 0.0;
    pose.recede = 0.0;
    let layer = render(&pose, &TongueStyle::default());
    let img = RgbImage::from_fn(layer.width(), layer.height(), |x, y| {
        let p = layer.get_pixel(x, y).0;
        image::Rgb([p[0], p[1], p[2]])
    });
    let mask = GrayImage::from_fn(layer.width(), layer.height(), |x, y| {
        Luma([if layer.get_pixel(x, y).0[3] == 255 {
            255
        } else {
            0
        }])
    });
    let look = measure_photo(&img, &mask).unwrap();
    let texture = measure_texture(&img, &mask, TEXTURE_WIDTH).unwrap();
    eprintln!("built-in texture {texture:?}, outline {:?}", look.outline);
    for (b, (got, want)) in texture.iter().zip(&LEARNED.texture).enumerate() {
        assert!(
            (0.6 * want.contrast..1.6 * want.contrast).contains(&got.contrast),
            "band {b}: {got:?} against the photos' {want:?}"
        );
        assert!(
            got.colour[0] < 1.0 && got.colour[1] > 1.0,
            "band {b}: pale specks, as on the photos: {got:?}"
        );
    }
    // The tip's taper is the photos': within 0.1 of their outline where
    // the built-in's crop shows the tongue whole.
    for i in 0..OUTLINE_BINS / 2 {
        assert!(
            (look.outline[i] - LEARNED.outline[i]).abs() < 0.1,
            "outline {:?} against {:?}",
            look.outline,
            LEARNED.outline
        );
    }
    let rg = |c: [f32; 3]| c[0] / c[1];
    assert!(
        rg(look.layout[0][0]) > rg(look.layout[LAYOUT_ALONG - 1][0]),
        "tip {:?} is redder than the middle {:?}",
        look.layout[0][0],
        look.layout[LAYOUT_ALONG - 1][0]
    );
}
