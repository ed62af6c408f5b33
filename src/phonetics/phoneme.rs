//! The English phoneme inventory (ARPAbet, as CMUdict and the Montreal
//! Forced Aligner spell it) with IPA names, places of articulation and the
//! tongue-visibility state of METHOD 3.1, Tables 1 and 2.
//!
//! # States the paper gives and the ones added here
//!
//! The paper lists a few phonemes per row; every other phoneme gets the
//! state of its row (its place of articulation for consonants, front or back
//! for vowels):
//!
//! | phoneme | place | state | source |
//! |---|---|---|---|
//! | P B | bilabial | 0 | Table 2 |
//! | M | bilabial | 0 | added: same lips-closed place as /p b/ |
//! | W | labial-velar | 0 | added: rounded lips and a raised back tongue, both hide it; filed as bilabial |
//! | F V | labiodental | 0 | Table 2 |
//! | TH | dental | 1 | Table 2 |
//! | DH | dental | 1 | added: voiced /th/, same tongue tip between the teeth |
//! | T D | alveolar | 1 | Table 2 |
//! | N S Z L | alveolar | 1 | added: tongue tip on the upper gum as for /t d/ |
//! | R | palato-alveolar | 1 | Table 2 |
//! | SH ZH CH JH | palato-alveolar | 1 | added: tongue blade behind the gum, as Table 2's row |
//! | Y | palatal | 1 | Table 2 (/j/) |
//! | K G | velar | 0 | Table 2 |
//! | NG | velar | 0 | added: back of the tongue on the soft palate as /k g/ |
//! | HH | glottal | 0 | Table 2 |
//! | EH AE | front | 1 | Table 1 (/e/, /ae/) |
//! | EY | front | 1 | added: diphthong starting at /e/ |
//! | IY | front close | 0 | Table 1 (/i/: teeth nearly closed) |
//! | IH | front near-close | 0 | added: as close as /i/, teeth nearly closed |
//! | AA AO | back | 0 | Table 1 (/a/) and its rounded neighbour |
//! | UW UH OW | back | 0 | Table 1 (/u/) and its neighbours |
//! | AH | back (open-mid, /ʌ/ and schwa) | 0 | added: the tongue lies low and back |
//! | AY AW OY | back | 0 | added: diphthongs starting at /a/ or /ɔ/ (the paper's /ai/ is class D) |
//! | ER | back (r-coloured, bunched) | 0 | added: the jaw is nearly closed and the bunched tongue body is pulled back |
//!
//! A diphthong takes the state of its first element, which is where the
//! jaw is most open.

use std::fmt;

/// Tongue visibility (METHOD 3.1): 1 = the tongue can be seen, 0 = hidden.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Visibility {
    /// State 0: the tongue is not seen.
    Hidden,
    /// State 1: the tongue is seen.
    Visible,
}

impl Visibility {
    /// The paper's digit: 0 hidden, 1 visible.
    #[must_use]
    pub fn digit(self) -> u8 {
        match self {
            Visibility::Hidden => 0,
            Visibility::Visible => 1,
        }
    }
}

/// Place of articulation of a consonant (Table 2's eight rows).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Place {
    /// Both lips (/p b m/, and /w/ filed here).
    Bilabial,
    /// Upper teeth and lower lip (/f v/).
    Labiodental,
    /// Upper teeth and tongue tip (/θ ð/).
    Dental,
    /// Upper gum and tongue tip (/t d n s z l/).
    Alveolar,
    /// Gum to hard palate and tongue blade (/r ʃ ʒ tʃ dʒ/).
    PalatoAlveolar,
    /// Hard palate and front of the tongue (/j/).
    Palatal,
    /// Soft palate and back of the tongue (/k g ŋ/).
    Velar,
    /// Vocal folds (/h/).
    Glottal,
}

impl Place {
    /// Table 2: the tongue-visibility state of this place.
    #[must_use]
    pub fn visibility(self) -> Visibility {
        match self {
            Place::Dental | Place::Alveolar | Place::PalatoAlveolar | Place::Palatal => {
                Visibility::Visible
            }
            Place::Bilabial | Place::Labiodental | Place::Velar | Place::Glottal => {
                Visibility::Hidden
            }
        }
    }

    /// Front-to-back rank (0 = lips, 7 = glottis), used to find the nearest
    /// pattern when a database lacks one.
    #[must_use]
    pub fn rank(self) -> u8 {
        self as u8
    }
}

/// Where a vowel is articulated (Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VowelKind {
    /// Front vowel with an open enough jaw to show the tongue (/e æ/).
    FrontOpen,
    /// Front close vowel: teeth nearly closed (/i ɪ/).
    FrontClose,
    /// Back vowel (/a u o/ ...).
    Back,
}

/// What kind of sound a phoneme is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Manner {
    /// A vowel (syllable nucleus).
    Vowel(VowelKind),
    /// A consonant at a place.
    Consonant(Place),
}

macro_rules! phonemes {
    ($( $v:ident, $arpa:literal, $ipa:literal, $manner:expr, $doc:literal; )*) => {
        /// One English phoneme, named by its ARPAbet symbol.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Phoneme {
            $( #[doc = $doc] $v, )*
        }

        impl Phoneme {
            /// Every phoneme, in ARPAbet alphabetical order.
            pub const ALL: &'static [Phoneme] = &[$(Phoneme::$v),*];

            /// The ARPAbet symbol (upper case, no stress digit).
            #[must_use]
            pub fn arpabet(self) -> &'static str {
                match self { $(Phoneme::$v => $arpa,)* }
            }

            /// The IPA symbol.
            #[must_use]
            pub fn ipa(self) -> &'static str {
                match self { $(Phoneme::$v => $ipa,)* }
            }

            /// Vowel (with its kind) or consonant (with its place).
            #[must_use]
            pub fn manner(self) -> Manner {
                use Manner::*; use Place::*; use VowelKind::*;
                match self { $(Phoneme::$v => $manner,)* }
            }
        }
    };
}

phonemes! {
    AA, "AA", "ɑ",  Vowel(Back), "/ɑ/ as in f*a*ther.";
    AE, "AE", "æ",  Vowel(FrontOpen), "/æ/ as in *a*t.";
    AH, "AH", "ʌ",  Vowel(Back), "/ʌ/ as in h*u*t, and schwa.";
    AO, "AO", "ɔ",  Vowel(Back), "/ɔ/ as in *o*ff.";
    AW, "AW", "aʊ", Vowel(Back), "/aʊ/ as in c*ow*.";
    AY, "AY", "aɪ", Vowel(Back), "/aɪ/ as in h*i*de.";
    B,  "B",  "b",  Consonant(Bilabial), "/b/.";
    CH, "CH", "tʃ", Consonant(PalatoAlveolar), "/tʃ/ as in *ch*eese.";
    D,  "D",  "d",  Consonant(Alveolar), "/d/.";
    DH, "DH", "ð",  Consonant(Dental), "/ð/ as in *th*ee.";
    EH, "EH", "ɛ",  Vowel(FrontOpen), "/ɛ/ as in *e*d (the paper's /e/).";
    ER, "ER", "ɝ",  Vowel(Back), "/ɝ/ as in h*ur*t.";
    EY, "EY", "eɪ", Vowel(FrontOpen), "/eɪ/ as in *a*te.";
    F,  "F",  "f",  Consonant(Labiodental), "/f/.";
    G,  "G",  "ɡ",  Consonant(Velar), "/ɡ/.";
    HH, "HH", "h",  Consonant(Glottal), "/h/.";
    IH, "IH", "ɪ",  Vowel(FrontClose), "/ɪ/ as in *i*t.";
    IY, "IY", "i",  Vowel(FrontClose), "/i/ as in *ea*t.";
    JH, "JH", "dʒ", Consonant(PalatoAlveolar), "/dʒ/ as in *j*ee.";
    K,  "K",  "k",  Consonant(Velar), "/k/.";
    L,  "L",  "l",  Consonant(Alveolar), "/l/.";
    M,  "M",  "m",  Consonant(Bilabial), "/m/.";
    N,  "N",  "n",  Consonant(Alveolar), "/n/.";
    NG, "NG", "ŋ",  Consonant(Velar), "/ŋ/ as in pi*ng*.";
    OW, "OW", "oʊ", Vowel(Back), "/oʊ/ as in *oa*t.";
    OY, "OY", "ɔɪ", Vowel(Back), "/ɔɪ/ as in t*oy*.";
    P,  "P",  "p",  Consonant(Bilabial), "/p/.";
    R,  "R",  "r",  Consonant(PalatoAlveolar), "/r/ (the paper's palato-alveolar /r/).";
    S,  "S",  "s",  Consonant(Alveolar), "/s/.";
    SH, "SH", "ʃ",  Consonant(PalatoAlveolar), "/ʃ/ as in *sh*e.";
    T,  "T",  "t",  Consonant(Alveolar), "/t/.";
    TH, "TH", "θ",  Consonant(Dental), "/θ/ as in *th*eta.";
    UH, "UH", "ʊ",  Vowel(Back), "/ʊ/ as in h*oo*d.";
    UW, "UW", "u",  Vowel(Back), "/u/ as in t*wo*.";
    V,  "V",  "v",  Consonant(Labiodental), "/v/.";
    W,  "W",  "w",  Consonant(Bilabial), "/w/ (labial-velar, filed as bilabial).";
    Y,  "Y",  "j",  Consonant(Palatal), "/j/ as in *y*ield (the paper's /j/).";
    Z,  "Z",  "z",  Consonant(Alveolar), "/z/.";
    ZH, "ZH", "ʒ",  Consonant(PalatoAlveolar), "/ʒ/ as in sei*z*ure.";
}

impl Phoneme {
    /// Whether this is a vowel (a syllable nucleus).
    #[must_use]
    pub fn is_vowel(self) -> bool {
        matches!(self.manner(), Manner::Vowel(_))
    }

    /// The consonant's place, `None` for vowels.
    #[must_use]
    pub fn place(self) -> Option<Place> {
        match self.manner() {
            Manner::Consonant(p) => Some(p),
            Manner::Vowel(_) => None,
        }
    }

    /// Tongue visibility by Tables 1 and 2 (see the module docs for the
    /// phonemes the paper does not list).
    #[must_use]
    pub fn visibility(self) -> Visibility {
        match self.manner() {
            Manner::Consonant(p) => p.visibility(),
            Manner::Vowel(VowelKind::FrontOpen) => Visibility::Visible,
            Manner::Vowel(VowelKind::FrontClose | VowelKind::Back) => Visibility::Hidden,
        }
    }

    /// Parses an ARPAbet symbol, case-insensitive, with an optional stress
    /// digit (`AY1`, `t`, `ah0`). Returns `None` for anything else
    /// (silence markers included; see [`is_silence_label`]).
    #[must_use]
    pub fn from_arpabet(s: &str) -> Option<Phoneme> {
        let s = s.trim();
        let s = s.strip_suffix(['0', '1', '2']).unwrap_or(s);
        if s.is_empty() || s.len() > 2 {
            return None;
        }
        Phoneme::ALL
            .iter()
            .copied()
            .find(|p| p.arpabet().eq_ignore_ascii_case(s))
    }
}

impl fmt::Display for Phoneme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.arpabet())
    }
}

/// Labels that aligners and lip-sync tools use for silence or non-speech
/// (`""`, `sil`, `sp`, `spn`, `SIL`, `NSN` noise, `<eps>`, `#`, `_`, `-`,
/// Papagayo's `rest`, Rhubarb's `X`).
#[must_use]
pub fn is_silence_label(s: &str) -> bool {
    let s = s.trim();
    s.is_empty()
        || [
            "sil", "sp", "spn", "nsn", "<eps>", "<sil>", "#", "_", "-", "rest", "pau", "noise",
        ]
        .iter()
        .any(|m| s.eq_ignore_ascii_case(m))
}

/// Spellings accepted in the paper's sentence text, longest first: the
/// paper writes syllables in a loose IPA-like romanisation (`ai`, `te`,
/// `je`, `lou`, `the` for /θe/). `j` and `y` are the palatal /j/ as in the
/// paper's `je` (yellow); IPA symbols are accepted as well.
const ROMAN: &[(&str, &[Phoneme])] = {
    use Phoneme::*;
    &[
        ("tʃ", &[CH]),
        ("dʒ", &[JH]),
        ("aɪ", &[AY]),
        ("aʊ", &[AW]),
        ("ɔɪ", &[OY]),
        ("oʊ", &[OW]),
        ("eɪ", &[EY]),
        ("th", &[TH]),
        ("dh", &[DH]),
        ("sh", &[SH]),
        ("zh", &[ZH]),
        ("ch", &[CH]),
        ("jh", &[JH]),
        ("ng", &[NG]),
        ("ai", &[AY]),
        ("au", &[AW]),
        ("ei", &[EY]),
        ("oi", &[OY]),
        ("ou", &[OW]),
        ("ae", &[AE]),
        ("θ", &[TH]),
        ("ð", &[DH]),
        ("ʃ", &[SH]),
        ("ʒ", &[ZH]),
        ("ŋ", &[NG]),
        ("æ", &[AE]),
        ("ɑ", &[AA]),
        ("ɔ", &[AO]),
        ("ə", &[AH]),
        ("ʌ", &[AH]),
        ("ɪ", &[IH]),
        ("ʊ", &[UH]),
        ("ɛ", &[EH]),
        ("ɝ", &[ER]),
        ("ɚ", &[ER]),
        ("ɡ", &[G]),
        ("a", &[AA]),
        ("e", &[EH]),
        ("i", &[IY]),
        ("o", &[AO]),
        ("u", &[UW]),
        ("p", &[P]),
        ("b", &[B]),
        ("t", &[T]),
        ("d", &[D]),
        ("k", &[K]),
        ("c", &[K]),
        ("q", &[K]),
        ("g", &[G]),
        ("f", &[F]),
        ("v", &[V]),
        ("s", &[S]),
        ("z", &[Z]),
        ("h", &[HH]),
        ("m", &[M]),
        ("n", &[N]),
        ("l", &[L]),
        ("r", &[R]),
        ("j", &[Y]),
        ("y", &[Y]),
        ("w", &[W]),
        ("x", &[K, S]),
    ]
};

/// Parses one syllable as the paper's sentence text writes it.
///
/// Two spellings are accepted:
/// - ARPAbet symbols separated by spaces, `-` or `.` (`T EH`, `t-eh`,
///   `Y EH1`), when every part is an ARPAbet symbol;
/// - the paper's romanisation (`te`, `ai`, `jelou`, `the` = /θe/, `nd`),
///   read longest spelling first with the table in this module.
///
/// Returns the phonemes, or the first character that could not be read.
pub fn parse_syllable_spelling(s: &str) -> Result<Vec<Phoneme>, String> {
    let s = s.trim();
    let parts: Vec<&str> = s
        .split([' ', '-', '.', '\t'])
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() > 1 || s.chars().any(|c| c.is_ascii_digit()) {
        let arpa: Option<Vec<Phoneme>> = parts.iter().map(|p| Phoneme::from_arpabet(p)).collect();
        if let Some(v) = arpa {
            return Ok(v);
        }
    }
    let lower = s.to_lowercase();
    let mut rest = lower.as_str();
    let mut out = Vec::new();
    'outer: while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix([' ', '-', '.', '/', '\t', 'ː', '\'']) {
            rest = r;
            continue;
        }
        for (spelling, ph) in ROMAN {
            if let Some(r) = rest.strip_prefix(spelling) {
                out.extend_from_slice(ph);
                rest = r;
                continue 'outer;
            }
        }
        // Unknown character: report it (safe, rest is non-empty).
        let c = rest.chars().next().unwrap_or('?');
        return Err(format!("'{c}'"));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inventory_has_39_arpabet_phonemes_with_unique_names() {
        assert_eq!(Phoneme::ALL.len(), 39);
        let mut names: Vec<_> = Phoneme::ALL.iter().map(|p| p.arpabet()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), 39);
        for p in Phoneme::ALL {
            assert_eq!(Phoneme::from_arpabet(p.arpabet()), Some(*p));
        }
        assert_eq!(Phoneme::ALL.iter().filter(|p| p.is_vowel()).count(), 15);
    }

    #[test]
    fn tables_1_and_2_states() {
        use Phoneme::*;
        use Visibility::*;
        for (p, v) in [
            (EH, Visible),
            (AE, Visible),
            (IY, Hidden),
            (AA, Hidden),
            (UW, Hidden),
            (P, Hidden),
            (B, Hidden),
            (F, Hidden),
            (V, Hidden),
            (TH, Visible),
            (T, Visible),
            (D, Visible),
            (R, Visible),
            (Y, Visible),
            (K, Hidden),
            (G, Hidden),
            (HH, Hidden),
            // added ones
            (N, Visible),
            (S, Visible),
            (Z, Visible),
            (L, Visible),
            (SH, Visible),
            (ZH, Visible),
            (CH, Visible),
            (JH, Visible),
            (DH, Visible),
            (M, Hidden),
            (W, Hidden),
            (NG, Hidden),
        ] {
            assert_eq!(p.visibility(), v, "{p}");
        }
    }

    #[test]
    fn arpabet_with_stress_and_case() {
        assert_eq!(Phoneme::from_arpabet("AY1"), Some(Phoneme::AY));
        assert_eq!(Phoneme::from_arpabet("ah0"), Some(Phoneme::AH));
        assert_eq!(Phoneme::from_arpabet("sil"), None);
        assert_eq!(Phoneme::from_arpabet("X"), None);
        assert_eq!(Phoneme::from_arpabet(""), None);
    }

    #[test]
    fn romanised_syllables_of_the_paper() {
        use Phoneme::*;
        let p = |s| parse_syllable_spelling(s).unwrap();
        assert_eq!(p("ai"), vec![AY]);
        assert_eq!(p("te"), vec![T, EH]);
        assert_eq!(p("ik"), vec![IY, K]);
        assert_eq!(p("je"), vec![Y, EH]);
        assert_eq!(p("lou"), vec![L, OW]);
        assert_eq!(p("buk"), vec![B, UW, K]);
        assert_eq!(p("nd"), vec![N, D]);
        assert_eq!(p("the"), vec![TH, EH]);
        assert_eq!(p("θe"), vec![TH, EH]);
        assert_eq!(p("T EH1"), vec![T, EH]);
        assert!(parse_syllable_spelling("t%").is_err());
    }
}
