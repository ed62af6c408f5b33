//! Rhubarb Lip Sync output: TSV (`0.05\tD`), JSON (`mouthCues`) and MOHO
//! switch data (`.dat`).
//!
//! # Mouth shapes to phonemes
//!
//! Rhubarb gives mouth shapes, not phonemes: each shape covers several
//! phonemes and says less about the tongue. Each shape is mapped to one
//! stand-in phoneme chosen for its tongue state (Tables 1 and 2), and the
//! stand-ins are syllabified like phones:
//!
//! | shape | Rhubarb's meaning | stand-in | tongue | why |
//! |---|---|---|---|---|
//! | A | closed mouth: M, B, P | /p/ | hidden | bilabial |
//! | B | slightly open, clenched teeth: most consonants (K, S, T), EE | /t/ | visible | most English consonants by frequency are alveolar (t n s d l), which show the tongue tip |
//! | C | open: EH, AE | /e/ (EH) | visible | front open vowel (Table 1) |
//! | D | wide open: AA | /a/ (AA) | hidden | back vowel (Table 1) |
//! | E | slightly rounded: AO, ER | /ɔ/ (AO) | hidden | back vowel |
//! | F | puckered: UW, OW, W | /u/ (UW) | hidden | back vowel |
//! | G | upper teeth on lower lip: F, V | /f/ | hidden | labiodental |
//! | H | long L: tongue raised behind the upper teeth | /l/ | visible | alveolar, the tongue is in view |
//! | X | idle, mouth at rest | silence | hidden | |
//!
//! The `.dat` writer may use Preston Blair names instead (Rhubarb's
//! `--datUsePrestonBlair`): MBP = A, etc = B, E = C, AI = D, O = E, U = F,
//! FV = G, L = H, rest = X; both spellings are read.
//!
//! Each cue lasts until the next one (a JSON cue until its `end`); a last
//! TSV or `.dat` cue, which Rhubarb always makes X, lasts 0.1 s if it is
//! not X. TSV and JSON times are seconds;
//! `.dat` frames are 1-based at the `.dat` frame rate (Rhubarb's
//! `--datFrameRate`, default: the video's fps), converted to video frames.

use std::path::Path;

use super::{parse_error, seconds_to_frames, timeline_from_phones, Format, PhoneSpan, Timeline};
use crate::error::{Error, Result};
use crate::phonetics::Phoneme;

/// The stand-in phoneme of a Rhubarb mouth shape letter `A`-`H`, `X`
/// (`None` for X, silence), or `Err(())` for anything else.
#[allow(clippy::result_unit_err)]
pub fn shape_phoneme(shape: &str) -> Result<Option<Phoneme>, ()> {
    use Phoneme::*;
    Ok(match shape.trim() {
        "A" => Some(P),
        "B" => Some(T),
        "C" => Some(EH),
        "D" => Some(AA),
        "E" => Some(AO),
        "F" => Some(UW),
        "G" => Some(F),
        "H" => Some(L),
        "X" => None,
        _ => return Err(()),
    })
}

/// The stand-in phoneme of a Preston Blair mouth name (any case), the
/// same mouths as Rhubarb's letters: `MBP` = A, `etc` = B, `E` = C,
/// `AI` = D, `O` = E, `U` = F, `WQ` (Papagayo only) /w/, `FV` = G, `L` = H,
/// `rest` = X.
#[allow(clippy::result_unit_err)]
pub fn preston_blair_phoneme(name: &str) -> Result<Option<Phoneme>, ()> {
    let letter = match name.trim().to_ascii_lowercase().as_str() {
        "mbp" => "A",
        "etc" => "B",
        "e" => "C",
        "ai" => "D",
        "o" => "E",
        "u" => "F",
        "wq" => return Ok(Some(Phoneme::W)),
        "fv" => "G",
        "l" => "H",
        "rest" => "X",
        _ => return Err(()),
    };
    shape_phoneme(letter)
}

/// Whether a name can only be Preston Blair (not one of Rhubarb's letters).
fn only_preston_blair(name: &str) -> bool {
    shape_phoneme(name).is_err() && preston_blair_phoneme(name).is_ok()
}

const SHAPES_EXPECTED: &str =
    "a Rhubarb mouth shape A-H or X (or MBP, etc, E, AI, O, U, FV, L, rest)";

/// Cues (start in video frames, shape, line) to phone spans.
fn cues_to_timeline(
    cues: &[(f64, Option<Phoneme>, usize)],
    end: Option<f64>,
    path: &Path,
    fps: f64,
    format: Format,
) -> Result<Timeline> {
    for w in cues.windows(2) {
        if w[1].0 < w[0].0 {
            return Err(parse_error(
                path,
                w[1].2,
                format!(
                    "a cue at {:.3} s after one at {:.3} s",
                    w[1].0 / fps,
                    w[0].0 / fps
                ),
                "cues in time order",
            ));
        }
    }
    let mut phones = Vec::new();
    for (k, (start, phone, _)) in cues.iter().enumerate() {
        let stop = cues
            .get(k + 1)
            .map(|c| c.0)
            .or(end)
            .unwrap_or(start + fps * 0.1)
            .max(*start);
        phones.push(PhoneSpan {
            phone: *phone,
            start: *start,
            end: stop,
            word: None,
        });
    }
    Ok(timeline_from_phones(&phones, fps, path, format, Vec::new()))
}

/// Parses Rhubarb TSV: `seconds<TAB>shape` per line.
pub fn parse_tsv(text: &str, path: &Path, fps: f64) -> Result<Timeline> {
    let mut cues = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let content = raw.trim();
        if content.is_empty() {
            continue;
        }
        let mut f = content.split_whitespace();
        let (Some(t), Some(shape), None) = (f.next(), f.next(), f.next()) else {
            return Err(parse_error(
                path,
                line,
                format!("'{content}'"),
                "`seconds<TAB>shape`",
            ));
        };
        let secs: f64 = t
            .parse()
            .map_err(|_| parse_error(path, line, format!("time '{t}'"), "a time in seconds"))?;
        let start = seconds_to_frames(secs, fps, path, line, "cue time")?;
        let phone = shape_phoneme(shape)
            .map_err(|()| parse_error(path, line, format!("shape '{shape}'"), SHAPES_EXPECTED))?;
        cues.push((start, phone, line));
    }
    if cues.is_empty() {
        return Err(parse_error(path, 1, "no cues", "`seconds<TAB>shape` lines"));
    }
    cues_to_timeline(&cues, None, path, fps, Format::RhubarbTsv)
}

#[derive(serde::Deserialize)]
struct JsonDoc {
    #[serde(rename = "mouthCues")]
    mouth_cues: Vec<JsonCue>,
}

#[derive(serde::Deserialize)]
struct JsonCue {
    start: f64,
    end: f64,
    value: String,
}

/// Line of the `k`-th cue object (0-based) after `"mouthCues"`, for messages.
fn cue_line(text: &str, k: usize) -> usize {
    let base = text.find("\"mouthCues\"").unwrap_or(0);
    let mut at = base;
    for _ in 0..=k {
        match text[at..].find('{') {
            Some(p) => at += p + 1,
            None => break,
        }
    }
    1 + text[..at.min(text.len())].matches('\n').count()
}

/// Parses Rhubarb JSON (`{"metadata": ..., "mouthCues": [{"start", "end", "value"}]}`).
pub fn parse_json(text: &str, path: &Path, fps: f64) -> Result<Timeline> {
    let doc: JsonDoc = serde_json::from_str(text).map_err(|e| Error::TimingParse {
        path: path.to_path_buf(),
        line: e.line().max(1),
        what: e.to_string(),
        expected: "Rhubarb JSON with \"mouthCues\": [{\"start\", \"end\", \"value\"}]".into(),
    })?;
    if doc.mouth_cues.is_empty() {
        return Err(parse_error(path, 1, "no mouth cues", "at least one cue"));
    }
    let mut cues = Vec::new();
    let mut last_end = None;
    for (k, c) in doc.mouth_cues.iter().enumerate() {
        let line = cue_line(text, k);
        let start = seconds_to_frames(c.start, fps, path, line, "cue start")?;
        let end = seconds_to_frames(c.end, fps, path, line, "cue end")?;
        if end < start {
            return Err(parse_error(
                path,
                line,
                format!("cue {}..{}", c.start, c.end),
                "end >= start",
            ));
        }
        let phone = shape_phoneme(&c.value).map_err(|()| {
            parse_error(path, line, format!("shape '{}'", c.value), SHAPES_EXPECTED)
        })?;
        cues.push((start, phone, line));
        last_end = Some(end);
    }
    cues_to_timeline(&cues, last_end, path, fps, Format::RhubarbJson)
}

/// Parses MOHO switch data: `MohoSwitch1`, then `frame shape` lines with
/// 1-based frames at `dat_fps`.
pub fn parse_dat(text: &str, path: &Path, fps: f64, dat_fps: f64) -> Result<Timeline> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, l)) if l.trim() == "MohoSwitch1" => {}
        Some((k, l)) => {
            return Err(parse_error(
                path,
                k + 1,
                format!("'{}'", l.trim()),
                "the header `MohoSwitch1`",
            ))
        }
        None => {
            return Err(parse_error(
                path,
                1,
                "an empty file",
                "the header `MohoSwitch1`",
            ))
        }
    }
    let lines: Vec<(usize, &str)> = lines.collect();
    // `E` is Rhubarb's rounded mouth but Preston Blair's open /e/ mouth:
    // a file with any name only Preston Blair has uses Preston Blair names.
    let preston = lines
        .iter()
        .any(|(_, l)| l.split_whitespace().nth(1).is_some_and(only_preston_blair));
    let mut cues = Vec::new();
    for (k, raw) in lines {
        let line = k + 1;
        let content = raw.trim();
        let mut f = content.split_whitespace();
        let (Some(n), Some(shape), None) = (f.next(), f.next(), f.next()) else {
            return Err(parse_error(
                path,
                line,
                format!("'{content}'"),
                "`frame shape`",
            ));
        };
        let frame: u32 = n.parse().ok().filter(|&n| n >= 1).ok_or_else(|| {
            parse_error(path, line, format!("frame '{n}'"), "a frame number >= 1")
        })?;
        let secs = f64::from(frame - 1) / dat_fps;
        let start = seconds_to_frames(secs, fps, path, line, "cue time")?;
        let phone = if preston {
            preston_blair_phoneme(shape)
        } else {
            shape_phoneme(shape)
        }
        .map_err(|()| parse_error(path, line, format!("shape '{shape}'"), SHAPES_EXPECTED))?;
        cues.push((start, phone, line));
    }
    if cues.is_empty() {
        return Err(parse_error(
            path,
            1,
            "no cues after the header",
            "`frame shape` lines",
        ));
    }
    cues_to_timeline(&cues, None, path, fps, Format::MohoDat)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_is_total_and_documented() {
        use Phoneme::*;
        let want = [
            ("A", Some(P)),
            ("B", Some(T)),
            ("C", Some(EH)),
            ("D", Some(AA)),
            ("E", Some(AO)),
            ("F", Some(UW)),
            ("G", Some(F)),
            ("H", Some(L)),
            ("X", None),
        ];
        for (s, p) in want {
            assert_eq!(shape_phoneme(s), Ok(p), "{s}");
        }
        for (s, p) in [
            ("MBP", Some(P)),
            ("etc", Some(T)),
            ("E", Some(EH)),
            ("AI", Some(AA)),
            ("O", Some(AO)),
            ("rest", None),
        ] {
            assert_eq!(preston_blair_phoneme(s), Ok(p), "{s}");
        }
        assert_eq!(shape_phoneme("Z"), Err(()));
        // In a .dat with Preston Blair names, E is the open /e/ mouth.
        let d = parse_dat(
            "MohoSwitch1\n1 rest\n4 etc\n7 E\n13 rest\n",
            Path::new("r.dat"),
            30.0,
            30.0,
        )
        .unwrap();
        assert_eq!(d.syllables[0].label, "T EH");
        // H shows the tongue, A does not.
        assert!(
            shape_phoneme("H").unwrap().unwrap().visibility()
                == crate::phonetics::Visibility::Visible
        );
    }

    #[test]
    fn tsv_cues_become_syllables() {
        // X A C B D X: P EH | T AA -> "P EH", "T AA" by onset maximisation
        let t = parse_tsv(
            "0.00\tX\n0.10\tA\n0.20\tC\n0.30\tB\n0.40\tD\n0.60\tX\n",
            Path::new("r.tsv"),
            30.0,
        )
        .unwrap();
        let got: Vec<_> = t
            .syllables
            .iter()
            .map(|s| (s.label.as_str(), s.start_frame, s.end_frame))
            .collect();
        assert_eq!(got, [("P EH", 3, 9), ("T AA", 9, 18)]);
        assert!(parse_tsv("0.1\tQ\n", Path::new("r"), 30.0).is_err());
        assert!(parse_tsv("0.5\tA\n0.1\tB\n", Path::new("r"), 30.0).is_err());
    }

    #[test]
    fn json_and_dat_agree_with_tsv() {
        let json = r#"{"metadata": {"duration": 0.6}, "mouthCues": [
            {"start": 0.00, "end": 0.10, "value": "X"},
            {"start": 0.10, "end": 0.20, "value": "A"},
            {"start": 0.20, "end": 0.30, "value": "C"},
            {"start": 0.30, "end": 0.40, "value": "B"},
            {"start": 0.40, "end": 0.60, "value": "D"}
        ]}"#;
        let j = parse_json(json, Path::new("r.json"), 30.0).unwrap();
        let dat = "MohoSwitch1\n1 X\n4 A\n7 C\n10 B\n13 D\n19 X\n";
        let d = parse_dat(dat, Path::new("r.dat"), 30.0, 30.0).unwrap();
        assert_eq!(j.syllables, d.syllables);
        let e = parse_json(&json.replace("\"A\"", "\"Q\""), Path::new("r.json"), 30.0).unwrap_err();
        assert!(e.to_string().contains("r.json:3"), "{e}");
        assert!(parse_dat("Moho\n1 X\n", Path::new("r"), 30.0, 24.0).is_err());
        assert!(parse_dat("MohoSwitch1\n0 X\n", Path::new("r"), 30.0, 24.0).is_err());
    }
}
