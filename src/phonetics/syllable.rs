//! Syllables, their tongue-motion class (A/B/C/D) and their Table-3
//! pattern, and syllabification of phoneme strings by onset maximisation.
//!
//! # Classification rule
//!
//! METHOD 3.1, Table 3 classifies a syllable by the tongue state of its
//! consonant followed by that of its vowel: A visible->visible, B
//! visible->hidden, C hidden->visible, D hidden->hidden. For syllables of
//! any shape:
//!
//! - the *consonant* is the onset consonant next to the vowel (in /str/ of
//!   "street" it is /r/): the table records the tongue's move into the
//!   vowel, and that move starts from the consonant just before it;
//! - a syllable without onset (V, VC) starts in its vowel's own state, so a
//!   bare /e/ is A and a bare /a/ is D, as Table 3 lists them;
//! - coda consonants do not change the class: the paper's /ik/ and /buk/
//!   are D;
//! - a syllable without vowel (a lone coda such as the paper's /nd/, a
//!   lone `s`) is D whatever its places: without a vowel the jaw barely
//!   opens, and the paper files /nd/ under D.
//!
//! The pattern within a class is chosen by the place of that consonant:
//! dental /θ/, alveolar /t/, palato-alveolar /r/, palatal /j/ (A and B),
//! bilabial /p/, labiodental /f/, velar /k/, glottal /h/ (C); D has one
//! merged pattern, and A without consonant is /e/.

use std::fmt;

use super::phoneme::{Phoneme, Place, Visibility};

/// Tongue-motion class of a syllable (METHOD 3.1, Table 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum SyllableClass {
    /// Visible -> visible.
    A,
    /// Visible -> hidden.
    B,
    /// Hidden -> visible.
    C,
    /// Hidden -> hidden.
    D,
}

impl SyllableClass {
    /// The class from the consonant's and the vowel's states.
    #[must_use]
    pub fn from_states(consonant: Visibility, vowel: Visibility) -> Self {
        use Visibility::*;
        match (consonant, vowel) {
            (Visible, Visible) => SyllableClass::A,
            (Visible, Hidden) => SyllableClass::B,
            (Hidden, Visible) => SyllableClass::C,
            (Hidden, Hidden) => SyllableClass::D,
        }
    }

    /// Whether the tongue is visible at the syllable's start.
    #[must_use]
    pub fn starts_visible(self) -> bool {
        matches!(self, SyllableClass::A | SyllableClass::B)
    }

    /// Whether the tongue is visible at the syllable's end.
    #[must_use]
    pub fn ends_visible(self) -> bool {
        matches!(self, SyllableClass::A | SyllableClass::C)
    }

    /// `"A"`, `"B"`, `"C"` or `"D"`.
    #[must_use]
    pub fn letter(self) -> &'static str {
        match self {
            SyllableClass::A => "A",
            SyllableClass::B => "B",
            SyllableClass::C => "C",
            SyllableClass::D => "D",
        }
    }
}

impl fmt::Display for SyllableClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.letter())
    }
}

/// One of the 14 tongue-motion patterns of Table 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Pattern {
    /// A, bare front vowel /e/.
    AE,
    /// A, dental /θ e/.
    AThE,
    /// A, alveolar /t e/.
    ATE,
    /// A, palato-alveolar /r e/.
    ARE,
    /// A, palatal /j e/.
    AJE,
    /// B, dental /θ a/.
    BThA,
    /// B, alveolar /t a/.
    BTA,
    /// B, palato-alveolar /r a/.
    BRA,
    /// B, palatal /j a/.
    BJA,
    /// C, bilabial /p e/.
    CPE,
    /// C, labiodental /f e/.
    CFE,
    /// C, velar /k e/.
    CKE,
    /// C, glottal /h e/.
    CHE,
    /// D, the one merged pattern (/a/, /p a/, /f a/, /k a/, /h a/).
    D,
}

impl Pattern {
    /// Whether the tongue's tip comes forward between the teeth, in front
    /// of the lower teeth (the dental /θ/ of A and B): then it is drawn
    /// over the lower teeth, and behind them otherwise.
    #[must_use]
    pub const fn tip_between_teeth(self) -> bool {
        matches!(self, Pattern::AThE | Pattern::BThA)
    }

    /// The 14 patterns in Table 3's order.
    pub const ALL: [Pattern; 14] = [
        Pattern::AE,
        Pattern::AThE,
        Pattern::ATE,
        Pattern::ARE,
        Pattern::AJE,
        Pattern::BThA,
        Pattern::BTA,
        Pattern::BRA,
        Pattern::BJA,
        Pattern::CPE,
        Pattern::CFE,
        Pattern::CKE,
        Pattern::CHE,
        Pattern::D,
    ];

    /// The class this pattern belongs to.
    #[must_use]
    pub fn class(self) -> SyllableClass {
        use Pattern::*;
        match self {
            AE | AThE | ATE | ARE | AJE => SyllableClass::A,
            BThA | BTA | BRA | BJA => SyllableClass::B,
            CPE | CFE | CKE | CHE => SyllableClass::C,
            D => SyllableClass::D,
        }
    }

    /// The patterns of one class, in Table 3's order.
    pub fn of_class(class: SyllableClass) -> impl Iterator<Item = Pattern> {
        Pattern::ALL.into_iter().filter(move |p| p.class() == class)
    }

    /// The paper's syllable without slashes or spaces: `e`, `the` (/θ e/),
    /// `te`, `re`, `je`, `tha`, `ta`, `ra`, `ja`, `pe`, `fe`, `ke`, `he`;
    /// `""` for D, which has no name.
    #[must_use]
    pub fn name(self) -> &'static str {
        use Pattern::*;
        match self {
            AE => "e",
            AThE => "the",
            ATE => "te",
            ARE => "re",
            AJE => "je",
            BThA => "tha",
            BTA => "ta",
            BRA => "ra",
            BJA => "ja",
            CPE => "pe",
            CFE => "fe",
            CKE => "ke",
            CHE => "he",
            D => "",
        }
    }

    /// The place this pattern stands for (`None` for A /e/ and for D).
    #[must_use]
    pub fn place(self) -> Option<Place> {
        use Pattern::*;
        match self {
            AThE | BThA => Some(Place::Dental),
            ATE | BTA => Some(Place::Alveolar),
            ARE | BRA => Some(Place::PalatoAlveolar),
            AJE | BJA => Some(Place::Palatal),
            CPE => Some(Place::Bilabial),
            CFE => Some(Place::Labiodental),
            CKE => Some(Place::Velar),
            CHE => Some(Place::Glottal),
            AE | D => None,
        }
    }

    /// The pattern of `class` for a consonant at `place` (`None`: no
    /// consonant). D ignores the place; A without consonant is /e/.
    ///
    /// Returns `None` when the place does not fit the class (a hidden place
    /// for A/B, a visible one for C), which [`Syllable::pattern`] never asks.
    #[must_use]
    pub fn for_place(class: SyllableClass, place: Option<Place>) -> Option<Pattern> {
        use Place::*;
        Some(match (class, place) {
            (SyllableClass::D, _) => Pattern::D,
            (SyllableClass::A, None) => Pattern::AE,
            (SyllableClass::A, Some(Dental)) => Pattern::AThE,
            (SyllableClass::A, Some(Alveolar)) => Pattern::ATE,
            (SyllableClass::A, Some(PalatoAlveolar)) => Pattern::ARE,
            (SyllableClass::A, Some(Palatal)) => Pattern::AJE,
            (SyllableClass::B, Some(Dental)) => Pattern::BThA,
            (SyllableClass::B, Some(Alveolar)) => Pattern::BTA,
            (SyllableClass::B, Some(PalatoAlveolar)) => Pattern::BRA,
            (SyllableClass::B, Some(Palatal)) => Pattern::BJA,
            (SyllableClass::C, Some(Bilabial)) => Pattern::CPE,
            (SyllableClass::C, Some(Labiodental)) => Pattern::CFE,
            (SyllableClass::C, Some(Velar)) => Pattern::CKE,
            (SyllableClass::C, Some(Glottal)) => Pattern::CHE,
            _ => return None,
        })
    }

    /// How far apart two patterns are, for choosing a substitute when the
    /// database lacks one: 0 if equal; within one class the distance of
    /// their places front to back (/e/ counts as between dental and
    /// alveolar); 10 more when the classes differ.
    #[must_use]
    pub fn distance(self, other: Pattern) -> u32 {
        if self == other {
            return 0;
        }
        // Rank x2 so that /e/ can sit between dental (4) and alveolar (6).
        let rank = |p: Pattern| match p {
            Pattern::AE => 5,
            Pattern::D => 0,
            p => p.place().map_or(0, |pl| u32::from(pl.rank()) * 2),
        };
        let place = rank(self).abs_diff(rank(other)).max(1);
        if self.class() == other.class() {
            place
        } else {
            10 + place
        }
    }

    /// The slot label used in entry names: `A(te)`, `B(ta)`, `C(pe)`, `D`.
    #[must_use]
    pub fn slot_label(self) -> String {
        match self {
            Pattern::D => "D".to_string(),
            p => format!("{}({})", p.class(), p.name()),
        }
    }
}

impl fmt::Display for Pattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.slot_label())
    }
}

/// A syllable split into onset, nucleus and coda.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Syllable {
    /// Consonants before the vowel.
    pub onset: Vec<Phoneme>,
    /// The vowel, if any (a lone coda has none).
    pub nucleus: Option<Phoneme>,
    /// Consonants after the vowel (all consonants when there is no vowel).
    pub coda: Vec<Phoneme>,
}

impl Syllable {
    /// Splits one syllable's phonemes: consonants before the first vowel are
    /// the onset, the first vowel the nucleus, the rest the coda.
    ///
    /// Returns `Err(n)` with the number of vowels when there is more than
    /// one (the phonemes are more than one syllable), and `Err(0)` when
    /// `phonemes` is empty.
    pub fn from_phonemes(phonemes: &[Phoneme]) -> Result<Syllable, usize> {
        let vowels = phonemes.iter().filter(|p| p.is_vowel()).count();
        if phonemes.is_empty() {
            return Err(0);
        }
        if vowels > 1 {
            return Err(vowels);
        }
        Ok(match phonemes.iter().position(|p| p.is_vowel()) {
            Some(v) => Syllable {
                onset: phonemes[..v].to_vec(),
                nucleus: Some(phonemes[v]),
                coda: phonemes[v + 1..].to_vec(),
            },
            None => Syllable {
                onset: Vec::new(),
                nucleus: None,
                coda: phonemes.to_vec(),
            },
        })
    }

    /// All phonemes in order.
    pub fn phonemes(&self) -> impl Iterator<Item = Phoneme> + '_ {
        self.onset
            .iter()
            .copied()
            .chain(self.nucleus)
            .chain(self.coda.iter().copied())
    }

    /// The syllable in ARPAbet, space separated (`T EH`).
    #[must_use]
    pub fn arpabet(&self) -> String {
        self.phonemes()
            .map(Phoneme::arpabet)
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The class, by the rule in the module docs.
    #[must_use]
    pub fn class(&self) -> SyllableClass {
        self.pattern().class()
    }

    /// The Table-3 pattern, by the rule in the module docs.
    #[must_use]
    pub fn pattern(&self) -> Pattern {
        let Some(vowel) = self.nucleus else {
            return Pattern::D;
        };
        let v = vowel.visibility();
        let (c, place) = match self.onset.last() {
            Some(&cons) => (cons.visibility(), cons.place()),
            None => (v, None),
        };
        let class = SyllableClass::from_states(c, v);
        // The place always fits the class here: a visible consonant has a
        // visible place and vice versa. D fallback is unreachable.
        Pattern::for_place(class, place).unwrap_or(Pattern::D)
    }
}

/// Two-consonant and three-consonant English onsets allowed by onset
/// maximisation (single consonants other than /ŋ/ are always allowed).
const ONSET_CLUSTERS: &[&[Phoneme]] = {
    use Phoneme::*;
    &[
        &[P, L],
        &[P, R],
        &[P, Y],
        &[B, L],
        &[B, R],
        &[B, Y],
        &[T, R],
        &[T, W],
        &[T, Y],
        &[D, R],
        &[D, W],
        &[D, Y],
        &[K, L],
        &[K, R],
        &[K, W],
        &[K, Y],
        &[G, L],
        &[G, R],
        &[G, W],
        &[G, Y],
        &[F, L],
        &[F, R],
        &[F, Y],
        &[V, Y],
        &[TH, R],
        &[TH, W],
        &[SH, R],
        &[HH, Y],
        &[HH, W],
        &[M, Y],
        &[N, Y],
        &[L, Y],
        &[S, P],
        &[S, T],
        &[S, K],
        &[S, M],
        &[S, N],
        &[S, L],
        &[S, W],
        &[S, F],
        &[S, Y],
        &[S, P, L],
        &[S, P, R],
        &[S, P, Y],
        &[S, T, R],
        &[S, T, Y],
        &[S, K, R],
        &[S, K, W],
        &[S, K, Y],
        &[S, K, L],
    ]
};

/// Whether `consonants` may begin an English syllable.
#[must_use]
pub fn is_legal_onset(consonants: &[Phoneme]) -> bool {
    match consonants {
        [] => true,
        [c] => !c.is_vowel() && *c != Phoneme::NG,
        cs => ONSET_CLUSTERS.contains(&cs),
    }
}

/// Splits a phoneme string (one word, or a stretch of speech between
/// silences) into syllables by onset maximisation: every vowel is a
/// nucleus; the consonants between two vowels go to the following syllable
/// as the longest legal English onset, the rest to the preceding coda.
/// Consonants before the first vowel are its onset, after the last its coda.
/// A string without vowels is one vowel-less syllable. Returns the number
/// of phonemes in each syllable, so callers can carry timing along.
#[must_use]
pub fn syllabify_lengths(phonemes: &[Phoneme]) -> Vec<usize> {
    let vowels: Vec<usize> = phonemes
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_vowel())
        .map(|(i, _)| i)
        .collect();
    if phonemes.is_empty() {
        return Vec::new();
    }
    if vowels.is_empty() {
        return vec![phonemes.len()];
    }
    let mut starts = vec![0usize];
    for w in vowels.windows(2) {
        let (a, b) = (w[0], w[1]);
        // Consonants strictly between the vowels: a+1 .. b.
        let mut split = b; // empty onset by default
        for s in a + 1..=b {
            if is_legal_onset(&phonemes[s..b]) {
                split = s;
                break;
            }
        }
        starts.push(split);
    }
    let mut lens: Vec<usize> = starts.windows(2).map(|w| w[1] - w[0]).collect();
    lens.push(phonemes.len() - starts[starts.len() - 1]);
    lens
}

/// [`syllabify_lengths`] returning the syllables.
#[must_use]
pub fn syllabify(phonemes: &[Phoneme]) -> Vec<Syllable> {
    let mut out = Vec::new();
    let mut at = 0;
    for len in syllabify_lengths(phonemes) {
        // Each piece has at most one vowel and is non-empty by construction.
        if let Ok(s) = Syllable::from_phonemes(&phonemes[at..at + len]) {
            out.push(s);
        }
        at += len;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phonetics::phoneme::parse_syllable_spelling;
    use proptest::prelude::*;
    use Phoneme::*;

    fn syl(s: &str) -> Syllable {
        Syllable::from_phonemes(&parse_syllable_spelling(s).unwrap()).unwrap()
    }

    #[test]
    fn table_3_patterns() {
        for (s, p) in [
            ("e", Pattern::AE),
            ("the", Pattern::AThE),
            ("te", Pattern::ATE),
            ("re", Pattern::ARE),
            ("je", Pattern::AJE),
            ("tha", Pattern::BThA),
            ("ta", Pattern::BTA),
            ("ra", Pattern::BRA),
            ("ja", Pattern::BJA),
            ("pe", Pattern::CPE),
            ("fe", Pattern::CFE),
            ("ke", Pattern::CKE),
            ("he", Pattern::CHE),
            ("a", Pattern::D),
            ("pa", Pattern::D),
            ("fa", Pattern::D),
            ("ka", Pattern::D),
            ("ha", Pattern::D),
        ] {
            assert_eq!(syl(s).pattern(), p, "{s}");
        }
    }

    #[test]
    fn the_papers_syllables() {
        let classes: Vec<_> = ["ai", "te", "ik", "a", "je", "lou", "buk", "e", "nd"]
            .iter()
            .map(|s| syl(s).class().letter())
            .collect();
        assert_eq!(classes, ["D", "A", "D", "D", "A", "B", "D", "A", "D"]);
        assert_eq!(syl("lou").pattern(), Pattern::BTA);
    }

    #[test]
    fn shapes_other_than_cv() {
        // CCV: the consonant next to the vowel decides.
        assert_eq!(syl("stri").class(), SyllableClass::B); // r -> i(hidden)
        assert_eq!(syl("spe").pattern(), Pattern::CPE);
        assert_eq!(syl("ple").pattern(), Pattern::ATE); // l alveolar
                                                        // Lone coda and VC.
        assert_eq!(syl("s").pattern(), Pattern::D);
        assert_eq!(syl("et").pattern(), Pattern::AE);
        assert_eq!(Syllable::from_phonemes(&[T, EH, T, AA]), Err(2));
        assert_eq!(Syllable::from_phonemes(&[]), Err(0));
    }

    #[test]
    fn onset_maximisation_examples() {
        // "yellow" Y EH L OW -> ye.low ; "extra" EH K S T R AH -> ek.stra
        assert_eq!(syllabify_lengths(&[Y, EH, L, OW]), vec![2, 2]);
        assert_eq!(syllabify_lengths(&[EH, K, S, T, R, AH]), vec![2, 4]);
        // "singer" S IH NG ER: /ŋ/ is never an onset -> sing.er
        assert_eq!(syllabify_lengths(&[S, IH, NG, ER]), vec![3, 1]);
        // "and" AE N D: one syllable
        assert_eq!(syllabify_lengths(&[AE, N, D]), vec![3]);
        assert_eq!(syllabify_lengths(&[S, T]), vec![2]);
        assert!(syllabify_lengths(&[]).is_empty());
    }

    fn any_phoneme() -> impl Strategy<Value = Phoneme> {
        prop::sample::select(Phoneme::ALL.to_vec())
    }

    proptest! {
        #[test]
        fn syllabify_partitions_with_one_vowel_each(ps in prop::collection::vec(any_phoneme(), 0..20)) {
            let lens = syllabify_lengths(&ps);
            prop_assert_eq!(lens.iter().sum::<usize>(), ps.len());
            prop_assert!(lens.iter().all(|&l| l > 0));
            let vowels = ps.iter().filter(|p| p.is_vowel()).count();
            prop_assert_eq!(lens.len(), vowels.max(usize::from(!ps.is_empty())));
            let syls = syllabify(&ps);
            prop_assert_eq!(syls.len(), lens.len());
            let flat: Vec<Phoneme> = syls.iter().flat_map(|s| s.phonemes().collect::<Vec<_>>()).collect();
            prop_assert_eq!(flat, ps.clone());
            // Every onset after the first syllable is legal.
            for s in syls.iter().skip(1) {
                prop_assert!(is_legal_onset(&s.onset));
            }
        }

        #[test]
        fn pattern_class_is_from_states(ps in prop::collection::vec(any_phoneme(), 1..5)) {
            if let Ok(s) = Syllable::from_phonemes(&ps) {
                let p = s.pattern();
                if let (Some(v), Some(c)) = (s.nucleus, s.onset.last()) {
                    prop_assert_eq!(p.class(), SyllableClass::from_states(c.visibility(), v.visibility()));
                }
            }
        }
    }
}
