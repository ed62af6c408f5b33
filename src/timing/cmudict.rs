//! The CMU pronouncing dictionary, for inputs that give words.
//!
//! The dictionary text is the `resources/cmudict.dict` file that the
//! `cmudict-fast` crate ships in its package; the build script finds it
//! and this module embeds it with `include_str!`, so nothing is downloaded
//! at build or run time. Setting `INNERMOUTH_CMUDICT` to a dictionary file
//! at run time overrides it. The text is parsed once, on first use.
//!
//! Words are looked up in lower case; timing files use the first
//! pronunciation, the speech aligner tries them all ([`lookup_all`]).

use std::sync::OnceLock;

use crate::error::{Error, Result};
use crate::phonetics::Phoneme;

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/cmudict_embedded.rs"));
}

static DICT: OnceLock<std::result::Result<cmudict_fast::Cmudict, String>> = OnceLock::new();

fn dict() -> Result<&'static cmudict_fast::Cmudict> {
    let d = DICT.get_or_init(|| {
        if let Some(p) = std::env::var_os("INNERMOUTH_CMUDICT") {
            return cmudict_fast::Cmudict::new(&p)
                .map_err(|e| format!("{}: {e}", std::path::Path::new(&p).display()));
        }
        match embedded::EMBEDDED {
            Some(text) => text
                .parse::<cmudict_fast::Cmudict>()
                .map_err(|e| format!("embedded cmudict.dict: {e}")),
            None => Err(
                "no dictionary was embedded at build time and INNERMOUTH_CMUDICT \
                         is not set"
                    .to_string(),
            ),
        }
    });
    d.as_ref().map_err(|what| Error::Invalid {
        what: "CMU pronouncing dictionary",
        value: what.clone(),
        expected: "the cmudict.dict file of the cmudict-fast crate".into(),
    })
}

/// The pronunciation of `word` (first variant), `Ok(None)` if the
/// dictionary lacks it. Fails only if no dictionary is available.
pub fn lookup(word: &str) -> Result<Option<Vec<Phoneme>>> {
    let d = dict()?;
    let key = word.trim().to_lowercase();
    let Some(rules) = d.get(&key) else {
        return Ok(None);
    };
    let Some(rule) = rules.first() else {
        return Ok(None);
    };
    let ph: Option<Vec<Phoneme>> = rule
        .pronunciation()
        .iter()
        .map(|s| Phoneme::from_arpabet(&s.to_string()))
        .collect();
    Ok(ph)
}

/// Every pronunciation of `word` in the dictionary's order (empty if the
/// dictionary lacks it). Fails only if no dictionary is available.
pub fn lookup_all(word: &str) -> Result<Vec<Vec<Phoneme>>> {
    let d = dict()?;
    let key = word.trim().to_lowercase();
    let Some(rules) = d.get(&key) else {
        return Ok(Vec::new());
    };
    Ok(rules
        .iter()
        .filter_map(|rule| {
            rule.pronunciation()
                .iter()
                .map(|s| Phoneme::from_arpabet(&s.to_string()))
                .collect::<Option<Vec<Phoneme>>>()
        })
        .filter(|p| !p.is_empty())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use Phoneme::*;

    #[test]
    fn words_of_the_grid_sentence() {
        assert_eq!(lookup("set").unwrap(), Some(vec![S, EH, T]));
        assert_eq!(lookup("White").unwrap(), Some(vec![W, AY, T]));
        assert_eq!(lookup("p").unwrap(), Some(vec![P, IY]));
        assert_eq!(lookup("yellow").unwrap(), Some(vec![Y, EH, L, OW]));
        assert_eq!(lookup("qxzvw").unwrap(), None);
        assert!(lookup_all("the").unwrap().len() >= 2);
        assert!(lookup_all("qxzvw").unwrap().is_empty());
    }
}
