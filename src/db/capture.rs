//! Building a tongue database from a capture video (METHOD 3.1): the
//! syllable-group annotation, reading the video's frames and writing one
//! RGBA tongue layer per annotated frame.
//!
//! ## Annotation format
//!
//! A UTF-8 text file with one recorded syllable group per line:
//!
//! ```text
//! # group           first  last     (0-based video frames, inclusive)
//! C(pe),B(ta)       0      59
//! C(pe),A(e),D      60     121
//! D,A(te),B(ta)     122    180
//! ```
//!
//! Fields are separated by spaces or tabs; `#` starts a comment; blank lines
//! are ignored. The group is spelled as in the database metadata: classes
//! joined by commas, the pattern in parentheses after A, B and C. Every
//! expected group (all 149 for a full database) must appear exactly once;
//! ranges may leave gaps (frames between groups are skipped) but must not
//! overlap. Missing, repeated, unknown and overlapping groups are errors that
//! name them.
//!
//! ## Design
//!
//! The layer extraction (segmenting the tongue and removing the teeth) is
//! passed in as a function, so this model-layer module does not depend on
//! the tongue stage; the binary wires in `tongue::segment`. Frames are
//! decoded by [`FfmpegSource`] and processed one at a time, and entries are streamed into a [`DbWriter`], so memory stays at a
//! few frames whatever the capture's length.

use std::path::Path;

use image::imageops::{self, FilterType};

use crate::error::{Error, Result};
use crate::raster::{RgbImage, RgbaImage};
use crate::video::{FfmpegSource, FrameSource};

use super::{DbSummary, DbWriter, Entry, LayerKind, SourceFrame, CROP_HEIGHT, CROP_WIDTH};

/// One annotated syllable group: its name and frame range.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GroupSpan {
    /// The group, e.g. `D,A(te),B(ta)`.
    pub group: String,
    /// First frame (0-based, inclusive).
    pub first: u32,
    /// Last frame (inclusive).
    pub last: u32,
    /// Line of the annotation file it came from (1-based).
    pub line: usize,
}

/// Parses and checks an annotation against the `expected` group names.
pub fn read_annotation(path: &Path, expected: &[String]) -> Result<Vec<GroupSpan>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
    parse_annotation(path, &text, expected)
}

/// Parses annotation `text` (read from `path`, used in errors).
pub fn parse_annotation(path: &Path, text: &str, expected: &[String]) -> Result<Vec<GroupSpan>> {
    let bad = |line: usize, what: String| Error::Annotation {
        path: path.to_path_buf(),
        line,
        what,
    };
    let mut spans: Vec<GroupSpan> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let fields: Vec<&str> = content.split_whitespace().collect();
        let [group, first, last] = fields[..] else {
            return Err(bad(
                line,
                format!(
                    "{content:?} has {} fields (expected: GROUP FIRST LAST, e.g. \
                     \"D,A(te),B(ta) 120 181\")",
                    fields.len()
                ),
            ));
        };
        let frame = |s: &str, which: &str| {
            s.parse::<u32>().map_err(|_| {
                bad(
                    line,
                    format!("{which} frame {s:?} is not a frame number (0, 1, 2, ...)"),
                )
            })
        };
        let (first, last) = (frame(first, "first")?, frame(last, "last")?);
        if first > last {
            return Err(bad(
                line,
                format!("group {group}: first frame {first} is after last frame {last}"),
            ));
        }
        if !expected.iter().any(|g| g == group) {
            return Err(bad(
                line,
                format!(
                    "{group:?} is not one of the {} syllable groups (spelled like \
                     \"D,A(te),B(ta)\" or \"C(pe),A(e),D\")",
                    expected.len()
                ),
            ));
        }
        if let Some(prev) = spans.iter().find(|s| s.group == group) {
            return Err(Error::AnnotationGroups {
                path: path.to_path_buf(),
                what: format!(
                    "group {group} appears twice (lines {} and {line})",
                    prev.line
                ),
            });
        }
        spans.push(GroupSpan {
            group: group.to_owned(),
            first,
            last,
            line,
        });
    }
    let mut sorted: Vec<&GroupSpan> = spans.iter().collect();
    sorted.sort_by_key(|s| (s.first, s.last));
    for pair in sorted.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if b.first <= a.last {
            return Err(Error::AnnotationGroups {
                path: path.to_path_buf(),
                what: format!(
                    "groups {} (line {}, frames {}..={}) and {} (line {}, frames {}..={}) overlap",
                    a.group, a.line, a.first, a.last, b.group, b.line, b.first, b.last
                ),
            });
        }
    }
    let missing: Vec<&String> = expected
        .iter()
        .filter(|g| !spans.iter().any(|s| &s.group == *g))
        .collect();
    if !missing.is_empty() {
        const SHOWN: usize = 12;
        let mut list: Vec<&str> = missing.iter().take(SHOWN).map(|s| s.as_str()).collect();
        let more = missing.len().saturating_sub(SHOWN);
        let tail = if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        };
        list.sort_unstable();
        return Err(Error::AnnotationGroups {
            path: path.to_path_buf(),
            what: format!(
                "{} of the {} syllable groups are missing: {}{tail}",
                missing.len(),
                expected.len(),
                list.join("  ")
            ),
        });
    }
    Ok(spans)
}

/// A rectangle of the source frame, px.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CropRect {
    /// Left edge.
    pub x: u32,
    /// Top edge.
    pub y: u32,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

impl CropRect {
    /// The largest centred rectangle of a `w` x `h` frame with the 241:201
    /// aspect of the database crops.
    #[must_use]
    pub fn centred(w: u32, h: u32) -> CropRect {
        let aspect = CROP_WIDTH as f32 / CROP_HEIGHT as f32;
        let (cw, ch) = if w as f32 / h as f32 > aspect {
            (((h as f32) * aspect).round() as u32, h)
        } else {
            (w, ((w as f32) / aspect).round() as u32)
        };
        let (cw, ch) = (cw.clamp(1, w), ch.clamp(1, h));
        CropRect {
            x: (w - cw) / 2,
            y: (h - ch) / 2,
            width: cw,
            height: ch,
        }
    }
}

/// Options of [`build_tongue_db`].
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureOptions {
    /// The person filmed (stored in every entry). Default: the video's file
    /// stem.
    pub person: Option<String>,
    /// The region of each frame that becomes the 241x201 crop (resized to
    /// it). Default: the largest centred 241:201 region.
    pub crop: Option<CropRect>,
}

/// Builds a tongue database from `video` and its annotation `spans`:
/// every annotated frame is cropped to 241x201, turned into an RGBA tongue
/// layer by `extract` (which must remove the teeth) and written to `out`
/// atomically. `progress` gets (frames done, frames total).
pub fn build_tongue_db(
    video: &Path,
    spans: &[GroupSpan],
    out: &Path,
    options: &CaptureOptions,
    mut extract: impl FnMut(&RgbImage) -> RgbaImage,
    mut progress: impl FnMut(u64, u64),
) -> Result<DbSummary> {
    crate::output::ensure_not_input(out, &[video])?;
    let mut frames = FfmpegSource::open(video)?;
    let (w, h) = (frames.info().width, frames.info().height);
    let crop = options.crop.unwrap_or_else(|| CropRect::centred(w, h));
    if crop.width == 0
        || crop.height == 0
        || crop.x.checked_add(crop.width).map_or(true, |r| r > w)
        || crop.y.checked_add(crop.height).map_or(true, |b| b > h)
    {
        return Err(Error::Invalid {
            what: "crop rectangle",
            value: format!("{}x{} at {},{}", crop.width, crop.height, crop.x, crop.y),
            expected: format!(
                "a non-empty rectangle inside the {w}x{h} frames of {}",
                video.display()
            ),
        });
    }
    let video_name = video
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| video.display().to_string());
    let person = options.person.clone().unwrap_or_else(|| {
        video
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "capture".into())
    });
    let mut order: Vec<&GroupSpan> = spans.iter().collect();
    order.sort_by_key(|s| s.first);
    let total: u64 = spans.iter().map(|s| u64::from(s.last - s.first) + 1).sum();
    let description = format!(
        "tongue database from capture {video_name}: {} groups, {total} frames, crop {}x{} at {},{}",
        spans.len(),
        crop.width,
        crop.height,
        crop.x,
        crop.y
    );
    let mut writer = DbWriter::create(out, &description)?;
    let mut frame = RgbImage::new(w, h);
    let mut done = 0u64;
    let mut position = 0u32; // index of the next frame the source returns
    for span in order {
        for f in span.first..=span.last {
            // skip to frame f
            loop {
                let at = position;
                if !frames.read_frame(&mut frame)? {
                    return Err(Error::AnnotationGroups {
                        path: video.to_path_buf(),
                        what: format!(
                            "group {} (annotation line {}) needs frames {}..={} but the video \
                             ends after {at} frames",
                            span.group, span.line, span.first, span.last
                        ),
                    });
                }
                position += 1;
                if at == f {
                    break;
                }
            }
            let region =
                imageops::crop_imm(&frame, crop.x, crop.y, crop.width, crop.height).to_image();
            let mouth = if (crop.width, crop.height) == (CROP_WIDTH, CROP_HEIGHT) {
                region
            } else {
                imageops::resize(&region, CROP_WIDTH, CROP_HEIGHT, FilterType::Triangle)
            };
            let layer = extract(&mouth);
            let mut e = Entry::new(LayerKind::TongueRgba, person.clone());
            e.source = Some(SourceFrame {
                video: video_name.clone(),
                frame: f,
            });
            e.group = Some(span.group.clone());
            e.group_index = Some(f - span.first);
            writer.push_rgba(e, &layer)?;
            done += 1;
            progress(done, total);
        }
    }
    writer.finish()
}
