//! Writing a [`SpeechTiming`]: Praat TextGrid (long text form, tiers
//! `words` and `phones`, CMU phone symbols, `""` for silence; what the
//! Montreal Forced Aligner writes and [`crate::timing::textgrid`] reads) or
//! JSON, chosen by the file extension, always through
//! [`crate::output::write_atomic`].

use std::fmt::Write as _;
use std::path::Path;

use super::{SpeechTiming, FRAMES_PER_SECOND};
use crate::error::{Error, Result};

fn secs(f: u32) -> f64 {
    f64::from(f) / FRAMES_PER_SECOND
}

fn quote(s: &str) -> String {
    s.replace('"', "\"\"")
}

fn tier(out: &mut String, index: usize, name: &str, xmax: f64, items: &[(u32, u32, String)]) {
    let _ = writeln!(out, "    item [{index}]:");
    let _ = writeln!(out, "        class = \"IntervalTier\"");
    let _ = writeln!(out, "        name = \"{name}\"");
    let _ = writeln!(out, "        xmin = 0");
    let _ = writeln!(out, "        xmax = {xmax}");
    let _ = writeln!(out, "        intervals: size = {}", items.len());
    for (k, (s, e, text)) in items.iter().enumerate() {
        let _ = writeln!(out, "        intervals [{}]:", k + 1);
        let _ = writeln!(out, "            xmin = {}", secs(*s));
        let _ = writeln!(out, "            xmax = {}", secs(*e));
        let _ = writeln!(out, "            text = \"{}\"", quote(text));
    }
}

/// Intervals covering `0..end`, gaps filled with `""`.
fn covering(spans: impl Iterator<Item = (u32, u32, String)>, end: u32) -> Vec<(u32, u32, String)> {
    let mut out = Vec::new();
    let mut t = 0;
    for (s, e, text) in spans {
        let s = s.max(t);
        if e <= s {
            continue;
        }
        if s > t {
            out.push((t, s, String::new()));
        }
        match out.last_mut() {
            Some(last) if last.2.is_empty() && text.is_empty() => last.1 = e,
            _ => out.push((s, e, text)),
        }
        t = e;
    }
    if t < end || out.is_empty() {
        out.push((t, end.max(t + 1), String::new()));
    }
    out
}

/// The TextGrid text.
#[must_use]
pub fn textgrid(timing: &SpeechTiming) -> String {
    let end = timing.frames.max(timing.phones.last().map_or(0, |p| p.end));
    let words = covering(
        timing
            .words
            .iter()
            .map(|w| (w.start, w.end, w.word.clone())),
        end,
    );
    let phones = covering(
        timing.phones.iter().map(|p| {
            (
                p.start,
                p.end,
                p.phone.map(|p| p.arpabet().to_string()).unwrap_or_default(),
            )
        }),
        end,
    );
    let xmax = secs(
        words
            .last()
            .map_or(end, |w| w.1)
            .max(phones.last().map_or(end, |p| p.1)),
    );
    let mut out = String::new();
    out.push_str("File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n");
    let _ = writeln!(
        out,
        "xmin = 0\nxmax = {xmax}\ntiers? <exists>\nsize = 2\nitem []:"
    );
    tier(&mut out, 1, "words", xmax, &words);
    tier(&mut out, 2, "phones", xmax, &phones);
    out
}

#[derive(serde::Serialize)]
struct JsonSpan<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    word: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    phone: Option<&'a str>,
    start: f64,
    end: f64,
}

/// The JSON text: `{"mode", "seconds", "words": [{word, start, end}],
/// "phones": [{phone, start, end}], "warnings"}`, times in seconds,
/// silence as the phone `""`.
pub fn json(timing: &SpeechTiming) -> Result<String> {
    let words: Vec<JsonSpan> = timing
        .words
        .iter()
        .map(|w| JsonSpan {
            word: Some(&w.word),
            phone: None,
            start: secs(w.start),
            end: secs(w.end),
        })
        .collect();
    let phones: Vec<JsonSpan> = timing
        .phones
        .iter()
        .map(|p| JsonSpan {
            word: None,
            phone: Some(p.phone.map_or("", |p| p.arpabet())),
            start: secs(p.start),
            end: secs(p.end),
        })
        .collect();
    let v = serde_json::json!({
        "mode": timing.mode,
        "seconds": timing.seconds(),
        "words": words,
        "phones": phones,
        "warnings": timing.warnings,
    });
    serde_json::to_string_pretty(&v).map_err(|source| Error::Json {
        path: "speech timing".into(),
        source,
    })
}

/// Writes `timing` to `path`: JSON for `.json`, else a TextGrid.
pub fn write(timing: &SpeechTiming, path: &Path) -> Result<()> {
    let is_json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let text = if is_json {
        json(timing)?
    } else {
        textgrid(timing)
    };
    crate::output::write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::super::{Mode, PhoneInterval, WordInterval};
    use super::*;
    use crate::phonetics::Phoneme::*;
    use crate::timing::{parse_text, Format, LoadOptions};

    fn sample() -> SpeechTiming {
        let ph = |phone, start, end, word| PhoneInterval {
            phone,
            start,
            end,
            word,
        };
        SpeechTiming {
            frames: 100,
            phones: vec![
                ph(None, 0, 20, None),
                ph(Some(T), 20, 30, Some(0)),
                ph(Some(EY), 30, 50, Some(0)),
                ph(Some(K), 50, 60, Some(0)),
                ph(None, 60, 100, None),
            ],
            words: vec![WordInterval {
                word: "take".into(),
                start: 20,
                end: 60,
            }],
            mode: Mode::Aligned,
            warnings: vec![],
        }
    }

    #[test]
    fn textgrid_reads_back_as_the_same_syllables() {
        let t = sample();
        let text = textgrid(&t);
        let back = parse_text(
            &text,
            Path::new("x.TextGrid"),
            Format::Auto,
            &LoadOptions::new(100.0),
        )
        .unwrap();
        assert_eq!(back.syllables.len(), 1);
        assert_eq!(back.syllables[0].label, "T EY K");
        assert_eq!(
            (back.syllables[0].start_frame, back.syllables[0].end_frame),
            (20, 60)
        );
        let direct = t.timeline(100.0, Path::new("x.wav"));
        assert_eq!(direct.syllables[0].syllable, back.syllables[0].syllable);
    }

    #[test]
    fn json_has_words_and_phones() {
        let v: serde_json::Value = serde_json::from_str(&json(&sample()).unwrap()).unwrap();
        assert_eq!(v["words"][0]["word"], "take");
        assert_eq!(v["phones"][1]["phone"], "T");
        assert_eq!(v["phones"][0]["phone"], "");
    }
}
