//! The acoustic model's structure, read as plain data: which senones
//! (tied HMM states) each context-dependent phone uses, its transition
//! matrix, and a phone bigram for recognition without a transcript.
//!
//! The model definition (`mdef`) is written out by PocketSphinx in its text
//! form and parsed here, so nothing depends on the layout of PocketSphinx's
//! C structures. The transition matrices are read from the model's
//! `transition_matrices` file (Sphinx-3 binary, counts normalised per row).

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};

/// Emitting states per phone HMM in the US English model.
pub const STATES: usize = 3;

/// Where a phone sits in its word, as the model distinguishes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WordPosition {
    /// First phone of a longer word.
    Begin,
    /// Inside a word.
    Internal,
    /// Last phone of a longer word.
    End,
    /// A one-phone word.
    Single,
}

impl WordPosition {
    fn from_code(c: &str) -> Option<Self> {
        Some(match c {
            "b" => WordPosition::Begin,
            "i" => WordPosition::Internal,
            "e" => WordPosition::End,
            "s" => WordPosition::Single,
            _ => return None,
        })
    }

    /// The position of phone `k` of a word of `n` phones.
    #[must_use]
    pub fn of(k: usize, n: usize) -> Self {
        match (k, n) {
            (_, 1) => WordPosition::Single,
            (0, _) => WordPosition::Begin,
            (k, n) if k + 1 == n => WordPosition::End,
            _ => WordPosition::Internal,
        }
    }
}

/// The senones and transition matrix of one phone model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhoneModel {
    /// Senone of each emitting state.
    pub senones: [u16; STATES],
    /// Transition matrix index.
    pub tmat: u16,
}

/// The parsed model definition.
#[derive(Debug, Clone, Default)]
pub struct ModelDef {
    /// Base (context-independent) phone names, in the model's order.
    pub bases: Vec<String>,
    /// Base phone index by name.
    base_ids: HashMap<String, u16>,
    /// Context-independent models, by base index.
    pub ci: Vec<PhoneModel>,
    /// Triphones: (base, left, right, position) -> model.
    tri: HashMap<(u16, u16, u16, WordPosition), PhoneModel>,
    /// Number of senones.
    pub n_senones: usize,
    /// Transition log-probabilities: `tmat[t][from][to]`, `to == STATES`
    /// being the exit; `f32::NEG_INFINITY` where there is no transition.
    pub tmat: Vec<[[f32; STATES + 1]; STATES]>,
}

fn bad(path: &Path, line: usize, what: impl Into<String>) -> Error {
    Error::TimingParse {
        path: path.to_path_buf(),
        line,
        what: what.into(),
        expected: "a PocketSphinx model definition in text form".into(),
    }
}

impl ModelDef {
    /// Parses the text form of a model definition.
    pub fn parse(text: &str, path: &Path) -> Result<ModelDef> {
        let mut bases = Vec::new();
        let mut base_ids = HashMap::new();
        let mut ci = Vec::new();
        let mut tri = HashMap::new();
        let mut n_senones = 0usize;
        let mut n_base = None;
        for (i, line) in text.lines().enumerate() {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.is_empty() || f[0].starts_with('#') {
                continue;
            }
            if f.len() == 2 {
                if f[1] == "n_base" {
                    n_base = f[0].parse::<usize>().ok();
                } else if f[1] == "n_tied_state" {
                    n_senones = f[0]
                        .parse()
                        .map_err(|_| bad(path, i + 1, line.to_string()))?;
                }
                continue;
            }
            if f.len() < 7 + STATES {
                continue;
            }
            let tmat: u16 = f[5].parse().map_err(|_| bad(path, i + 1, line))?;
            let mut senones = [0u16; STATES];
            for (k, s) in senones.iter_mut().enumerate() {
                *s = f[6 + k].parse().map_err(|_| bad(path, i + 1, line))?;
            }
            let model = PhoneModel { senones, tmat };
            if f[1] == "-" {
                let id = bases.len() as u16;
                base_ids.insert(f[0].to_string(), id);
                bases.push(f[0].to_string());
                ci.push(model);
            } else {
                let id = |s: &str| {
                    base_ids
                        .get(s)
                        .copied()
                        .ok_or_else(|| bad(path, i + 1, format!("unknown phone {s}")))
                };
                let pos = WordPosition::from_code(f[3])
                    .ok_or_else(|| bad(path, i + 1, format!("word position {}", f[3])))?;
                tri.insert((id(f[0])?, id(f[1])?, id(f[2])?, pos), model);
            }
        }
        if n_base != Some(bases.len()) || n_senones == 0 {
            return Err(bad(path, 1, "header counts do not match the phones"));
        }
        Ok(ModelDef {
            bases,
            base_ids,
            ci,
            tri,
            n_senones,
            tmat: Vec::new(),
        })
    }

    /// Index of a base phone (`AA`, `SIL`).
    #[must_use]
    pub fn base(&self, name: &str) -> Option<u16> {
        self.base_ids.get(name).copied()
    }

    /// The model of `base` between `left` and `right` at `pos`: the
    /// triphone when the model has it (at that position, else at any),
    /// else the context-independent phone.
    #[must_use]
    pub fn phone(&self, base: u16, left: u16, right: u16, pos: WordPosition) -> PhoneModel {
        use WordPosition::*;
        if let Some(m) = self.tri.get(&(base, left, right, pos)) {
            return *m;
        }
        for p in [Internal, Begin, End, Single] {
            if let Some(m) = self.tri.get(&(base, left, right, p)) {
                return *m;
            }
        }
        self.ci[base as usize]
    }

    /// Reads the transition matrices (Sphinx-3 binary float file).
    pub fn read_tmat(&mut self, path: &Path) -> Result<()> {
        let bytes = std::fs::read(path).map_err(|e| Error::io("reading", path, e))?;
        let err = |what: &str| bad(path, 1, format!("transition matrices: {what}"));
        let end = bytes
            .windows(7)
            .position(|w| w == b"endhdr\n")
            .ok_or_else(|| err("no header end"))?
            + 7;
        let word = |k: usize| -> Result<u32> {
            let at = end + 4 * k;
            bytes
                .get(at..at + 4)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .ok_or_else(|| err("truncated"))
        };
        if word(0)? != 0x1122_3344 {
            return Err(err("not little-endian"));
        }
        let (n, from, to, total) = (
            word(1)? as usize,
            word(2)? as usize,
            word(3)? as usize,
            word(4)? as usize,
        );
        if from != STATES || to != STATES + 1 || total != n * from * to {
            return Err(err("not 3-state left-to-right matrices"));
        }
        let mut out = Vec::with_capacity(n);
        for t in 0..n {
            let mut m = [[f32::NEG_INFINITY; STATES + 1]; STATES];
            for (i, row) in m.iter_mut().enumerate() {
                let vals: Vec<f32> = (0..to)
                    .map(|j| word(5 + (t * from + i) * to + j).map(f32::from_bits))
                    .collect::<Result<_>>()?;
                let sum: f32 = vals.iter().filter(|v| v.is_finite() && **v > 0.0).sum();
                for (j, v) in vals.iter().enumerate() {
                    if *v > 0.0 && sum > 0.0 {
                        row[j] = (v / sum).ln();
                    }
                }
            }
            out.push(m);
        }
        self.tmat = out;
        Ok(())
    }

    /// Transition matrix `t`, or a generic left-to-right one.
    #[must_use]
    pub fn transitions(&self, t: u16) -> [[f32; STATES + 1]; STATES] {
        self.tmat.get(t as usize).copied().unwrap_or({
            let (s, a) = (0.6f32.ln(), 0.4f32.ln());
            let n = f32::NEG_INFINITY;
            [[s, a, n, n], [n, s, a, n], [n, n, s, a]]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "0.3\n3 n_base\n1 n_tri\n12 n_state_map\n9 n_tied_state\n9 n_tied_ci_state\n3 n_tied_tmat\n#\n\
SIL - - - filler 0 0 1 2 N\nAA - - - n/a 1 3 4 5 N\nT - - - n/a 2 6 7 8 N\nAA T T i n/a 1 3 4 8 N\n";

    #[test]
    fn parses_phones_and_falls_back_to_context_independent() {
        let m = ModelDef::parse(TEXT, Path::new("mdef")).unwrap();
        let (sil, aa, t) = (
            m.base("SIL").unwrap(),
            m.base("AA").unwrap(),
            m.base("T").unwrap(),
        );
        assert_eq!(m.n_senones, 9);
        assert_eq!(m.phone(aa, t, t, WordPosition::Internal).senones, [3, 4, 8]);
        assert_eq!(m.phone(aa, t, t, WordPosition::Begin).senones, [3, 4, 8]);
        assert_eq!(m.phone(aa, sil, t, WordPosition::Begin).senones, [3, 4, 5]);
        assert_eq!(WordPosition::of(0, 1), WordPosition::Single);
        assert_eq!(WordPosition::of(2, 3), WordPosition::End);
    }
}
