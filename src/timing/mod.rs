//! Timing inputs: every format animators and aligners write, normalised
//! into one [`Timeline`] of syllables with video-frame spans.
//!
//! # Design
//!
//! Later stages never see a file format: [`load`] reads a file in any
//! supported [`Format`] (or detects it, [`Format::Auto`]) and returns a
//! [`Timeline`], whose syllables carry their phonemes and a half-open span
//! of video frames `start_frame..end_frame` (0-based: frame 0 is the
//! video's first frame). Time-based inputs (seconds, GRID units, Papagayo
//! frames at their own rate) are converted with the video's `fps`, by
//! rounding to the nearest frame. Phone-level inputs are syllabified by
//! onset maximisation ([`crate::phonetics::syllabify`]) within words where
//! the format knows them, otherwise within each stretch between silences.
//! Word-level inputs go through the CMU pronouncing dictionary
//! ([`cmudict`]).
//!
//! | format | module | units | notes |
//! |---|---|---|---|
//! | the paper's sentence text `te:36` | [`sentence`] | syllables at frames | start frames; a syllable lasts until the next entry |
//! | Praat TextGrid (long, short; UTF-8 or UTF-16) | [`textgrid`] | phones / words in seconds | MFA's `phones` and `words` tiers |
//! | Rhubarb TSV, JSON, MOHO `.dat` | [`rhubarb`] | mouth shapes | shapes mapped to stand-in phonemes, see there |
//! | Papagayo `.pgo` | [`papagayo`] | phonemes at frames of its own fps | Preston Blair or CMU phoneme set |
//! | per-frame phoneme ids + id table (StyleTalk) | [`phoneme_ids`] | one id per video frame | table from options, a sibling `phindex.json`, or built in |
//! | GRID `.align`, timed words, plain transcript | [`words`] | words | CMUdict, onset maximisation |
//! | the audio itself | [`speech`] | phones in 10 ms frames | PocketSphinx's acoustic model, the crate's own search |
//!
//! Every parser works on text (`parse(text, path, ..)`) so it can be
//! fuzzed without files, and returns [`Error::TimingParse`] naming the file,
//! the line and what was expected; nothing panics on bad input. Soft
//! problems (an unknown phone label treated as silence, a word missing
//! from the dictionary) become [`Timeline::warnings`] naming the fallback.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::phonetics::{syllabify_lengths, Phoneme, Syllable};

pub mod cmudict;
pub mod papagayo;
pub mod phoneme_ids;
pub mod rhubarb;
pub mod sentence;
pub mod speech;
pub mod textgrid;
pub mod words;

/// Times larger than this many seconds are refused (about 11.5 days):
/// they overflow frame counts and no clip is that long.
pub const MAX_SECONDS: f64 = 1.0e6;

/// One syllable of the timeline.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TimedSyllable {
    /// The syllable as the input wrote it (`te`), or its phonemes in
    /// ARPAbet (`T EH`) when the input gave phones or words.
    pub label: String,
    /// Its phonemes, split into onset, nucleus and coda.
    pub syllable: Syllable,
    /// First video frame (0-based).
    pub start_frame: u32,
    /// One past the last video frame (`end_frame >= start_frame`).
    pub end_frame: u32,
}

impl TimedSyllable {
    /// Number of frames.
    #[must_use]
    pub fn frames(&self) -> u32 {
        self.end_frame - self.start_frame
    }
}

/// A timing input normalised: syllables with video-frame spans, in order,
/// not overlapping; gaps between them are silence.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// Frames per second of the video the frames refer to.
    pub fps: f64,
    /// The syllables in time order.
    pub syllables: Vec<TimedSyllable>,
    /// Soft problems met while reading, each naming the fallback used.
    pub warnings: Vec<String>,
    /// The file it was read from.
    pub source: PathBuf,
    /// The format it was read as (never [`Format::Auto`]).
    pub format: Format,
}

impl Timeline {
    /// One past the last syllable's last frame (0 without syllables).
    #[must_use]
    pub fn end_frame(&self) -> u32 {
        self.syllables
            .iter()
            .map(|s| s.end_frame)
            .max()
            .unwrap_or(0)
    }
}

/// Timing file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// Detect from the content and the extension ([`detect`]).
    Auto,
    /// The paper's sentence text: `syllable:frame` entries.
    Sentence,
    /// Praat TextGrid, long or short text form.
    TextGrid,
    /// Rhubarb Lip Sync TSV (`0.05\tD`).
    RhubarbTsv,
    /// Rhubarb Lip Sync JSON (`mouthCues`).
    RhubarbJson,
    /// MOHO switch data (`MohoSwitch1`), as Rhubarb writes it.
    MohoDat,
    /// Papagayo `.pgo`.
    Papagayo,
    /// A JSON list of per-frame phoneme ids (StyleTalk) with an id table.
    PhonemeIds,
    /// GRID corpus `.align`: `start end word`, units of 1/1000 frame at 25 fps.
    GridAlign,
    /// Timed words: `start end word` per line, in seconds.
    Words,
    /// A plain transcript without times, spread evenly over the clip.
    Transcript,
    /// Found in the audio by the speech engine ([`speech`]); never read
    /// from a text file.
    Speech,
}

impl Format {
    /// Every format with its command-line name.
    pub const NAMES: &'static [(&'static str, Format)] = &[
        ("auto", Format::Auto),
        ("sentence", Format::Sentence),
        ("textgrid", Format::TextGrid),
        ("rhubarb-tsv", Format::RhubarbTsv),
        ("rhubarb-json", Format::RhubarbJson),
        ("moho-dat", Format::MohoDat),
        ("papagayo", Format::Papagayo),
        ("phoneme-ids", Format::PhonemeIds),
        ("grid-align", Format::GridAlign),
        ("words", Format::Words),
        ("transcript", Format::Transcript),
        ("speech", Format::Speech),
    ];

    /// The command-line name (`rhubarb-tsv`).
    #[must_use]
    pub fn name(self) -> &'static str {
        Format::NAMES
            .iter()
            .find(|(_, f)| *f == self)
            .map_or("auto", |(n, _)| n)
    }

    /// Parses a command-line name.
    pub fn from_name(name: &str) -> Result<Format> {
        Format::NAMES
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, f)| *f)
            .ok_or_else(|| Error::Invalid {
                what: "timing format",
                value: name.to_string(),
                expected: Format::NAMES
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

/// Options beyond the video's fps.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadOptions {
    /// Frames per second of the video. Required.
    pub fps: f64,
    /// The id table of a [`Format::PhonemeIds`] list (a JSON object
    /// `{"AA": 0, ...}`). Default: `None`, meaning a `phindex.json` or
    /// `*phindex*.json` beside the list, else StyleTalk's table built in.
    pub id_table: Option<PathBuf>,
    /// Frame rate of a MOHO `.dat` file (Rhubarb's `--datFrameRate`).
    /// Default: `None`, meaning the video's fps.
    pub dat_fps: Option<f64>,
    /// Number of video frames, needed only by [`Format::Transcript`].
    /// Default: `None`.
    pub frames: Option<u32>,
}

impl LoadOptions {
    /// Options with the given fps and every other field at its default.
    #[must_use]
    pub fn new(fps: f64) -> Self {
        LoadOptions {
            fps,
            id_table: None,
            dat_fps: None,
            frames: None,
        }
    }
}

/// Reads a timing file as a [`Timeline`] for a video at `fps`.
///
/// This is the one entry point later stages use. See [`load_with`] for
/// the format-specific options.
pub fn load(path: impl AsRef<Path>, format: Format, fps: f64) -> Result<Timeline> {
    load_with(path, format, &LoadOptions::new(fps))
}

/// [`load`] with [`LoadOptions`].
pub fn load_with(path: impl AsRef<Path>, format: Format, opts: &LoadOptions) -> Result<Timeline> {
    let path = path.as_ref();
    check_fps("fps", opts.fps)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io("reading", path, e))?;
    let text = decode_text(&bytes, path)?;
    parse_text(&text, path, format, opts)
}

/// Parses timing `text` as if read from `path` (used in messages, and to
/// find a phoneme-id table beside it). [`load_with`] is this after
/// reading and decoding the file.
pub fn parse_text(text: &str, path: &Path, format: Format, opts: &LoadOptions) -> Result<Timeline> {
    check_fps("fps", opts.fps)?;
    let format = match format {
        Format::Auto => detect(path, text)?,
        f => f,
    };
    match format {
        Format::Auto => unreachable_auto(path),
        Format::Speech => Err(Error::Timing {
            path: path.to_path_buf(),
            what: "speech timing is found in audio, not read from text: use `--timing auto` \
                   or `innermouth timing`"
                .into(),
        }),
        Format::Sentence => sentence::parse(text, path, opts.fps),
        Format::TextGrid => textgrid::parse(text, path, opts.fps),
        Format::RhubarbTsv => rhubarb::parse_tsv(text, path, opts.fps),
        Format::RhubarbJson => rhubarb::parse_json(text, path, opts.fps),
        Format::MohoDat => {
            let dat_fps = opts.dat_fps.unwrap_or(opts.fps);
            check_fps("dat fps", dat_fps)?;
            rhubarb::parse_dat(text, path, opts.fps, dat_fps)
        }
        Format::Papagayo => papagayo::parse(text, path, opts.fps),
        Format::PhonemeIds => {
            let table = phoneme_ids::IdTable::find(path, opts.id_table.as_deref())?;
            phoneme_ids::parse(text, path, opts.fps, &table)
        }
        Format::GridAlign => words::parse_grid_align(text, path, opts.fps),
        Format::Words => words::parse_timed_words(text, path, opts.fps),
        Format::Transcript => {
            let frames = opts.frames.ok_or_else(|| Error::Timing {
                path: path.to_path_buf(),
                what: "a plain transcript has no times: the number of video frames is needed \
                       to spread it over the clip"
                    .into(),
            })?;
            words::parse_transcript(text, path, opts.fps, frames)
        }
    }
}

fn unreachable_auto(path: &Path) -> Result<Timeline> {
    Err(Error::Timing {
        path: path.to_path_buf(),
        what: "format detection returned auto".into(),
    })
}

fn check_fps(what: &'static str, fps: f64) -> Result<()> {
    if fps.is_finite() && fps > 0.0 && fps <= 1000.0 {
        Ok(())
    } else {
        Err(Error::Invalid {
            what,
            value: fps.to_string(),
            expected: "frames per second > 0 and <= 1000".into(),
        })
    }
}

/// Decodes UTF-8 (with or without BOM) or UTF-16 with a BOM (Praat writes
/// UTF-16 when a file holds non-ASCII text).
pub fn decode_text(bytes: &[u8], path: &Path) -> Result<String> {
    let utf16 = |le: bool| -> Result<String> {
        let units: Vec<u16> = bytes[2..]
            .chunks_exact(2)
            .map(|c| {
                if le {
                    u16::from_le_bytes([c[0], c[1]])
                } else {
                    u16::from_be_bytes([c[0], c[1]])
                }
            })
            .collect();
        String::from_utf16(&units).map_err(|_| Error::TimingParse {
            path: path.to_path_buf(),
            line: 1,
            what: "invalid UTF-16 text".into(),
            expected: "a text file".into(),
        })
    };
    match bytes {
        [0xFF, 0xFE, ..] => utf16(true),
        [0xFE, 0xFF, ..] => utf16(false),
        _ => {
            let b = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(bytes);
            String::from_utf8(b.to_vec()).map_err(|e| {
                let at = e.utf8_error().valid_up_to();
                Error::TimingParse {
                    path: path.to_path_buf(),
                    line: 1 + b[..at].iter().filter(|&&c| c == b'\n').count(),
                    what: "invalid UTF-8".into(),
                    expected: "a UTF-8 or UTF-16 text file".into(),
                }
            })
        }
    }
}

/// Detects the format of `text` read from `path`: by content first (a
/// TextGrid header, `lipsync version`, `MohoSwitch`, JSON `mouthCues` or a
/// JSON list of integers, `number<TAB>shape` lines, `syllable:frame`
/// entries, `start end word` lines), then by extension (`.align` is GRID;
/// `.TextGrid`, `.pgo`, `.dat`, `.tsv` as named). Text with words only is a
/// transcript.
pub fn detect(path: &Path, text: &str) -> Result<Format> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let t = text.trim_start();
    if t.starts_with("File type = \"ooTextFile\"") || ext == "textgrid" {
        return Ok(Format::TextGrid);
    }
    if t.starts_with("lipsync version") || ext == "pgo" {
        return Ok(Format::Papagayo);
    }
    if t.starts_with("MohoSwitch") || ext == "dat" {
        return Ok(Format::MohoDat);
    }
    if t.starts_with('{') || t.starts_with('[') || ext == "json" {
        if t.contains("\"mouthCues\"") {
            return Ok(Format::RhubarbJson);
        }
        if t.starts_with('[') {
            return Ok(Format::PhonemeIds);
        }
        return Err(Error::TimingParse {
            path: path.to_path_buf(),
            line: 1,
            what: "JSON that is neither Rhubarb output nor a list of phoneme ids".into(),
            expected: "an object with \"mouthCues\" or a list of integers".into(),
        });
    }
    if ext == "align" {
        return Ok(Format::GridAlign);
    }
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    let Some(first) = lines.first() else {
        return Err(Error::TimingParse {
            path: path.to_path_buf(),
            line: 1,
            what: "empty file".into(),
            expected: "timing entries".into(),
        });
    };
    let fields: Vec<&str> = first.split_whitespace().collect();
    if ext == "tsv"
        || (first.contains('\t')
            && fields.len() == 2
            && fields[0].parse::<f64>().is_ok()
            && fields[1].len() == 1)
    {
        return Ok(Format::RhubarbTsv);
    }
    if first.split_whitespace().all(|e| {
        e.rsplit_once(':')
            .is_some_and(|(_, f)| f.parse::<u64>().is_ok())
    }) {
        return Ok(Format::Sentence);
    }
    if fields.len() == 3 && fields[0].parse::<f64>().is_ok() && fields[1].parse::<f64>().is_ok() {
        return Ok(Format::Words);
    }
    Ok(Format::Transcript)
}

/// A phone with a span in (fractional) video frames, before syllabification.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PhoneSpan {
    /// The phoneme, `None` for silence.
    pub phone: Option<Phoneme>,
    /// Start, in video frames (fractional).
    pub start: f64,
    /// End, in video frames (fractional).
    pub end: f64,
    /// Word index, when the input knows words: syllables never straddle
    /// two words.
    pub word: Option<usize>,
}

/// Seconds to fractional video frames, refusing non-finite, negative or
/// huge values.
pub(crate) fn seconds_to_frames(
    s: f64,
    fps: f64,
    path: &Path,
    line: usize,
    what: &str,
) -> Result<f64> {
    if !s.is_finite() || !(0.0..=MAX_SECONDS).contains(&s) {
        return Err(parse_error(
            path,
            line,
            format!("{what} {s}"),
            format!("a time in seconds from 0 to {MAX_SECONDS}"),
        ));
    }
    Ok(s * fps)
}

/// Shorthand for [`Error::TimingParse`].
pub(crate) fn parse_error(
    path: &Path,
    line: usize,
    what: impl Into<String>,
    expected: impl Into<String>,
) -> Error {
    Error::TimingParse {
        path: path.to_path_buf(),
        line,
        what: what.into(),
        expected: expected.into(),
    }
}

fn frame_of(t: f64) -> u32 {
    // Callers keep t within 0..=MAX_SECONDS*1000 frames, far below u32::MAX.
    t.round().clamp(0.0, f64::from(u32::MAX / 2)) as u32
}

/// Builds a timeline from phones: silence splits stretches, word indices
/// split words, each piece is syllabified by onset maximisation.
pub(crate) fn timeline_from_phones(
    phones: &[PhoneSpan],
    fps: f64,
    source: &Path,
    format: Format,
    warnings: Vec<String>,
) -> Timeline {
    let mut syllables = Vec::new();
    let mut i = 0;
    while i < phones.len() {
        if phones[i].phone.is_none() {
            i += 1;
            continue;
        }
        let start = i;
        let word = phones[i].word;
        while i < phones.len() && phones[i].phone.is_some() && phones[i].word == word {
            i += 1;
        }
        let piece = &phones[start..i];
        let ph: Vec<Phoneme> = piece.iter().filter_map(|p| p.phone).collect();
        let mut at = 0;
        for len in syllabify_lengths(&ph) {
            let span = &piece[at..at + len];
            at += len;
            let Ok(syllable) = Syllable::from_phonemes(&ph[at - len..at]) else {
                continue;
            };
            let start_frame = frame_of(span[0].start);
            let end_frame = frame_of(span[len - 1].end).max(start_frame);
            syllables.push(TimedSyllable {
                label: syllable.arpabet(),
                syllable,
                start_frame,
                end_frame,
            });
        }
    }
    // Rounding may make neighbours touch or overlap by a frame: keep order.
    for k in 1..syllables.len() {
        let prev_end = syllables[k - 1].end_frame;
        let s = &mut syllables[k];
        if s.start_frame < prev_end {
            s.start_frame = prev_end;
            s.end_frame = s.end_frame.max(prev_end);
        }
    }
    Timeline {
        fps,
        syllables,
        warnings,
        source: source.to_path_buf(),
        format,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_each_format_by_content() {
        let p = Path::new("x");
        let cases = [
            (
                "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n",
                Format::TextGrid,
            ),
            ("lipsync version 1\n", Format::Papagayo),
            ("MohoSwitch1\n1 X\n", Format::MohoDat),
            ("{\"mouthCues\": []}", Format::RhubarbJson),
            ("[31, 31, 5]", Format::PhonemeIds),
            ("0.00\tX\n0.05\tD\n", Format::RhubarbTsv),
            ("# c\nai:0 te:7\n", Format::Sentence),
            ("0.0 0.5 hello\n", Format::Words),
            ("hello world\n", Format::Transcript),
        ];
        for (text, f) in cases {
            assert_eq!(detect(p, text).unwrap(), f, "{text}");
        }
        assert_eq!(
            detect(Path::new("a.align"), "0 1 sil").unwrap(),
            Format::GridAlign
        );
        assert!(detect(p, "").is_err());
        assert!(detect(p, "{\"a\": 1}").is_err());
    }

    #[test]
    fn utf16_and_bom_are_decoded() {
        let p = Path::new("x");
        let mut le = vec![0xFF, 0xFE];
        for u in "ai:0".encode_utf16() {
            le.extend_from_slice(&u.to_le_bytes());
        }
        assert_eq!(decode_text(&le, p).unwrap(), "ai:0");
        assert_eq!(decode_text(b"\xEF\xBB\xBFok", p).unwrap(), "ok");
        assert!(decode_text(b"a\n\xFF", p).is_err());
    }

    #[test]
    fn format_names_round_trip() {
        for (n, f) in Format::NAMES {
            assert_eq!(Format::from_name(n).unwrap(), *f);
            assert_eq!(f.name(), *n);
        }
        assert!(Format::from_name("nope").is_err());
    }
}
