//! Per-frame phoneme ids with an id table, as StyleTalk stores them: a
//! JSON list with one integer per video frame (`[31, 31, 32, 5, ...]`) and
//! a table `{"AA": 0, "AE": 1, ..., "SIL": 31, ..., "ZH": 40}`.
//!
//! Runs of equal ids become one phone spanning those frames; `SIL` and
//! `NSN` (noise) are silence. The ids are frames of the video itself, so
//! no time conversion is done.
//!
//! The table comes from [`LoadOptions::id_table`](super::LoadOptions), else
//! from a `phindex.json` or `*phindex*.json` file beside the list, else
//! StyleTalk's own table is used (its ARPAbet labels plus `NSN` and `SIL`,
//! sorted, numbered from 0) with a warning.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::{parse_error, timeline_from_phones, Format, PhoneSpan, Timeline};
use crate::error::{Error, Result};
use crate::phonetics::{is_silence_label, Phoneme};

/// An id -> label table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IdTable {
    labels: HashMap<i64, String>,
    /// Where the table came from (for messages): a path or "built in".
    pub origin: String,
}

impl IdTable {
    /// StyleTalk's table: the 39 ARPAbet phonemes plus `NSN` and `SIL`,
    /// sorted alphabetically and numbered from 0 (AA = 0, SIL = 31, ZH = 40).
    #[must_use]
    pub fn styletalk() -> IdTable {
        let mut names: Vec<&str> = Phoneme::ALL.iter().map(|p| p.arpabet()).collect();
        names.extend(["NSN", "SIL"]);
        names.sort_unstable();
        IdTable {
            labels: names
                .iter()
                .enumerate()
                .map(|(i, n)| (i as i64, n.to_string()))
                .collect(),
            origin: "built-in StyleTalk table".into(),
        }
    }

    /// Parses a table `{"LABEL": id, ...}`.
    pub fn parse(text: &str, path: &Path) -> Result<IdTable> {
        let map: HashMap<String, i64> =
            serde_json::from_str(text).map_err(|e| Error::TimingParse {
                path: path.to_path_buf(),
                line: e.line().max(1),
                what: e.to_string(),
                expected: "an id table {\"AA\": 0, ...}".into(),
            })?;
        let mut labels = HashMap::new();
        for (label, id) in map {
            if let Some(prev) = labels.insert(id, label.clone()) {
                return Err(parse_error(
                    path,
                    1,
                    format!("id {id} used by both '{prev}' and '{label}'"),
                    "one label per id",
                ));
            }
        }
        Ok(IdTable {
            labels,
            origin: path.display().to_string(),
        })
    }

    /// Reads the table given, or finds one beside `list` (module docs).
    pub fn find(list: &Path, given: Option<&Path>) -> Result<IdTable> {
        let read = |p: &Path| -> Result<IdTable> {
            let bytes = std::fs::read(p).map_err(|e| Error::io("reading", p, e))?;
            IdTable::parse(&super::decode_text(&bytes, p)?, p)
        };
        if let Some(p) = given {
            return read(p);
        }
        if let Some(p) = sibling_table(list) {
            return read(&p);
        }
        Ok(IdTable::styletalk())
    }

    /// The label of `id`.
    #[must_use]
    pub fn label(&self, id: i64) -> Option<&str> {
        self.labels.get(&id).map(String::as_str)
    }
}

fn sibling_table(list: &Path) -> Option<PathBuf> {
    let dir = list
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let exact = dir.join("phindex.json");
    if exact.is_file() {
        return Some(exact);
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.contains("phindex") && n.ends_with(".json"))
        })
        .collect();
    found.sort();
    found.into_iter().next()
}

/// Parses a per-frame id list with `table`.
pub fn parse(text: &str, path: &Path, fps: f64, table: &IdTable) -> Result<Timeline> {
    let ids: Vec<i64> = serde_json::from_str(text).map_err(|e| Error::TimingParse {
        path: path.to_path_buf(),
        line: e.line().max(1),
        what: e.to_string(),
        expected: "a JSON list of integer phoneme ids, one per video frame".into(),
    })?;
    if ids.is_empty() {
        return Err(parse_error(
            path,
            1,
            "an empty list",
            "one phoneme id per video frame",
        ));
    }
    let mut warnings = Vec::new();
    if table.origin.starts_with("built-in") {
        warnings.push(format!(
            "{}: no id table given or found beside it: using the {}",
            path.display(),
            table.origin
        ));
    }
    let mut phones = Vec::new();
    let mut unknown: Vec<String> = Vec::new();
    let mut k = 0;
    while k < ids.len() {
        let id = ids[k];
        let start = k;
        while k < ids.len() && ids[k] == id {
            k += 1;
        }
        let phone = match table.label(id) {
            None => {
                return Err(parse_error(
                    path,
                    1,
                    format!(
                        "id {id} at frame {start} is not in the id table ({})",
                        table.origin
                    ),
                    "ids of the table",
                ))
            }
            Some(l) if is_silence_label(l) => None,
            Some(l) => match Phoneme::from_arpabet(l) {
                Some(p) => Some(p),
                None => {
                    if !unknown.iter().any(|u| u == l) {
                        unknown.push(l.to_string());
                    }
                    None
                }
            },
        };
        phones.push(PhoneSpan {
            phone,
            start: start as f64,
            end: k as f64,
            word: None,
        });
    }
    for u in unknown {
        warnings.push(format!(
            "{}: label '{u}' of the id table is not an ARPAbet phoneme: treated as silence",
            path.display()
        ));
    }
    Ok(timeline_from_phones(
        &phones,
        fps,
        path,
        Format::PhonemeIds,
        warnings,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_table_equals_styletalks() {
        let t = IdTable::styletalk();
        assert_eq!(t.label(0), Some("AA"));
        assert_eq!(t.label(24), Some("NSN"));
        assert_eq!(t.label(31), Some("SIL"));
        assert_eq!(t.label(40), Some("ZH"));
        assert_eq!(t.label(41), None);
    }

    #[test]
    fn runs_of_ids_are_phones() {
        // SIL SIL T T AY AY M SIL -> one syllable "T AY M", frames 2..7
        let t = parse(
            "[31,31,32,32,5,5,21,31]",
            Path::new("x.json"),
            30.0,
            &IdTable::styletalk(),
        )
        .unwrap();
        assert_eq!(t.syllables.len(), 1);
        assert_eq!(t.syllables[0].label, "T AY M");
        assert_eq!(
            (t.syllables[0].start_frame, t.syllables[0].end_frame),
            (2, 7)
        );
        assert!(parse("[99]", Path::new("x"), 30.0, &IdTable::styletalk()).is_err());
        assert!(parse("[1.5]", Path::new("x"), 30.0, &IdTable::styletalk()).is_err());
        assert!(parse("[]", Path::new("x"), 30.0, &IdTable::styletalk()).is_err());
    }

    #[test]
    fn table_with_duplicate_ids_is_refused() {
        assert!(IdTable::parse("{\"AA\": 0, \"AE\": 0}", Path::new("t")).is_err());
        assert!(IdTable::parse("[1]", Path::new("t")).is_err());
    }
}
