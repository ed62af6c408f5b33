//! The paper's sentence text (METHOD 1, "Inputs"): which syllable is
//! uttered at which frame, one `syllable:frame` entry per syllable
//! (`te:36` = /t e/ from frame 36).
//!
//! - Entries are separated by line breaks or blanks; blank lines and `#`
//!   comments (to the end of the line) are ignored.
//! - Frames are 0-based video frames and must increase strictly.
//! - The syllable is spelled as the paper does (`ai`, `te`, `je`, `lou`,
//!   `the` for /θ e/), in IPA, or in ARPAbet separated by blanks or `-`
//!   (`T-EH1`); see [`parse_syllable_spelling`].
//! - `sil`, `sp`, `_` or `-` mark silence: the syllable before ends there.
//! - Each syllable lasts until the next entry. The last one lasts the
//!   median length of the others (or [`LAST_SYLLABLE_SECONDS`] when it is
//!   alone); end the text with `sil:N` to say where it ends.

use std::path::Path;

use super::{parse_error, Format, TimedSyllable, Timeline};
use crate::error::Result;
use crate::phonetics::{is_silence_label, parse_syllable_spelling, Syllable};

/// Length given to a lone last syllable with nothing to compare: 0.2 s, a
/// typical English syllable.
pub const LAST_SYLLABLE_SECONDS: f64 = 0.2;

/// Largest frame number accepted (about 4.6 days at 60 fps).
pub const MAX_FRAME: u32 = 24_000_000;

/// Parses sentence text; see the module docs.
pub fn parse(text: &str, path: &Path, fps: f64) -> Result<Timeline> {
    let expected = "`syllable:frame`, e.g. `te:36`";
    // (label, syllable or None for silence, frame, line)
    let mut entries: Vec<(String, Option<Syllable>, u32, usize)> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let content = raw.split('#').next().unwrap_or("");
        for entry in content.split_whitespace() {
            let Some((label, frame)) = entry.rsplit_once(':') else {
                return Err(parse_error(
                    path,
                    line,
                    format!("entry '{entry}'"),
                    expected,
                ));
            };
            let frame: u32 = frame
                .parse()
                .ok()
                .filter(|f| *f <= MAX_FRAME)
                .ok_or_else(|| {
                    parse_error(
                        path,
                        line,
                        format!("frame '{frame}' in '{entry}'"),
                        format!("a frame number from 0 to {MAX_FRAME}"),
                    )
                })?;
            if let Some((_, _, prev, prev_line)) = entries.last() {
                if frame <= *prev {
                    return Err(parse_error(
                        path,
                        line,
                        format!("frame {frame} of '{entry}' is not after frame {prev} (line {prev_line})"),
                        "frames that increase from entry to entry",
                    ));
                }
            }
            if is_silence_label(label) {
                entries.push((label.to_string(), None, frame, line));
                continue;
            }
            let phonemes = parse_syllable_spelling(label).map_err(|c| {
                parse_error(
                    path,
                    line,
                    format!("unknown character {c} in syllable '{label}'"),
                    "a syllable in the paper's spelling (ai, te, je), IPA or ARPAbet",
                )
            })?;
            let syllable = Syllable::from_phonemes(&phonemes).map_err(|n| {
                parse_error(
                    path,
                    line,
                    format!("'{label}' has {n} vowels"),
                    "one syllable per entry (split it, e.g. `je:10 lou:16`)",
                )
            })?;
            entries.push((label.to_string(), Some(syllable), frame, line));
        }
    }
    if !entries.iter().any(|e| e.1.is_some()) {
        return Err(parse_error(
            path,
            text.lines().count().max(1),
            "no syllable entries",
            expected,
        ));
    }
    let mut lengths: Vec<u32> = entries.windows(2).map(|w| w[1].2 - w[0].2).collect();
    lengths.sort_unstable();
    let last_len = if lengths.is_empty() {
        ((LAST_SYLLABLE_SECONDS * fps).round() as u32).max(1)
    } else {
        lengths[lengths.len() / 2].max(1)
    };
    let mut syllables = Vec::new();
    for (k, (label, syl, frame, _)) in entries.iter().enumerate() {
        let Some(syllable) = syl else { continue };
        let end = entries
            .get(k + 1)
            .map_or(frame.saturating_add(last_len), |e| e.2);
        syllables.push(TimedSyllable {
            label: label.clone(),
            syllable: syllable.clone(),
            start_frame: *frame,
            end_frame: end,
        });
    }
    Ok(Timeline {
        fps,
        syllables,
        warnings: Vec::new(),
        source: path.to_path_buf(),
        format: Format::Sentence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    #[test]
    fn entries_comments_silence_and_last_length() {
        let t = parse(
            "# paper\nai:0 te:6\n\nik:12 # end\nsil:20\nje:30\n",
            Path::new("s.txt"),
            30.0,
        )
        .unwrap();
        let spans: Vec<_> = t
            .syllables
            .iter()
            .map(|s| (s.label.as_str(), s.start_frame, s.end_frame))
            .collect();
        // lengths between entries: 6, 6, 8, 10 -> median (index 2 of sorted) = 8
        assert_eq!(
            spans,
            [("ai", 0, 6), ("te", 6, 12), ("ik", 12, 20), ("je", 30, 38)]
        );
    }

    #[test]
    fn errors_name_file_line_and_expectation() {
        let e = parse("ai:0\nte:x\n", Path::new("f.txt"), 30.0).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("f.txt:2"), "{msg}");
        assert!(msg.contains("expected"), "{msg}");
        let e = parse("ai:10\nte:5\n", Path::new("f.txt"), 30.0).unwrap_err();
        assert!(matches!(e, Error::TimingParse { line: 2, .. }), "{e}");
        assert!(e.to_string().contains("not after frame 10"));
        assert!(parse("jelou:3", Path::new("f"), 30.0).is_err());
        assert!(parse("t%:3", Path::new("f"), 30.0).is_err());
        assert!(parse("te", Path::new("f"), 30.0).is_err());
        assert!(parse("# nothing\n", Path::new("f"), 30.0).is_err());
        assert!(parse("te:99999999999", Path::new("f"), 30.0).is_err());
    }

    #[test]
    fn lone_syllable_lasts_a_typical_syllable() {
        let t = parse("te:3", Path::new("f"), 30.0).unwrap();
        assert_eq!(
            (t.syllables[0].start_frame, t.syllables[0].end_frame),
            (3, 9)
        );
    }
}
