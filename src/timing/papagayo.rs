//! Papagayo `.pgo` files (Papagayo and Papagayo-NG, "lipsync version 1").
//!
//! Layout: `lipsync version 1`, the sound path, the fps, the length in
//! frames, the number of voices; per voice its name, text and number of
//! phrases; per phrase its text, start and end frame and number of words;
//! per word a line `word start end n_phonemes` followed by `frame phoneme`
//! lines. Frames are 0-based at the file's own fps and are converted to
//! video frames.
//!
//! Phonemes are read as ARPAbet when they are (Papagayo's CMU set) and
//! otherwise as Preston Blair mouth names, mapped like Rhubarb's shapes
//! (which use the same mouths; see [`super::rhubarb`]): `MBP` /p/, `etc`
//! /t/, `E` /e/, `AI` /a/, `O` /ɔ/, `U` /u/, `WQ` /w/, `FV` /f/, `L` /l/,
//! `rest` silence. A phoneme lasts until the next one; the word's last
//! until the word's end frame (inclusive, so one frame past it). Only the
//! first voice is read (one face on screen); more voices give a warning.

use std::path::Path;

use super::{
    parse_error, rhubarb::preston_blair_phoneme, timeline_from_phones, Format, PhoneSpan, Timeline,
};
use crate::error::Result;
use crate::phonetics::{is_silence_label, Phoneme};

/// Largest count (voices, phrases, words, phonemes) accepted: more than
/// any file of a few hours holds, small enough to refuse garbage early.
pub const MAX_COUNT: usize = 1_000_000;

struct Lines<'a> {
    lines: Vec<(usize, &'a str)>,
    at: usize,
    path: &'a Path,
}

impl<'a> Lines<'a> {
    fn next(&mut self, expected: &str) -> Result<(usize, &'a str)> {
        let l = self.lines.get(self.at).copied().ok_or_else(|| {
            let last = self.lines.last().map_or(1, |l| l.0);
            parse_error(self.path, last, "end of file", expected.to_string())
        })?;
        self.at += 1;
        Ok(l)
    }

    fn number(&mut self, expected: &str) -> Result<(usize, f64)> {
        let (line, s) = self.next(expected)?;
        let v: f64 = s
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0 && *v <= 1e9)
            .ok_or_else(|| {
                parse_error(
                    self.path,
                    line,
                    format!("'{}'", s.trim()),
                    expected.to_string(),
                )
            })?;
        Ok((line, v))
    }

    fn count(&mut self, expected: &str) -> Result<usize> {
        let (line, v) = self.number(expected)?;
        if v.fract() != 0.0 || v as usize > MAX_COUNT {
            return Err(parse_error(
                self.path,
                line,
                format!("{v}"),
                expected.to_string(),
            ));
        }
        Ok(v as usize)
    }
}

fn papagayo_phoneme(label: &str) -> Result<Option<Phoneme>, ()> {
    // Preston Blair first: its `E`, `O`, `U`, `L` must not be read otherwise.
    if let Ok(p) = preston_blair_phoneme(label) {
        return Ok(p);
    }
    if let Some(p) = Phoneme::from_arpabet(label) {
        return Ok(Some(p));
    }
    if is_silence_label(label) {
        return Ok(None);
    }
    Err(())
}

/// Parses a `.pgo` file; see the module docs.
pub fn parse(text: &str, path: &Path, fps: f64) -> Result<Timeline> {
    let mut lines = Lines {
        lines: text
            .lines()
            .enumerate()
            .map(|(k, l)| (k + 1, l))
            .filter(|(_, l)| !l.trim().is_empty())
            .collect(),
        at: 0,
        path,
    };
    let (l, header) = lines.next("`lipsync version 1`")?;
    if !header.trim().eq_ignore_ascii_case("lipsync version 1") {
        return Err(parse_error(
            path,
            l,
            format!("'{}'", header.trim()),
            "`lipsync version 1`",
        ));
    }
    lines.next("the sound file path")?;
    let (l, pgo_fps) = lines.number("the frame rate")?;
    if pgo_fps <= 0.0 || pgo_fps > 1000.0 {
        return Err(parse_error(
            path,
            l,
            format!("fps {pgo_fps}"),
            "a frame rate > 0 and <= 1000",
        ));
    }
    lines.number("the length in frames")?;
    let voices = lines.count("the number of voices")?;
    let mut warnings = Vec::new();
    if voices > 1 {
        warnings.push(format!(
            "{}: {voices} voices: only the first is read",
            path.display()
        ));
    }
    let scale = fps / pgo_fps;
    let mut phones = Vec::new();
    let mut word_index = 0;
    let mut last_start = 0.0f64;
    if voices > 0 {
        lines.next("the voice name")?;
        lines.next("the voice text")?;
        let phrases = lines.count("the number of phrases")?;
        for _ in 0..phrases {
            lines.next("the phrase text")?;
            lines.number("the phrase start frame")?;
            lines.number("the phrase end frame")?;
            let words = lines.count("the number of words")?;
            for _ in 0..words {
                let (wl, wline) = lines.next("`word start end phonemes`")?;
                let f: Vec<&str> = wline.split_whitespace().collect();
                let bad = || {
                    parse_error(
                        path,
                        wl,
                        format!("'{}'", wline.trim()),
                        "`word start end phonemes`",
                    )
                };
                if f.len() < 4 {
                    return Err(bad());
                }
                let n = f.len();
                let num = |s: &str| {
                    s.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite() && *v >= 0.0 && *v <= 1e9)
                };
                let (Some(w_start), Some(w_end), Some(n_ph)) =
                    (num(f[n - 3]), num(f[n - 2]), num(f[n - 1]))
                else {
                    return Err(bad());
                };
                if n_ph.fract() != 0.0 || n_ph as usize > MAX_COUNT || w_end < w_start {
                    return Err(bad());
                }
                if w_start < last_start {
                    return Err(parse_error(
                        path,
                        wl,
                        format!("word starting at frame {w_start} after frame {last_start}"),
                        "words in time order",
                    ));
                }
                let mut ph: Vec<(f64, Option<Phoneme>, usize)> = Vec::new();
                for _ in 0..n_ph as usize {
                    let (pl, pline) = lines.next("`frame phoneme`")?;
                    let mut pf = pline.split_whitespace();
                    let (Some(frame), Some(name)) = (pf.next(), pf.next()) else {
                        return Err(parse_error(
                            path,
                            pl,
                            format!("'{}'", pline.trim()),
                            "`frame phoneme`",
                        ));
                    };
                    let frame = num(frame).ok_or_else(|| {
                        parse_error(path, pl, format!("frame '{frame}'"), "a frame number")
                    })?;
                    if let Some(prev) = ph.last() {
                        if frame < prev.0 {
                            return Err(parse_error(
                                path,
                                pl,
                                format!("phoneme at frame {frame} after frame {}", prev.0),
                                "phonemes in time order",
                            ));
                        }
                    }
                    let p = match papagayo_phoneme(name) {
                        Ok(p) => p,
                        Err(()) => {
                            warnings.push(format!(
                                "{}:{pl}: unknown phoneme '{name}' (expected ARPAbet or a Preston Blair mouth): treated as rest",
                                path.display()
                            ));
                            None
                        }
                    };
                    ph.push((frame, p, pl));
                }
                for (k, (frame, p, _)) in ph.iter().enumerate() {
                    let stop = ph.get(k + 1).map_or(w_end + 1.0, |q| q.0).max(*frame);
                    phones.push(PhoneSpan {
                        phone: *p,
                        start: frame * scale,
                        end: stop * scale,
                        word: Some(word_index),
                    });
                    last_start = *frame;
                }
                last_start = last_start.max(w_start);
                word_index += 1;
            }
        }
    }
    if phones.iter().all(|p| p.phone.is_none()) {
        return Err(parse_error(
            path,
            lines.lines.last().map_or(1, |l| l.0),
            "no phonemes",
            "at least one word with phonemes",
        ));
    }
    Ok(timeline_from_phones(
        &phones,
        fps,
        path,
        Format::Papagayo,
        warnings,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PGO: &str = "lipsync version 1\nhello.wav\n24\n40\n1\n\tVoice 1\n\tyellow\n\t1\n\t\tyellow\n\t\t2\n\t\t14\n\t\t1\n\t\t\tyellow 2 14 3\n\t\t\t\t2 etc\n\t\t\t\t6 E\n\t\t\t\t10 L\n";

    #[test]
    fn preston_blair_word_at_papagayo_fps() {
        let t = parse(PGO, Path::new("y.pgo"), 24.0).unwrap();
        let got: Vec<_> = t
            .syllables
            .iter()
            .map(|s| (s.label.as_str(), s.start_frame, s.end_frame))
            .collect();
        // etc E L = T EH L, one word -> one syllable, frames 2..15
        assert_eq!(got, [("T EH L", 2, 15)]);
        // At 48 fps video the frames double.
        let t = parse(PGO, Path::new("y.pgo"), 48.0).unwrap();
        assert_eq!(
            (t.syllables[0].start_frame, t.syllables[0].end_frame),
            (4, 30)
        );
    }

    #[test]
    fn broken_files_name_the_line() {
        let p = Path::new("y.pgo");
        let e = parse(&PGO.replace("10 L", "10"), p, 24.0).unwrap_err();
        assert!(e.to_string().contains("y.pgo:16"), "{e}");
        assert!(parse(&PGO.replace("6 E", "1 E"), p, 24.0).is_err());
        assert!(parse(&PGO.replace("yellow 2 14 3", "yellow 2 14 9"), p, 24.0).is_err());
        assert!(parse("lipsync version 2\n", p, 24.0).is_err());
        let t = parse(&PGO.replace("6 E", "6 QQ"), p, 24.0).unwrap();
        assert_eq!(t.warnings.len(), 1);
    }
}
