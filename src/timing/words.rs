//! Word-level inputs: GRID `.align` files, timed words in seconds, and
//! plain transcripts, turned into phonemes with CMUdict ([`super::cmudict`])
//! and into syllables by onset maximisation.
//!
//! - **GRID `.align`**: `start end word` per line, times in GRID's units of
//!   1/1000 frame at 25 fps ([`GRID_UNITS_PER_SECOND`]); `sil` and `sp` are
//!   silence.
//! - **Timed words**: `start end word` per line, times in seconds (blank
//!   lines and `#` comments allowed).
//! - **Plain transcript**: words only; they are spread over the whole clip
//!   in proportion to their phoneme counts, with a warning, since nothing
//!   says when they are spoken.
//!
//! Within a word, phones share the word's time in proportion to a weight
//! of 2 for vowels and 1 for consonants (vowels last about twice as long as
//! consonants in running speech). A word missing from the dictionary is
//! spelled letter by letter with the sentence-text romanisation
//! ([`parse_syllable_spelling`]) and a warning names it; a word that cannot
//! be spelled either is treated as silence, with a warning.

use std::path::Path;

use super::{
    cmudict, parse_error, seconds_to_frames, timeline_from_phones, Format, PhoneSpan, Timeline,
};
use crate::error::Result;
use crate::phonetics::{is_silence_label, parse_syllable_spelling, Phoneme};

/// GRID `.align` time units per second: 1/1000 frame at 25 fps.
pub const GRID_UNITS_PER_SECOND: f64 = 25_000.0;

/// Relative length of a vowel against a consonant within a word.
pub const VOWEL_WEIGHT: f64 = 2.0;

/// A word with a span in fractional video frames.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TimedWord {
    pub word: String,
    pub start: f64,
    pub end: f64,
    pub line: usize,
}

fn pronounce(
    word: &str,
    path: &Path,
    line: usize,
    warnings: &mut Vec<String>,
) -> Result<Option<Vec<Phoneme>>> {
    let clean: String = word
        .trim_matches(|c: char| !c.is_alphanumeric() && c != '\'')
        .to_string();
    if let Some(ph) = cmudict::lookup(&clean)? {
        return Ok(Some(ph));
    }
    let letters: String = clean.chars().filter(|c| c.is_alphabetic()).collect();
    match parse_syllable_spelling(&letters) {
        Ok(ph) if !ph.is_empty() => {
            warnings.push(format!(
                "{}:{line}: word '{word}' is not in CMUdict: spelled letter by letter as {}",
                path.display(),
                ph.iter().map(|p| p.arpabet()).collect::<Vec<_>>().join(" ")
            ));
            Ok(Some(ph))
        }
        _ => {
            warnings.push(format!(
                "{}:{line}: word '{word}' is not in CMUdict and cannot be spelled: treated as silence",
                path.display()
            ));
            Ok(None)
        }
    }
}

/// Words to phones with times, word indices kept.
pub(crate) fn words_to_phones(
    words: &[TimedWord],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<PhoneSpan>> {
    let mut out = Vec::new();
    for (k, w) in words.iter().enumerate() {
        let silence = PhoneSpan {
            phone: None,
            start: w.start,
            end: w.end,
            word: Some(k),
        };
        if is_silence_label(&w.word) {
            out.push(silence);
            continue;
        }
        let Some(ph) = pronounce(&w.word, path, w.line, warnings)? else {
            out.push(silence);
            continue;
        };
        let weight = |p: &Phoneme| if p.is_vowel() { VOWEL_WEIGHT } else { 1.0 };
        let total: f64 = ph.iter().map(weight).sum();
        let mut t = w.start;
        for p in &ph {
            let d = (w.end - w.start) * weight(p) / total;
            out.push(PhoneSpan {
                phone: Some(*p),
                start: t,
                end: t + d,
                word: Some(k),
            });
            t += d;
        }
    }
    Ok(out)
}

/// Reads `start end word` lines with times scaled by `to_seconds`.
fn parse_three_columns(
    text: &str,
    path: &Path,
    fps: f64,
    units_per_second: f64,
    unit: &str,
) -> Result<Vec<TimedWord>> {
    let mut words: Vec<TimedWord> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let fields: Vec<&str> = content.split_whitespace().collect();
        let expected = format!("`start end word` with times in {unit}");
        if fields.len() < 3 {
            return Err(parse_error(path, line, format!("'{content}'"), expected));
        }
        let num = |s: &str, what: &str| -> Result<f64> {
            let v: f64 = s
                .parse()
                .map_err(|_| parse_error(path, line, format!("{what} '{s}'"), expected.clone()))?;
            seconds_to_frames(v / units_per_second, fps, path, line, what)
        };
        let start = num(fields[0], "start")?;
        let end = num(fields[1], "end")?;
        if end < start {
            return Err(parse_error(
                path,
                line,
                format!("end {} before start {}", fields[1], fields[0]),
                "end >= start",
            ));
        }
        if let Some(prev) = words.last() {
            if start < prev.end - 1e-6 {
                return Err(parse_error(
                    path,
                    line,
                    format!(
                        "start {} before the previous word's end (line {})",
                        fields[0], prev.line
                    ),
                    "words in time order, not overlapping",
                ));
            }
        }
        words.push(TimedWord {
            word: fields[2..].join(" "),
            start,
            end,
            line,
        });
    }
    if words.is_empty() {
        return Err(parse_error(path, 1, "no words", "`start end word` lines"));
    }
    Ok(words)
}

/// Parses a GRID `.align` file.
pub fn parse_grid_align(text: &str, path: &Path, fps: f64) -> Result<Timeline> {
    let words = parse_three_columns(
        text,
        path,
        fps,
        GRID_UNITS_PER_SECOND,
        "GRID units (1/1000 frame at 25 fps)",
    )?;
    let mut warnings = Vec::new();
    let phones = words_to_phones(&words, path, &mut warnings)?;
    Ok(timeline_from_phones(
        &phones,
        fps,
        path,
        Format::GridAlign,
        warnings,
    ))
}

/// Parses timed words (`start end word`, seconds).
pub fn parse_timed_words(text: &str, path: &Path, fps: f64) -> Result<Timeline> {
    let words = parse_three_columns(text, path, fps, 1.0, "seconds")?;
    let mut warnings = Vec::new();
    let phones = words_to_phones(&words, path, &mut warnings)?;
    Ok(timeline_from_phones(
        &phones,
        fps,
        path,
        Format::Words,
        warnings,
    ))
}

/// Parses a plain transcript and spreads it over `frames` video frames.
pub fn parse_transcript(text: &str, path: &Path, fps: f64, frames: u32) -> Result<Timeline> {
    let mut warnings = Vec::new();
    let mut prons: Vec<(String, usize, Vec<Phoneme>)> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let content = raw.split('#').next().unwrap_or("");
        for w in content.split_whitespace() {
            if let Some(ph) = pronounce(w, path, k + 1, &mut warnings)? {
                prons.push((w.to_string(), k + 1, ph));
            }
        }
    }
    let total: usize = prons.iter().map(|p| p.2.len()).sum();
    if total == 0 {
        return Err(parse_error(
            path,
            1,
            "no pronounceable words",
            "a transcript",
        ));
    }
    if frames == 0 {
        return Err(parse_error(
            path,
            1,
            "a video of 0 frames",
            "at least one frame",
        ));
    }
    warnings.push(format!(
        "{}: plain transcript without times: {} words spread evenly over {frames} frames",
        path.display(),
        prons.len()
    ));
    let per_phone = f64::from(frames) / total as f64;
    let mut t = 0.0;
    let mut words = Vec::new();
    for (w, line, ph) in prons {
        let d = per_phone * ph.len() as f64;
        words.push(TimedWord {
            word: w,
            start: t,
            end: t + d,
            line,
        });
        t += d;
    }
    let phones = words_to_phones(&words, path, &mut Vec::new())?;
    Ok(timeline_from_phones(
        &phones,
        fps,
        path,
        Format::Transcript,
        warnings,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_units_are_thousandths_of_a_frame_at_25fps() {
        let t = parse_grid_align(
            "0 12250 sil\n12250 19250 set\n19250 74500 sil\n",
            Path::new("g.align"),
            25.0,
        )
        .unwrap();
        assert_eq!(t.syllables.len(), 1);
        let s = &t.syllables[0];
        assert_eq!(s.label, "S EH T");
        // 12.25 -> 12, 19.25 -> 19
        assert_eq!((s.start_frame, s.end_frame), (12, 19));
        // at 50 fps the same seconds are twice the frames
        let t = parse_grid_align("12250 19250 set\n", Path::new("g.align"), 50.0).unwrap();
        assert_eq!(
            (t.syllables[0].start_frame, t.syllables[0].end_frame),
            (25, 39)
        );
    }

    #[test]
    fn timed_words_in_seconds_and_errors() {
        let p = Path::new("w.txt");
        let t = parse_timed_words("0.0 0.5 yellow\n", p, 30.0).unwrap();
        let labels: Vec<_> = t.syllables.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["Y EH", "L OW"]);
        assert!(parse_timed_words("0.5 0.2 a\n", p, 30.0).is_err());
        assert!(parse_timed_words("0.0 0.5 a\n0.4 0.6 b\n", p, 30.0).is_err());
        assert!(parse_timed_words("0 x a\n", p, 30.0).is_err());
        assert!(parse_timed_words("0 inf a\n", p, 30.0).is_err());
        assert!(parse_timed_words("", p, 30.0).is_err());
    }

    #[test]
    fn unknown_word_is_spelled_with_a_warning() {
        let t = parse_timed_words("0 1 zorbtek\n", Path::new("w"), 30.0).unwrap();
        assert!(t.warnings[0].contains("zorbtek"), "{:?}", t.warnings);
        assert!(!t.syllables.is_empty());
    }

    #[test]
    fn transcript_spreads_over_frames() {
        let t = parse_transcript("set white\n", Path::new("t"), 25.0, 60).unwrap();
        assert_eq!(t.syllables.len(), 2);
        assert_eq!(t.syllables[0].start_frame, 0);
        assert_eq!(t.syllables[1].end_frame, 60);
        assert!(parse_transcript("", Path::new("t"), 25.0, 60).is_err());
    }
}
