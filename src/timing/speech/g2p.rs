//! Letter-to-sound rules for words CMUdict lacks (names, new words).
//!
//! A small longest-match table of English spellings, read left to right,
//! with a silent final `e` after a consonant and digits read as number
//! words. It is deliberately simple: its output only has to be close enough
//! for the aligner to place the word; the aligner warns about every word it
//! spelled this way.

use crate::phonetics::Phoneme;
use Phoneme::*;

/// Spellings tried longest first: (letters, phonemes).
const RULES: &[(&str, &[Phoneme])] = &[
    ("tion", &[SH, AH, N]),
    ("sion", &[ZH, AH, N]),
    ("ough", &[AO]),
    ("augh", &[AO]),
    ("eigh", &[EY]),
    ("igh", &[AY]),
    ("tch", &[CH]),
    ("dge", &[JH]),
    ("sch", &[S, K]),
    ("ph", &[F]),
    ("th", &[TH]),
    ("sh", &[SH]),
    ("ch", &[CH]),
    ("ck", &[K]),
    ("ng", &[NG]),
    ("qu", &[K, W]),
    ("wh", &[W]),
    ("wr", &[R]),
    ("kn", &[N]),
    ("gh", &[G]),
    ("ee", &[IY]),
    ("ea", &[IY]),
    ("ie", &[IY]),
    ("ei", &[EY]),
    ("ai", &[EY]),
    ("ay", &[EY]),
    ("oa", &[OW]),
    ("oe", &[OW]),
    ("oo", &[UW]),
    ("ou", &[AW]),
    ("ow", &[OW]),
    ("oi", &[OY]),
    ("oy", &[OY]),
    ("au", &[AO]),
    ("aw", &[AO]),
    ("ew", &[UW]),
    ("ue", &[UW]),
    ("ar", &[AA, R]),
    ("er", &[ER]),
    ("ir", &[ER]),
    ("ur", &[ER]),
    ("or", &[AO, R]),
    ("a", &[AE]),
    ("b", &[B]),
    ("c", &[K]),
    ("d", &[D]),
    ("e", &[EH]),
    ("f", &[F]),
    ("g", &[G]),
    ("h", &[HH]),
    ("i", &[IH]),
    ("j", &[JH]),
    ("k", &[K]),
    ("l", &[L]),
    ("m", &[M]),
    ("n", &[N]),
    ("o", &[AA]),
    ("p", &[P]),
    ("q", &[K]),
    ("r", &[R]),
    ("s", &[S]),
    ("t", &[T]),
    ("u", &[AH]),
    ("v", &[V]),
    ("w", &[W]),
    ("x", &[K, S]),
    ("y", &[IY]),
    ("z", &[Z]),
];

const DIGITS: [&[Phoneme]; 10] = [
    &[Z, IH, R, OW],
    &[W, AH, N],
    &[T, UW],
    &[TH, R, IY],
    &[F, AO, R],
    &[F, AY, V],
    &[S, IH, K, S],
    &[S, EH, V, AH, N],
    &[EY, T],
    &[N, AY, N],
];

fn is_vowel_letter(c: u8) -> bool {
    matches!(c, b'a' | b'e' | b'i' | b'o' | b'u' | b'y')
}

/// A pronunciation of `word` by spelling rules; empty if it has no letters
/// or digits.
#[must_use]
pub fn spell(word: &str) -> Vec<Phoneme> {
    let w: Vec<u8> = word
        .to_ascii_lowercase()
        .bytes()
        .filter(|c| c.is_ascii_alphanumeric())
        .collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < w.len() {
        let c = w[i];
        if c.is_ascii_digit() {
            out.extend_from_slice(DIGITS[(c - b'0') as usize]);
            i += 1;
            continue;
        }
        // A final `e` after a consonant is silent ("made", "take").
        if c == b'e' && i + 1 == w.len() && i >= 2 && !is_vowel_letter(w[i - 1]) {
            break;
        }
        // `y` before a vowel is the consonant.
        if c == b'y' && w.get(i + 1).is_some_and(|&n| is_vowel_letter(n)) {
            out.push(Y);
            i += 1;
            continue;
        }
        let rest = &w[i..];
        let Some((letters, ph)) = RULES.iter().find(|(l, _)| rest.starts_with(l.as_bytes())) else {
            i += 1;
            continue;
        };
        // Doubled consonants sound once.
        if out.last() == ph.last() && ph.len() == 1 && !ph[0].is_vowel() {
            i += letters.len();
            continue;
        }
        out.extend_from_slice(ph);
        i += letters.len();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn common_spellings() {
        assert_eq!(spell("take"), vec![T, AE, K]);
        assert_eq!(spell("Shaw"), vec![SH, AO]);
        assert_eq!(spell("nation"), vec![N, AE, SH, AH, N]);
        assert_eq!(spell("ball"), vec![B, AE, L]);
        assert_eq!(spell("yes"), vec![Y, EH, S]);
        assert_eq!(spell("42"), vec![F, AO, R, T, UW]);
        assert!(spell("--").is_empty());
    }

    proptest::proptest! {
        #[test]
        fn never_panics(s in ".{0,20}") {
            let _ = spell(&s);
        }
    }
}
