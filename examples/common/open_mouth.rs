//! A frame's opening as the measurement examples see it: the mouth crop
//! at the working scale, its segmentation, and the opening region (what
//! the segmentation calls teeth, tongue or cavity, or what lies inside the
//! inner lip, within the outer lip).

use innermouth::eval::protocol::segment_inner_mouth;
use innermouth::face::{Landmarks, MouthCrop, MouthGeometry};
use innermouth::raster::{mask, GrayImage, RgbImage};
use innermouth::teeth::segment::{MouthClass, MouthSegmentation};

/// One frame's mouth, cut and segmented.
pub struct OpenMouth {
    /// The mouth crop at the working scale.
    pub img: RgbImage,
    /// Its segmentation.
    pub seg: MouthSegmentation,
    /// The landmarks in the crop.
    pub lmc: Landmarks,
    /// The outer-lip polygon (0/255).
    pub outer: GrayImage,
    /// The inner-lip polygon (0/255).
    pub inner: GrayImage,
    /// Per crop pixel, whether it is in the opening.
    pub region: Vec<bool>,
}

/// Whether a segmentation class is the inside of the mouth.
pub fn inside_class(c: MouthClass) -> bool {
    matches!(
        c,
        MouthClass::Teeth | MouthClass::Tongue | MouthClass::Cavity
    )
}

/// `frame`'s mouth with face `lm`.
pub fn open_mouth(frame: &RgbImage, lm: &Landmarks) -> OpenMouth {
    let crop = MouthCrop::new(lm, MouthGeometry::default());
    let img = crop.extract(frame);
    let seg = segment_inner_mouth(frame, lm);
    let lmc = crop.landmarks_in_crop(lm);
    let (w, h) = img.dimensions();
    let outer = mask::polygon(w, h, &lmc.outer_lip());
    let inner = mask::polygon(w, h, &lmc.inner_lip());
    let region = (0..(w * h) as usize)
        .map(|i| {
            (inside_class(seg.class[i]) || inner.as_raw()[i] >= 128) && outer.as_raw()[i] >= 128
        })
        .collect();
    OpenMouth {
        img,
        seg,
        lmc,
        outer,
        inner,
        region,
    }
}
