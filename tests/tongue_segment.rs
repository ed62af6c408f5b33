//! Tongue segmentation against the hand-made masks of the real tongue photos
//! in `shared/data/tongue` (tongueseg_*_label.png: 0 = background,
//! non-zero = tongue).

mod common;

use innermouth::raster::read_rgb;
use innermouth::tongue::segment::{iou, segment, MouthClass, SegmentParams};

const IDS: [&str; 4] = ["2018101001_0", "276786_0", "276850_0", "277000_0"];
/// Every photo must reach this IoU (measured 0.77-0.90 when written).
const MIN_IOU: f32 = 0.70;
/// And their mean this one.
const MIN_MEAN_IOU: f32 = 0.80;

#[test]
fn tongue_iou_on_real_photos() {
    let mut ious = Vec::new();
    for id in IDS {
        let Some(img) = common::shared(&format!("data/tongue/tongueseg_{id}_img.png")) else {
            return;
        };
        let Some(label) = common::shared(&format!("data/tongue/tongueseg_{id}_label.png")) else {
            return;
        };
        let img = read_rgb(&img).unwrap();
        // palette PNG with indices 0/1: any non-zero grey is tongue
        let truth = image::open(&label).unwrap().into_luma8();
        let seg = segment(&img, &SegmentParams::default());
        let got = seg.mask(MouthClass::Tongue);
        let v = iou(&got, &truth);
        println!(
            "tongue IoU {id}: {v:.3} (hue threshold {:.1} deg, teeth {:.3}, lips {:.3})",
            seg.tongue_hue_threshold,
            seg.fraction(MouthClass::Teeth),
            seg.fraction(MouthClass::Lips)
        );
        if let Ok(dir) = std::env::var("INNERMOUTH_DEBUG_DIR") {
            got.save(format!("{dir}/tongueseg_{id}_mask.png")).unwrap();
        }
        ious.push(v);
    }
    let mean = ious.iter().sum::<f32>() / ious.len() as f32;
    println!("tongue IoU mean: {mean:.3}");
    for (id, v) in IDS.iter().zip(&ious) {
        assert!(*v >= MIN_IOU, "{id}: IoU {v:.3} < {MIN_IOU}");
    }
    assert!(mean >= MIN_MEAN_IOU, "mean IoU {mean:.3} < {MIN_MEAN_IOU}");
}
