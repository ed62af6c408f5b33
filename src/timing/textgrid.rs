//! Praat TextGrid, long and short text forms, as the Montreal Forced
//! Aligner writes them: an interval tier `phones` (ARPAbet with stress
//! digits; empty, `sil`, `sp`, `spn` are silence) and an interval tier
//! `words`.
//!
//! # Design
//!
//! Both text forms hold the same values in the same order; the long form
//! only adds `key =` names and `item [n]:` headers. The reader therefore
//! turns the file into a list of *values* (numbers, quoted strings with
//! `""` escapes, `<exists>` flags), each with its line, skipping names and
//! bracketed indices, and reads the object from that list. One reader
//! serves both forms, and errors still name the line.
//!
//! The `phones` tier (a tier whose name is or ends with `phones` or
//! `phone`) gives the timing; the `words` tier (`words`/`word`) tells which
//! phones form a word, so syllables never straddle words. Without a
//! phones tier the words tier is read through CMUdict
//! ([`super::words`]). Phone labels that are not ARPAbet are tried as IPA
//! (MFA's IPA models); labels that are neither become silence with a
//! warning.

use std::path::Path;

use super::words::{words_to_phones, TimedWord};
use super::{parse_error, seconds_to_frames, timeline_from_phones, Format, PhoneSpan, Timeline};
use crate::error::Result;
use crate::phonetics::{is_silence_label, parse_syllable_spelling, Phoneme};

#[derive(Debug, Clone, PartialEq)]
enum Value {
    Num(f64),
    Str(String),
    Flag,
}

struct Values<'a> {
    items: Vec<(Value, usize)>,
    at: usize,
    path: &'a Path,
}

impl Values<'_> {
    fn line(&self) -> usize {
        self.items
            .get(self.at)
            .or(self.items.last())
            .map_or(1, |v| v.1)
    }

    fn next(&mut self, expected: &str) -> Result<(Value, usize)> {
        let v = self.items.get(self.at).cloned().ok_or_else(|| {
            parse_error(self.path, self.line(), "end of file", expected.to_string())
        })?;
        self.at += 1;
        Ok(v)
    }

    fn num(&mut self, expected: &str) -> Result<(f64, usize)> {
        match self.next(expected)? {
            (Value::Num(n), l) => Ok((n, l)),
            (v, l) => Err(parse_error(
                self.path,
                l,
                format!("{v:?}"),
                expected.to_string(),
            )),
        }
    }

    fn string(&mut self, expected: &str) -> Result<(String, usize)> {
        match self.next(expected)? {
            (Value::Str(s), l) => Ok((s, l)),
            (v, l) => Err(parse_error(
                self.path,
                l,
                format!("{v:?}"),
                expected.to_string(),
            )),
        }
    }

    fn count(&mut self, expected: &str, limit: usize) -> Result<usize> {
        let (n, l) = self.num(expected)?;
        if n.fract() != 0.0 || n < 0.0 || n > limit as f64 {
            return Err(parse_error(
                self.path,
                l,
                format!("count {n}"),
                format!("{expected} (a whole number up to {limit}, the values left)"),
            ));
        }
        Ok(n as usize)
    }
}

fn tokenize<'a>(text: &str, path: &'a Path) -> Result<Values<'a>> {
    let mut items = Vec::new();
    let mut line = 1;
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match c {
            '\n' => line += 1,
            '"' => {
                let start_line = line;
                let mut s = String::new();
                loop {
                    match chars.next() {
                        Some((_, '"')) => {
                            if matches!(chars.peek(), Some((_, '"'))) {
                                chars.next();
                                s.push('"');
                            } else {
                                break;
                            }
                        }
                        Some((_, ch)) => {
                            if ch == '\n' {
                                line += 1;
                            }
                            s.push(ch);
                        }
                        None => {
                            return Err(parse_error(
                                path,
                                start_line,
                                "a string that is never closed",
                                "a closing '\"'",
                            ))
                        }
                    }
                }
                items.push((Value::Str(s), start_line));
            }
            '[' => {
                // Skip `[1]` indices of the long form.
                for (_, ch) in chars.by_ref() {
                    if ch == '\n' {
                        line += 1;
                    }
                    if ch == ']' {
                        break;
                    }
                }
            }
            '!' => {
                // Praat comment to the end of the line.
                while let Some(&(_, ch)) = chars.peek() {
                    if ch == '\n' {
                        break;
                    }
                    chars.next();
                }
            }
            '<' => {
                let rest = &text[i..];
                let end = rest.find('>').unwrap_or(rest.len() - 1);
                items.push((Value::Flag, line));
                while let Some(&(j, _)) = chars.peek() {
                    if j > i + end {
                        break;
                    }
                    chars.next();
                }
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let mut end = i + c.len_utf8();
                while let Some(&(j, ch)) = chars.peek() {
                    if ch.is_ascii_alphanumeric() || ch == '.' || ch == '-' || ch == '+' {
                        end = j + ch.len_utf8();
                        chars.next();
                    } else {
                        break;
                    }
                }
                let tok = &text[i..end];
                let n: f64 = tok
                    .parse()
                    .map_err(|_| parse_error(path, line, format!("'{tok}'"), "a number"))?;
                if !n.is_finite() {
                    return Err(parse_error(
                        path,
                        line,
                        format!("'{tok}'"),
                        "a finite number",
                    ));
                }
                items.push((Value::Num(n), line));
            }
            _ => {}
        }
    }
    Ok(Values { items, at: 0, path })
}

/// An interval of a tier: start and end in seconds, label, line.
type Interval = (f64, f64, String, usize);

struct Tier {
    name: String,
    intervals: Vec<Interval>,
}

fn read_tiers(v: &mut Values<'_>) -> Result<Vec<Tier>> {
    let (ft, l) = v.string("File type = \"ooTextFile\"")?;
    if ft != "ooTextFile" {
        return Err(parse_error(
            v.path,
            l,
            format!("file type \"{ft}\""),
            "\"ooTextFile\"",
        ));
    }
    let (oc, l) = v.string("Object class = \"TextGrid\"")?;
    if oc != "TextGrid" {
        return Err(parse_error(
            v.path,
            l,
            format!("object class \"{oc}\""),
            "\"TextGrid\"",
        ));
    }
    v.num("the TextGrid's xmin")?;
    v.num("the TextGrid's xmax")?;
    match v.next("<exists> (tiers)")? {
        (Value::Flag, _) => {}
        (other, l) => return Err(parse_error(v.path, l, format!("{other:?}"), "<exists>")),
    }
    let left = v.items.len() - v.at;
    let n_tiers = v.count("the number of tiers", left)?;
    let mut tiers = Vec::with_capacity(n_tiers);
    for _ in 0..n_tiers {
        let (class, l) = v.string("a tier class (\"IntervalTier\" or \"TextTier\")")?;
        let (name, _) = v.string("a tier name")?;
        v.num("the tier's xmin")?;
        v.num("the tier's xmax")?;
        let left = v.items.len() - v.at;
        let n = v.count("the number of intervals or points", left)?;
        let mut intervals = Vec::with_capacity(n);
        match class.as_str() {
            "IntervalTier" => {
                for _ in 0..n {
                    let (a, l) = v.num("an interval's xmin")?;
                    let (b, _) = v.num("an interval's xmax")?;
                    let (text, _) = v.string("an interval's text")?;
                    intervals.push((a, b, text, l));
                }
            }
            "TextTier" => {
                for _ in 0..n {
                    let (a, l) = v.num("a point's time")?;
                    let (text, _) = v.string("a point's mark")?;
                    intervals.push((a, a, text, l));
                }
            }
            other => {
                return Err(parse_error(
                    v.path,
                    l,
                    format!("tier class \"{other}\""),
                    "\"IntervalTier\" or \"TextTier\"",
                ))
            }
        }
        tiers.push(Tier { name, intervals });
    }
    Ok(tiers)
}

fn tier_is(name: &str, what: &str) -> bool {
    let n = name.trim().to_ascii_lowercase();
    n == what
        || n == what[..what.len() - 1]
        || n.ends_with(&format!(" {what}"))
        || n.ends_with(&format!("-{what}"))
}

fn check_order(path: &Path, tier: &Tier) -> Result<()> {
    let mut prev = f64::NEG_INFINITY;
    for (a, b, _, l) in &tier.intervals {
        if b < a || *a < prev - 1e-9 {
            return Err(parse_error(
                path,
                *l,
                format!(
                    "interval {a}..{b} in tier \"{}\" after one ending at {prev}",
                    tier.name
                ),
                "intervals in time order with xmin <= xmax",
            ));
        }
        prev = *b;
    }
    Ok(())
}

/// One phone label to phonemes: ARPAbet, else IPA (e.g. MFA's `aɪ`, `tʰ`).
fn phone_label(label: &str) -> Option<Vec<Phoneme>> {
    if let Some(p) = Phoneme::from_arpabet(label) {
        return Some(vec![p]);
    }
    if label.chars().any(|c| c.is_ascii_uppercase()) {
        return None; // not ARPAbet, and IPA is lower case
    }
    let cleaned: String = label
        .chars()
        .map(|c| match c {
            'ɹ' | 'ɻ' => 'r',
            'ɾ' => 't',
            'ɫ' | 'ɬ' => 'l',
            'ɐ' | 'ɜ' => 'ə',
            'ɒ' => 'ɑ',
            'ʉ' => 'u',
            'ʔ' => 'k',
            c => c,
        })
        .filter(|c| !matches!(c, 'ʰ' | 'ʲ' | 'ʷ' | 'ː' | '̩' | '̃'))
        .collect();
    let ph = parse_syllable_spelling(&cleaned).ok()?;
    (!ph.is_empty() && ph.len() <= 2).then_some(ph)
}

/// Parses a TextGrid; see the module docs.
pub fn parse(text: &str, path: &Path, fps: f64) -> Result<Timeline> {
    let mut values = tokenize(text, path)?;
    let tiers = read_tiers(&mut values)?;
    for t in &tiers {
        check_order(path, t)?;
    }
    let phones_tier = tiers.iter().find(|t| tier_is(&t.name, "phones"));
    let words_tier = tiers.iter().find(|t| tier_is(&t.name, "words"));
    let mut warnings = Vec::new();
    let to_frames = |s: f64, l: usize, what: &str| seconds_to_frames(s, fps, path, l, what);
    if let Some(pt) = phones_tier {
        let words: Vec<&Interval> = words_tier
            .map(|w| {
                w.intervals
                    .iter()
                    .filter(|i| !is_silence_label(&i.2))
                    .collect()
            })
            .unwrap_or_default();
        let mut phones = Vec::new();
        for (a, b, label, l) in &pt.intervals {
            let start = to_frames(*a, *l, "phone start")?;
            let end = to_frames(*b, *l, "phone end")?;
            let mid = (a + b) / 2.0;
            let word = if words_tier.is_some() {
                words.iter().position(|w| w.0 <= mid && mid <= w.1)
            } else {
                None
            };
            if is_silence_label(label) {
                phones.push(PhoneSpan {
                    phone: None,
                    start,
                    end,
                    word,
                });
                continue;
            }
            match phone_label(label) {
                Some(ph) => {
                    let step = (end - start) / ph.len() as f64;
                    for (k, p) in ph.iter().enumerate() {
                        phones.push(PhoneSpan {
                            phone: Some(*p),
                            start: start + step * k as f64,
                            end: start + step * (k + 1) as f64,
                            word,
                        });
                    }
                }
                None => {
                    warnings.push(format!(
                        "{}:{l}: unknown phone '{label}' (expected ARPAbet or IPA): treated as silence",
                        path.display()
                    ));
                    phones.push(PhoneSpan {
                        phone: None,
                        start,
                        end,
                        word,
                    });
                }
            }
        }
        return Ok(timeline_from_phones(
            &phones,
            fps,
            path,
            Format::TextGrid,
            warnings,
        ));
    }
    if let Some(wt) = words_tier {
        let mut words = Vec::new();
        for (a, b, label, l) in &wt.intervals {
            words.push(TimedWord {
                word: label.clone(),
                start: to_frames(*a, *l, "word start")?,
                end: to_frames(*b, *l, "word end")?,
                line: *l,
            });
        }
        let phones = words_to_phones(&words, path, &mut warnings)?;
        return Ok(timeline_from_phones(
            &phones,
            fps,
            path,
            Format::TextGrid,
            warnings,
        ));
    }
    let names: Vec<String> = tiers.iter().map(|t| format!("\"{}\"", t.name)).collect();
    Err(parse_error(
        path,
        1,
        format!("tiers {}", names.join(", ")),
        "an interval tier named \"phones\" or \"words\"",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHORT: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n1\n<exists>\n2\n\"IntervalTier\"\n\"words\"\n0\n1\n2\n0\n0.3\n\"\"\n0.3\n1\n\"ten\"\n\"IntervalTier\"\n\"phones\"\n0\n1\n4\n0\n0.3\n\"\"\n0.3\n0.5\n\"T\"\n0.5\n0.8\n\"EH1\"\n0.8\n1\n\"N\"\n";

    #[test]
    fn short_form_phones_to_one_syllable() {
        let t = parse(SHORT, Path::new("a.TextGrid"), 30.0).unwrap();
        assert_eq!(t.syllables.len(), 1);
        let s = &t.syllables[0];
        assert_eq!(s.label, "T EH N");
        assert_eq!((s.start_frame, s.end_frame), (9, 30));
    }

    #[test]
    fn long_form_equals_short_form() {
        let long = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0 \nxmax = 1 \ntiers? <exists> \nsize = 1 \nitem []: \n    item [1]:\n        class = \"IntervalTier\" \n        name = \"phones\" \n        xmin = 0 \n        xmax = 1 \n        intervals: size = 2 \n        intervals [1]:\n            xmin = 0 \n            xmax = 0.5 \n            text = \"T\" \n        intervals [2]:\n            xmin = 0.5 \n            xmax = 1 \n            text = \"AA1\" \n";
        let t = parse(long, Path::new("b.TextGrid"), 10.0).unwrap();
        assert_eq!(t.syllables.len(), 1);
        assert_eq!(t.syllables[0].label, "T AA");
        assert_eq!(
            (t.syllables[0].start_frame, t.syllables[0].end_frame),
            (0, 10)
        );
    }

    #[test]
    fn bad_files_give_line_errors() {
        let p = Path::new("c.TextGrid");
        assert!(parse("", p, 30.0).is_err());
        let e = parse(&SHORT.replace("0.5\n0.8", "0.9\n0.8"), p, 30.0).unwrap_err();
        assert!(e.to_string().contains("c.TextGrid:"), "{e}");
        assert!(parse(&SHORT.replace("\"ten\"", "\"ten"), p, 30.0).is_err());
        assert!(parse(&SHORT.replace("\n4\n", "\n400\n"), p, 30.0).is_err());
        assert!(parse(&SHORT.replace("0.8\n1\n", "0.8\n1e400\n"), p, 30.0).is_err());
    }

    #[test]
    fn unknown_phone_is_silence_with_warning() {
        let t = parse(&SHORT.replace("\"EH1\"", "\"QQ\""), Path::new("d"), 30.0).unwrap();
        assert_eq!(t.warnings.len(), 1);
        assert!(t.warnings[0].contains("'QQ'"));
    }
}
