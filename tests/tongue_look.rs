//! The built-in tongue's look against the real tongue photos it was learned
//! from: the constants are what the photos measure, and the rendered tongue
//! measures like them.

mod common;

use image::Luma;
use innermouth::raster::{GrayImage, RgbImage};
use innermouth::tongue::learn::{learn, measure_photo, LAYOUT_ACROSS, LAYOUT_ALONG, LEARNED};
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
    assert!(close(l.grain, LEARNED.grain), "{}", l.grain);
    // What the figures say about real tongues: bluer than the lips, redder
    // at the tip than in the middle, a faint grain.
    assert!(l.of_lips[2] > l.of_lips[0]);
    let rg = |c: [f32; 3]| c[0] / c[1];
    assert!(rg(l.layout[0][0]) > rg(l.layout[2][0]));
    assert!((0.02..0.1).contains(&l.grain));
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
    eprintln!(
        "built-in grain {:.4}, layout at the tip {:?}",
        look.grain, look.layout[0][0]
    );
    assert!(
        (0.5 * LEARNED.grain..2.0 * LEARNED.grain).contains(&look.grain),
        "grain {} against the photos' {}",
        look.grain,
        LEARNED.grain
    );
    let rg = |c: [f32; 3]| c[0] / c[1];
    assert!(
        rg(look.layout[0][0]) > rg(look.layout[LAYOUT_ALONG - 1][0]),
        "tip {:?} is redder than the middle {:?}",
        look.layout[0][0],
        look.layout[LAYOUT_ALONG - 1][0]
    );
}
