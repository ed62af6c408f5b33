//! Building the lip database from ordinary speech video (METHOD 3.2).
//!
//! For every frame of every input video: find the face and its 68 landmarks
//! (through the [`LandmarkDetector`] seam, tracked with [`FaceTracker`]),
//! remove the head's roll (the eye line becomes horizontal), scale so that
//! the inter-eye distance is the working scale's
//! ([`LipBuildOptions::eye_distance`]), and cut a 241x201 crop centred on the
//! mouth with bilinear sampling: the shared [`MouthCrop`] (mouth corners at
//! the centre), so database crops align with the filter's own crops. The
//! landmarks are stored mapped into the crop's coordinates (eyes and brows
//! fall outside it, at negative y; they are kept, so later stages can
//! measure scale).
//!
//! Frames are skipped, and counted, when
//!
//! * no face is found;
//! * the crop is **blurred**: the variance of the Laplacian of its grey
//!   levels (the standard focus measure; motion blur and defocus both lower
//!   it) is below [`LipBuildOptions::min_sharpness`], or below
//!   [`LipBuildOptions::blur_ratio`] times the median of the video's face
//!   frames so far (after a warm-up of [`BLUR_WARMUP`] frames). The relative
//!   test matters: the focus measure depends on the video's resolution and
//!   contrast (sharp HDTF crops measure 25-190, the soft upscaled
//!   video-retalking clips 5-9 throughout), so one absolute threshold would
//!   either keep blurred HDTF frames or reject whole soft videos;
//! * it **nearly duplicates** an earlier kept crop of the same video: the
//!   mean absolute difference of 24x20 grey thumbnails is below
//!   [`LipBuildOptions::duplicate_threshold`] (talking heads hold poses for
//!   several frames; duplicates add size and no variety to eq. 3's search).
//!
//! A person with no usable frame at all is an error naming the person and
//! the counts, and no database is written.

use std::path::{Path, PathBuf};

use image::imageops::{self, FilterType};

use crate::error::{Error, Result};
use crate::face::mouth::{MouthCrop, MouthGeometry, WORKING_INTER_EYE};
use crate::face::{FaceTracker, LandmarkDetector, TrackerConfig};
use crate::raster::{GrayImage, RgbImage};
use crate::video::{FfmpegSource, FrameSource};

use super::{DbSummary, DbWriter, Entry, LayerKind, SourceFrame, CROP_HEIGHT, CROP_WIDTH};

/// Inter-eye distance of the working scale, px (see [`WORKING_INTER_EYE`]).
pub const WORKING_EYE_DISTANCE: f32 = WORKING_INTER_EYE;

/// Options of [`build_lip_db`].
#[derive(Debug, Clone, PartialEq)]
pub struct LipBuildOptions {
    /// Target inter-eye distance in px. Default: [`WORKING_EYE_DISTANCE`].
    pub eye_distance: f32,
    /// Crop width in px. Default: 241 (METHOD 3.2).
    pub crop_width: u32,
    /// Crop height in px. Default: 201 (METHOD 3.2).
    pub crop_height: u32,
    /// Frames whose crop has a Laplacian variance below this are blurred
    /// whatever the video. Default: 3 (grey levels squared: a nearly flat
    /// crop).
    pub min_sharpness: f32,
    /// Frames sharper than `min_sharpness` are still blurred below this
    /// fraction of the video's running median sharpness. Default: 0.5.
    pub blur_ratio: f32,
    /// Crops whose thumbnail differs from an earlier kept one of the same
    /// video by less than this mean absolute grey difference (0-255 scale)
    /// are duplicates. Default: 0.75 (consecutive HDTF frames differ by
    /// 1.4-4.7, held poses of the soft clips by 0.4-0.9).
    pub duplicate_threshold: f32,
}

impl Default for LipBuildOptions {
    fn default() -> Self {
        LipBuildOptions {
            eye_distance: WORKING_EYE_DISTANCE,
            crop_width: CROP_WIDTH,
            crop_height: CROP_HEIGHT,
            min_sharpness: 3.0,
            blur_ratio: 0.5,
            duplicate_threshold: 0.75,
        }
    }
}

impl LipBuildOptions {
    /// Checks the options' ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.eye_distance > 4.0 && self.eye_distance < 4096.0) {
            return Err(Error::Invalid {
                what: "inter-eye distance",
                value: self.eye_distance.to_string(),
                expected: "a distance in px between 4 and 4096".into(),
            });
        }
        if self.crop_width < 8
            || self.crop_height < 8
            || self.crop_width > 4096
            || self.crop_height > 4096
        {
            return Err(Error::Invalid {
                what: "lip crop size",
                value: format!("{}x{}", self.crop_width, self.crop_height),
                expected: "8..=4096 px per side".into(),
            });
        }
        if !(self.min_sharpness >= 0.0
            && self.duplicate_threshold >= 0.0
            && (0.0..=1.0).contains(&self.blur_ratio))
        {
            return Err(Error::Invalid {
                what: "blur/duplicate thresholds",
                value: format!(
                    "min sharpness {}, blur ratio {}, duplicate threshold {}",
                    self.min_sharpness, self.blur_ratio, self.duplicate_threshold
                ),
                expected: "thresholds >= 0 and a blur ratio in 0..=1".into(),
            });
        }
        Ok(())
    }
}

/// One input video and whose speech it is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LipSource {
    /// The video.
    pub video: PathBuf,
    /// The person speaking.
    pub person: String,
}

impl LipSource {
    /// One source per video, the speakers named by `persons` in order, or
    /// each by its video's file name when `persons` is empty.
    pub fn for_videos(videos: &[PathBuf], persons: &[String]) -> Result<Vec<LipSource>> {
        if !persons.is_empty() && persons.len() != videos.len() {
            return Err(Error::Invalid {
                what: "persons of the lip database's videos",
                value: format!("{} names for {} videos", persons.len(), videos.len()),
                expected: "one per video, in order, or none".into(),
            });
        }
        Ok(videos
            .iter()
            .enumerate()
            .map(|(i, v)| LipSource {
                video: v.clone(),
                person: persons.get(i).cloned().unwrap_or_else(|| {
                    v.file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_else(|| format!("person{i}"))
                }),
            })
            .collect())
    }
}

/// What happened to one video's frames.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LipVideoReport {
    /// The video.
    pub video: PathBuf,
    /// The person.
    pub person: String,
    /// Frames decoded.
    pub frames: u64,
    /// Crops written to the database.
    pub kept: u64,
    /// Frames without a face.
    pub no_face: u64,
    /// Frames skipped as blurred.
    pub blurred: u64,
    /// Frames skipped as near-duplicates.
    pub duplicates: u64,
}

/// The result of [`build_lip_db`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LipBuildReport {
    /// Per video, in input order.
    pub videos: Vec<LipVideoReport>,
    /// The written file.
    pub summary: DbSummary,
}

impl LipBuildOptions {
    /// The mouth-crop geometry these options describe.
    #[must_use]
    pub fn geometry(&self) -> MouthGeometry {
        MouthGeometry {
            width: self.crop_width,
            height: self.crop_height,
            inter_eye: self.eye_distance,
        }
    }
}

/// Variance of the 4-neighbour Laplacian of the grey levels (a focus
/// measure: higher = sharper).
#[must_use]
pub fn sharpness(img: &RgbImage) -> f32 {
    let g = imageops::grayscale(img);
    let (w, h) = g.dimensions();
    if w < 3 || h < 3 {
        return 0.0;
    }
    let (mut sum, mut sum2, mut n) = (0f64, 0f64, 0f64);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let v = |xx: u32, yy: u32| f64::from(g.get_pixel(xx, yy)[0]);
            let l = v(x - 1, y) + v(x + 1, y) + v(x, y - 1) + v(x, y + 1) - 4.0 * v(x, y);
            sum += l;
            sum2 += l * l;
            n += 1.0;
        }
    }
    let mean = sum / n;
    (sum2 / n - mean * mean) as f32
}

/// Face frames of a video before the relative blur test starts.
pub const BLUR_WARMUP: usize = 10;

/// Side of the duplicate-test thumbnails.
const THUMB: (u32, u32) = (24, 20);

fn thumbnail(img: &RgbImage) -> GrayImage {
    imageops::resize(
        &imageops::grayscale(img),
        THUMB.0,
        THUMB.1,
        FilterType::Triangle,
    )
}

fn median(v: &[f32]) -> f32 {
    let mut s = v.to_vec();
    s.sort_by(f32::total_cmp);
    s[s.len() / 2]
}

fn mean_abs_diff(a: &GrayImage, b: &GrayImage) -> f32 {
    let total: u32 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| u32::from(x.abs_diff(y)))
        .sum();
    total as f32 / a.as_raw().len() as f32
}

/// Builds a lip database from `sources` into `out` (atomically). `detector`
/// finds the landmarks; `progress` gets (video index, frames done in it,
/// frames expected in it if known).
pub fn build_lip_db<D: LandmarkDetector>(
    sources: &[LipSource],
    out: &Path,
    opts: &LipBuildOptions,
    detector: D,
    mut progress: impl FnMut(usize, u64, Option<u64>),
) -> Result<LipBuildReport> {
    opts.validate()?;
    if sources.is_empty() {
        return Err(Error::Invalid {
            what: "lip database inputs",
            value: "no videos".into(),
            expected: "at least one video".into(),
        });
    }
    let videos: Vec<&Path> = sources.iter().map(|s| s.video.as_path()).collect();
    crate::output::ensure_not_input(out, &videos)?;
    // Probe every input first, so a bad one fails before any work.
    let mut opened = Vec::with_capacity(sources.len());
    for s in sources {
        opened.push(FfmpegSource::open(&s.video)?);
    }
    let description = format!(
        "lip database: {} videos, {} persons; eye distance {} px, crop {}x{}, \
         min sharpness {}, blur ratio {}, duplicate threshold {}",
        sources.len(),
        {
            let mut p: Vec<&str> = sources.iter().map(|s| s.person.as_str()).collect();
            p.sort_unstable();
            p.dedup();
            p.len()
        },
        opts.eye_distance,
        opts.crop_width,
        opts.crop_height,
        opts.min_sharpness,
        opts.blur_ratio,
        opts.duplicate_threshold
    );
    let mut writer = DbWriter::create(out, &description)?;
    let mut tracker = FaceTracker::new(detector, TrackerConfig::default());
    let mut reports = Vec::with_capacity(sources.len());
    let mut frame = RgbImage::new(1, 1);
    let mut crop = RgbImage::new(opts.crop_width, opts.crop_height);
    for (vi, (source, mut frames)) in sources.iter().zip(opened).enumerate() {
        tracker.reset();
        let expected = frames.info().frames;
        let name = source
            .video
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| source.video.display().to_string());
        let mut r = LipVideoReport {
            video: source.video.clone(),
            person: source.person.clone(),
            ..LipVideoReport::default()
        };
        let mut kept_thumbs: Vec<GrayImage> = Vec::new();
        let mut sharp_seen: Vec<f32> = Vec::new();
        while frames.read_frame(&mut frame)? {
            let index = r.frames;
            r.frames += 1;
            progress(vi, r.frames, expected);
            let Some(face) = tracker.next_frame(&frame) else {
                r.no_face += 1;
                continue;
            };
            let lm = face.face.landmarks;
            let align = MouthCrop::new(&lm, opts.geometry());
            align.extract_into(&frame, &mut crop);
            let sharp = sharpness(&crop);
            sharp_seen.push(sharp);
            let relative_floor = if sharp_seen.len() > BLUR_WARMUP {
                opts.blur_ratio * median(&sharp_seen)
            } else {
                0.0
            };
            if sharp < opts.min_sharpness || sharp < relative_floor {
                r.blurred += 1;
                continue;
            }
            let thumb = thumbnail(&crop);
            if kept_thumbs
                .iter()
                .any(|t| mean_abs_diff(t, &thumb) < opts.duplicate_threshold)
            {
                r.duplicates += 1;
                continue;
            }
            kept_thumbs.push(thumb);
            let mut e = Entry::new(LayerKind::LipRgb, source.person.clone());
            e.source = Some(SourceFrame {
                video: name.clone(),
                frame: u32::try_from(index).unwrap_or(u32::MAX),
            });
            e.landmarks = lm.0.iter().map(|&p| align.to_crop.apply(p)).collect();
            writer.push_rgb(e, &crop)?;
            r.kept += 1;
        }
        reports.push(r);
    }
    // every person must have contributed
    let mut persons: Vec<&str> = sources.iter().map(|s| s.person.as_str()).collect();
    persons.sort_unstable();
    persons.dedup();
    for person in persons {
        let theirs: Vec<&LipVideoReport> = reports.iter().filter(|r| r.person == person).collect();
        if theirs.iter().all(|r| r.kept == 0) {
            let detail: Vec<String> = theirs
                .iter()
                .map(|r| {
                    format!(
                        "{}: {} frames, {} without a face, {} blurred, {} near-duplicates",
                        r.video.display(),
                        r.frames,
                        r.no_face,
                        r.blurred,
                        r.duplicates
                    )
                })
                .collect();
            return Err(Error::Video {
                path: theirs[0].video.clone(),
                what: format!("person {person:?} has no usable frame"),
                message: detail.join("; "),
            });
        }
    }
    let summary = writer.finish()?;
    Ok(LipBuildReport {
        videos: reports,
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_are_named_by_the_persons_given_or_their_file_names() {
        let videos = [PathBuf::from("a/anna.mp4"), PathBuf::from("b/ben.mkv")];
        let named = LipSource::for_videos(&videos, &["x".into(), "y".into()]).unwrap();
        assert_eq!(
            (named[0].person.as_str(), named[1].person.as_str()),
            ("x", "y")
        );
        let by_file = LipSource::for_videos(&videos, &[]).unwrap();
        assert_eq!(by_file[1].person, "ben");
        assert_eq!(by_file[0].video, videos[0]);
        let err = LipSource::for_videos(&videos, &["x".into()]).unwrap_err();
        assert!(err.to_string().contains("1 names for 2 videos"), "{err}");
    }
    use crate::face::Landmarks;
    use crate::raster::Point;
    use proptest::prelude::*;

    fn lm_with_eyes(re: Point, le: Point, mouth: Point) -> Landmarks {
        let mut pts = [mouth; 68];
        for p in &mut pts[36..42] {
            *p = re;
        }
        for p in &mut pts[42..48] {
            *p = le;
        }
        Landmarks(pts)
    }

    proptest! {
        #[test]
        fn alignment_levels_eyes_scales_and_centres(
            roll in -0.6f32..0.6, d in 30f32..300.0, mx in 100f32..400.0, my in 100f32..400.0
        ) {
            let mouth = Point::new(mx, my);
            let mid = Point::new(mx, my - d);
            let (s, c) = roll.sin_cos();
            let re = Point::new(mid.x - c * d / 2.0, mid.y - s * d / 2.0);
            let le = Point::new(mid.x + c * d / 2.0, mid.y + s * d / 2.0);
            let lm = lm_with_eyes(re, le, mouth);
            let opts = LipBuildOptions::default();
            let a = MouthCrop::new(&lm, opts.geometry());
            let (r2, l2, m2) = (a.to_crop.apply(re), a.to_crop.apply(le), a.to_crop.apply(mouth));
            prop_assert!((r2.y - l2.y).abs() < 1e-2);
            prop_assert!((r2.distance(l2) - opts.eye_distance).abs() < 1e-2);
            prop_assert!(r2.x < l2.x);
            prop_assert!((m2.x - 120.0).abs() < 1e-2 && (m2.y - 100.0).abs() < 1e-2);
            let back = a.to_frame().apply(m2);
            prop_assert!(back.distance(mouth) < 1e-2);
        }
    }

    #[test]
    fn sharpness_ranks_blur() {
        let sharp = RgbImage::from_fn(60, 50, |x, y| {
            let v = if (x / 3 + y / 3) % 2 == 0 { 200 } else { 40 };
            image::Rgb([v, v, v])
        });
        let blurred = imageops::blur(&sharp, 3.0);
        assert!(sharpness(&sharp) > 10.0 * sharpness(&blurred));
        let flat = RgbImage::from_pixel(60, 50, image::Rgb([90, 90, 90]));
        assert_eq!(sharpness(&flat), 0.0);
    }
}
