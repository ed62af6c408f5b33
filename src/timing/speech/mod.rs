//! Timing from the speech itself: phones (and words, given a transcript)
//! with their times, found in the audio.
//!
//! # Design
//!
//! PocketSphinx's US English acoustic model ([`acoustic`], through
//! hand-written bindings in `ffi`) scores every 10 ms frame; the search is
//! the crate's own Viterbi ([`viterbi`]), for two reasons measured on the
//! references in `../shared/data/speech`: PocketSphinx's forced alignment
//! fails outright on some clips and places phones poorly where it
//! succeeds, and its phone loop is weak.
//!
//! - **With a transcript** ([`Engine::align`]): forced alignment of the
//!   transcript's words through a graph of context-dependent phones, every
//!   CMUdict pronunciation of a word as an alternative, optional silence
//!   between words. Words CMUdict lacks are spelled by rules ([`g2p`]) and
//!   named in a warning. The audio is also recognised without the
//!   transcript; where the aligned words score far worse than the free
//!   phones for a stretch, the transcript does not match the speech there:
//!   that stretch takes the recognised phones, and a warning names its
//!   words and times. Nothing fails outright on a wrong transcript.
//!   Where the alignment calls loud speech silence beside a word squeezed
//!   into its shortest durations, it runs again with silence ruled out
//!   there (`speech_in_silence`); and the speech of the result begins a
//!   little earlier and ends a little later into its silences
//!   (`speech_widened`), where the silence model takes in weak onsets.
//! - **Without a transcript** ([`Engine::recognise`]): a loop over every
//!   phone with the model's phone bigram (`en-us-phone.lm.bin`).
//!
//! The result, [`SpeechTiming`], is in 10 ms frames; [`SpeechTiming::timeline`]
//! turns it into the [`Timeline`] every later stage reads, and [`write`]
//! writes it as a Praat TextGrid or JSON. [`score`] measures it against
//! reference alignments.

pub mod acoustic;
mod ffi;
pub mod g2p;
pub mod model;
pub mod score;
pub mod viterbi;
pub mod write;

use std::path::Path;

use acoustic::{AcousticModel, SenoneScores};
use model::{WordPosition, STATES};
use viterbi::{Graph, Node, Search, START};

use super::{timeline_from_phones, Format, PhoneSpan, Timeline};
use crate::error::{Error, Result};
use crate::phonetics::Phoneme;

/// Frames per second of [`SpeechTiming`] (10 ms frames).
pub const FRAMES_PER_SECOND: f64 = 100.0;

/// A phone with its span in 10 ms frames (`start..end`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PhoneInterval {
    /// The phone, `None` for silence.
    pub phone: Option<Phoneme>,
    /// First frame.
    pub start: u32,
    /// One past the last frame.
    pub end: u32,
    /// Index into [`SpeechTiming::words`], when the phone belongs to a word.
    pub word: Option<usize>,
}

/// A word with its span in 10 ms frames.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct WordInterval {
    /// The word as the transcript wrote it.
    pub word: String,
    /// First frame.
    pub start: u32,
    /// One past the last frame.
    pub end: u32,
}

/// How a [`SpeechTiming`] was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Forced alignment of a transcript.
    Aligned,
    /// Phone recognition.
    Recognised,
}

/// Phones (and words) found in an utterance.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeechTiming {
    /// Length of the audio in 10 ms frames.
    pub frames: u32,
    /// Phones and silences in order, covering `0..frames` without gaps.
    pub phones: Vec<PhoneInterval>,
    /// The transcript's words that were placed (empty when recognised).
    pub words: Vec<WordInterval>,
    /// How it was made.
    pub mode: Mode,
    /// Soft problems: words spelled by rule, stretches where the
    /// transcript did not match, an empty recording.
    pub warnings: Vec<String>,
}

impl SpeechTiming {
    /// Seconds of audio.
    #[must_use]
    pub fn seconds(&self) -> f64 {
        f64::from(self.frames) / FRAMES_PER_SECOND
    }

    /// The phone of every 10 ms frame.
    #[must_use]
    pub fn frame_phones(&self) -> Vec<Option<Phoneme>> {
        let mut out = vec![None; self.frames as usize];
        for p in &self.phones {
            for f in p.start..p.end.min(self.frames) {
                out[f as usize] = p.phone;
            }
        }
        out
    }

    /// Whether any phone (not silence) was found.
    #[must_use]
    pub fn has_speech(&self) -> bool {
        self.phones.iter().any(|p| p.phone.is_some())
    }

    /// The [`Timeline`] for a video at `fps`, syllabified within words
    /// (or within stretches between silences when recognised); `source`
    /// names the audio in messages.
    #[must_use]
    pub fn timeline(&self, fps: f64, source: &Path) -> Timeline {
        let scale = fps / FRAMES_PER_SECOND;
        let spans: Vec<PhoneSpan> = self
            .phones
            .iter()
            .map(|p| PhoneSpan {
                phone: p.phone,
                start: f64::from(p.start) * scale,
                end: f64::from(p.end) * scale,
                word: p.word,
            })
            .collect();
        timeline_from_phones(&spans, fps, source, Format::Speech, self.warnings.clone())
    }
}

/// A transcript: the words spoken, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Transcript {
    /// The words, punctuation stripped.
    pub words: Vec<String>,
}

impl Transcript {
    /// Splits `text` into words (whitespace; punctuation other than an
    /// apostrophe inside a word is dropped). Refuses a transcript without
    /// words; `source` names it in the message.
    pub fn parse(text: &str, source: &str) -> Result<Transcript> {
        let words: Vec<String> = text
            .split(|c: char| c.is_whitespace() || c == '-' || c == '—')
            .map(|w| {
                w.trim_matches(|c: char| !c.is_alphanumeric())
                    .chars()
                    .filter(|c| c.is_alphanumeric() || *c == '\'')
                    .collect::<String>()
            })
            .filter(|w| !w.is_empty())
            .collect();
        if words.is_empty() {
            return Err(Error::Invalid {
                what: "transcript",
                value: format!("{source} (no words)"),
                expected: "the words spoken, e.g. \"I take a yellow book and\"".into(),
            });
        }
        Ok(Transcript { words })
    }

    /// A transcript from `arg`: the text of the file it names if it names
    /// one, else `arg` itself.
    pub fn from_arg(arg: &str) -> Result<Transcript> {
        let p = Path::new(arg);
        if p.is_file() {
            let bytes = std::fs::read(p).map_err(|e| Error::io("reading", p, e))?;
            let text = super::decode_text(&bytes, p)?;
            return Transcript::parse(&text, &p.display().to_string());
        }
        Transcript::parse(arg, "the transcript given")
    }
}

/// Search settings of the [`Engine`], tuned on the references in
/// `../shared/data/speech` and `talking/sty_*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineSettings {
    /// Beam of the forced alignment, nats.
    pub align_beam: f32,
    /// Weight of the acoustic scores against transitions.
    pub acoustic_scale: f32,
    /// Log-probability of an optional silence between words.
    pub silence_lp: f32,
    /// Weight of the phone bigram in recognition.
    pub bigram_weight: f32,
    /// Log-probability added for every recognised phone (negative: fewer,
    /// longer phones).
    pub phone_insertion: f32,
    /// A word whose aligned frames cost this many nats per frame more than
    /// the recognised phones' does not match the speech.
    pub mismatch_nats: f32,
    /// A stretch the alignment calls silence but the recognition finds
    /// phones in, that costs this many nats per frame more than those
    /// phones, is speech (`speech_in_silence`).
    pub silence_mismatch_nats: f32,
    /// Frames (10 ms) every time is moved later by: the model's HMM paths
    /// put phone boundaries about 25 ms before where the reference
    /// aligners put them (measured by shifting: agreement peaks at 2-3
    /// frames on every reference clip).
    pub delay_frames: u32,
    /// Frames a forced alignment's speech is begun earlier after a
    /// silence (`speech_widened`).
    pub onset_frames: u32,
    /// Frames a forced alignment's speech is ended later before a silence.
    pub offset_frames: u32,
}

impl Default for EngineSettings {
    fn default() -> Self {
        EngineSettings {
            align_beam: 200.0,
            acoustic_scale: 1.0,
            silence_lp: -2.0,
            bigram_weight: 0.5,
            phone_insertion: 2.0,
            mismatch_nats: 6.0,
            silence_mismatch_nats: 3.0,
            delay_frames: 3,
            onset_frames: 3,
            offset_frames: 2,
        }
    }
}

/// What a graph unit stands for.
#[derive(Debug, Clone, Copy)]
struct Unit {
    phone: Option<Phoneme>,
    word: Option<usize>,
}

/// The speech engine: the acoustic model, the phone bigram and settings.
#[derive(Debug)]
pub struct Engine {
    model: AcousticModel,
    bigram: Vec<Vec<f32>>,
    /// The search settings.
    pub settings: EngineSettings,
}

/// Progress callback: (frames scored, total frames).
pub type Progress<'a> = &'a mut dyn FnMut(usize, usize);

impl Engine {
    /// Loads the model from [`AcousticModel::default_dir`].
    pub fn new() -> Result<Engine> {
        Engine::with_model_dir(&AcousticModel::default_dir())
    }

    /// Loads the model from `dir`.
    pub fn with_model_dir(dir: &Path) -> Result<Engine> {
        let model = AcousticModel::load(dir)?;
        let bigram = model.phone_bigram()?;
        Ok(Engine {
            model,
            bigram,
            settings: EngineSettings::default(),
        })
    }

    fn base_of(&self, p: Option<Phoneme>) -> u16 {
        let sil = self.model.def.base("SIL").unwrap_or(0);
        p.and_then(|p| self.model.def.base(p.arpabet()))
            .unwrap_or(sil)
    }

    /// Adds one phone HMM entered from `entries`; returns its exits.
    fn add_hmm(
        &self,
        g: &mut Graph,
        units: &mut Vec<Unit>,
        unit: Unit,
        model: model::PhoneModel,
        entries: &[(u32, f32)],
    ) -> Vec<(u32, f32)> {
        let u = units.len() as u32;
        units.push(unit);
        let tm = self.model.def.transitions(model.tmat);
        let first = g.nodes.len() as u32;
        #[allow(clippy::needless_range_loop)] // states index rows and columns of tm
        for s in 0..STATES {
            let mut preds = Vec::new();
            if s == 0 {
                preds.extend_from_slice(entries);
            }
            for (from, row) in tm.iter().enumerate().take(s) {
                let lp = row[s];
                if lp.is_finite() {
                    preds.push((first + from as u32, lp));
                }
            }
            g.nodes.push(Node {
                column: u32::from(model.senones[s]),
                self_lp: tm[s][s],
                preds,
                unit: u,
            });
        }
        (0..STATES)
            .filter(|&s| tm[s][STATES].is_finite())
            .map(|s| (first + s as u32, tm[s][STATES]))
            .collect()
    }

    fn silence_model(&self) -> model::PhoneModel {
        self.model.def.ci[self.base_of(None) as usize]
    }

    /// The phone loop; units are base phone indices.
    fn loop_graph(&self) -> (Graph, Vec<Unit>) {
        let def = &self.model.def;
        let n = def.bases.len();
        let sil = self.base_of(None) as usize;
        let mut g = Graph {
            looped: true,
            ..Graph::default()
        };
        let mut units = Vec::new();
        let mut exits = Vec::new();
        for b in 0..n {
            let phone = Phoneme::from_arpabet(&def.bases[b]);
            let _ = self.add_hmm(
                &mut g,
                &mut units,
                Unit { phone, word: None },
                def.ci[b],
                &[],
            );
            let tm = def.transitions(def.ci[b].tmat);
            exits.push(
                (0..STATES)
                    .filter(|&s| tm[s][STATES].is_finite())
                    .map(|s| ((b * STATES + s) as u32, tm[s][STATES]))
                    .collect::<Vec<_>>(),
            );
        }
        let lm = |i: usize, j: usize| {
            let row = if def.bases[i].starts_with('+') {
                sil
            } else {
                i
            };
            let col = if def.bases[j].starts_with('+') {
                sil
            } else {
                j
            };
            self.bigram[row][col]
        };
        let (w, pip) = (self.settings.bigram_weight, self.settings.phone_insertion);
        for j in 0..n {
            let entry = (j * STATES) as u32;
            let preds = &mut g.nodes[entry as usize].preds;
            preds.push((START, w * lm(sil, j) + pip));
            for (i, ex) in exits.iter().enumerate() {
                for &(node, lp) in ex {
                    preds.push((node, lp + w * lm(i, j) + pip));
                }
            }
        }
        for (i, ex) in exits.iter().enumerate() {
            for &(node, lp) in ex {
                g.finals.push((node, lp + w * lm(i, sil)));
            }
        }
        (g, units)
    }

    fn ci_senones(&self) -> Vec<u16> {
        self.model.def.ci.iter().flat_map(|m| m.senones).collect()
    }

    fn score(
        &mut self,
        audio: &[i16],
        senones: &[u16],
        progress: Progress,
    ) -> Result<SenoneScores> {
        self.model.score(audio, senones, progress)
    }

    fn column_graph(g: &mut Graph, scores: &SenoneScores) {
        for n in &mut g.nodes {
            n.column = scores.column(n.column as u16).unwrap_or(0);
        }
    }

    fn intervals(units: &[Unit], path: &[u32]) -> Vec<PhoneInterval> {
        let mut out: Vec<PhoneInterval> = Vec::new();
        let mut last_unit = u32::MAX;
        for (t, &u) in path.iter().enumerate() {
            let unit = units[u as usize];
            let t = t as u32;
            match out.last_mut() {
                Some(p) if u == last_unit || (p.phone.is_none() && unit.phone.is_none()) => {
                    p.end = t + 1;
                    if p.word.is_none() {
                        p.word = unit.word;
                    }
                }
                _ => out.push(PhoneInterval {
                    phone: unit.phone,
                    start: t,
                    end: t + 1,
                    word: unit.word,
                }),
            }
            last_unit = u;
        }
        out
    }

    /// Phone recognition of `audio` (16 kHz mono).
    pub fn recognise(&mut self, audio: &[i16], progress: Progress) -> Result<SpeechTiming> {
        let senones = self.ci_senones();
        let scores = self.score(audio, &senones, progress)?;
        let (timing, _) = self.recognise_scored(&scores);
        let mut timing = delayed(timing, self.settings.delay_frames);
        if !timing.has_speech() {
            timing
                .warnings
                .push("no speech was found in the audio (silence only)".into());
        }
        Ok(timing)
    }

    /// Recognition on scored frames, with the cost of every frame on the
    /// recognised path.
    fn recognise_scored(&self, scores: &SenoneScores) -> (SpeechTiming, Vec<f32>) {
        let (mut g, units) = self.loop_graph();
        Self::column_graph(&mut g, scores);
        let search = Search {
            beam: f32::INFINITY,
            acoustic_scale: self.settings.acoustic_scale,
        };
        let frames = scores.frames as u32;
        let Some(path) = viterbi::best_path(&g, scores, search) else {
            let timing = SpeechTiming {
                frames,
                phones: vec![],
                words: vec![],
                mode: Mode::Recognised,
                warnings: vec!["the audio is too short to hold speech".into()],
            };
            return (timing, vec![0.0; scores.frames]);
        };
        let mut phones = Self::intervals(&units, &path.units);
        for p in &mut phones {
            p.word = None;
        }
        let timing = SpeechTiming {
            frames,
            phones,
            words: vec![],
            mode: Mode::Recognised,
            warnings: vec![],
        };
        (timing, path.frame_cost)
    }

    /// Forced alignment of `transcript` to `audio` (16 kHz mono), with
    /// recognition where it does not match (module docs).
    pub fn align(
        &mut self,
        audio: &[i16],
        transcript: &Transcript,
        progress: Progress,
    ) -> Result<SpeechTiming> {
        let mut warnings = Vec::new();
        // Pronunciations.
        let mut prons: Vec<Vec<Vec<Phoneme>>> = Vec::new();
        let mut spelled = Vec::new();
        for w in &transcript.words {
            let mut p = super::cmudict::lookup_all(w)?;
            if p.is_empty() {
                let s = g2p::spell(w);
                if !s.is_empty() {
                    spelled.push(format!(
                        "{w} ({})",
                        s.iter().map(|p| p.arpabet()).collect::<Vec<_>>().join(" ")
                    ));
                    p.push(s);
                }
            }
            prons.push(p);
        }
        if !spelled.is_empty() {
            warnings.push(format!(
                "{} word(s) not in CMUdict, pronounced by spelling rules: {}",
                spelled.len(),
                spelled.join(", ")
            ));
        }
        // The graph.
        let def = &self.model.def;
        let sil_base = self.base_of(None);
        let mut g = Graph::default();
        let mut units = Vec::new();
        let sil_unit = Unit {
            phone: None,
            word: None,
        };
        let sil_model = self.silence_model();
        let start = [(START, 0.0)];
        let lead = self.add_hmm(&mut g, &mut units, sil_unit, sil_model, &start);
        let mut exits: Vec<(u32, f32)> = start.to_vec();
        exits.extend(lead.iter().map(|&(n, lp)| (n, lp)));
        let placed: Vec<usize> = (0..prons.len()).filter(|&k| !prons[k].is_empty()).collect();
        let edge_phone = |k: Option<&usize>, last: bool| -> u16 {
            k.and_then(|&k| prons[k].first())
                .and_then(|p| if last { p.last() } else { p.first() })
                .map_or(sil_base, |p| self.base_of(Some(*p)))
        };
        for (pi, &k) in placed.iter().enumerate() {
            let left = if pi == 0 {
                sil_base
            } else {
                edge_phone(placed.get(pi - 1), true)
            };
            let right = edge_phone(placed.get(pi + 1), false);
            let mut word_exits = Vec::new();
            for pron in &prons[k] {
                let mut ent = exits.clone();
                for (i, &p) in pron.iter().enumerate() {
                    let l = if i == 0 {
                        left
                    } else {
                        self.base_of(Some(pron[i - 1]))
                    };
                    let r = if i + 1 == pron.len() {
                        right
                    } else {
                        self.base_of(Some(pron[i + 1]))
                    };
                    let m = def.phone(self.base_of(Some(p)), l, r, WordPosition::of(i, pron.len()));
                    let unit = Unit {
                        phone: Some(p),
                        word: Some(k),
                    };
                    ent = self.add_hmm(&mut g, &mut units, unit, m, &ent);
                }
                word_exits.extend(ent);
            }
            let sil_entries: Vec<(u32, f32)> = word_exits
                .iter()
                .map(|&(n, lp)| (n, lp + self.settings.silence_lp))
                .collect();
            let sil = self.add_hmm(&mut g, &mut units, sil_unit, sil_model, &sil_entries);
            exits = word_exits;
            exits.extend(sil);
        }
        g.finals = exits.iter().filter(|(n, _)| *n != START).copied().collect();
        // Score once for both searches.
        let mut senones: Vec<u16> = g.nodes.iter().map(|n| n.column as u16).collect();
        senones.extend(self.ci_senones());
        senones.sort_unstable();
        senones.dedup();
        let scores = self.score(audio, &senones, progress)?;
        let (recognised, rec_cost) = self.recognise_scored(&scores);
        let frames = scores.frames as u32;
        Self::column_graph(&mut g, &scores);
        let search = Search {
            beam: self.settings.align_beam,
            acoustic_scale: self.settings.acoustic_scale,
        };
        let mut scores = scores;
        let mut path = viterbi::best_path(&g, &scores, search);
        let rec_phones = recognised.frame_phones();
        let speech = path.as_ref().map_or_else(Vec::new, |p| {
            speech_in_silence(
                &units,
                p,
                &rec_phones,
                &rec_cost,
                &frame_loudness(audio, scores.frames),
                self.settings.silence_mismatch_nats,
            )
        });
        if !speech.is_empty() {
            // Once more, with silence ruled out where it was speech.
            let columns: Vec<u32> = sil_model
                .senones
                .iter()
                .filter_map(|&s| scores.column(s))
                .collect();
            for r in &speech {
                for t in r.clone() {
                    for &c in &columns {
                        scores.add_cost(t, c, SPEECH_NOT_SILENCE_NATS);
                    }
                }
            }
            path = viterbi::best_path(&g, &scores, search);
        }
        let Some(path) = path else {
            warnings.push("the audio is too short to hold the transcript".into());
            let timing = SpeechTiming {
                warnings,
                ..recognised
            };
            return Ok(delayed(timing, self.settings.delay_frames));
        };
        let mut phones = Self::intervals(&units, &path.units);
        // Words and their spans.
        let mut words: Vec<WordInterval> = Vec::new();
        let mut word_index = vec![None; transcript.words.len()];
        for p in &phones {
            if let Some(k) = p.word {
                match word_index[k] {
                    Some(w) => {
                        let wi: &mut WordInterval = &mut words[w];
                        wi.end = p.end;
                    }
                    None => {
                        word_index[k] = Some(words.len());
                        words.push(WordInterval {
                            word: transcript.words[k].clone(),
                            start: p.start,
                            end: p.end,
                        });
                    }
                }
            }
        }
        for p in &mut phones {
            p.word = p.word.and_then(|k| word_index[k]);
        }
        let missing: Vec<&str> = (0..transcript.words.len())
            .filter(|&k| word_index[k].is_none() && !prons[k].is_empty())
            .map(|k| transcript.words[k].as_str())
            .collect();
        if !path.complete || !missing.is_empty() {
            warnings.push(format!(
                "{} word(s) of the transcript could not be placed in the speech{}: the \
                 transcript is longer than the speech or does not match it",
                missing.len(),
                if missing.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", preview(&missing))
                }
            ));
        }
        // Mismatch: words much worse than the free phones.
        let mut bad = vec![false; words.len()];
        for (w, wi) in words.iter().enumerate() {
            let (s, e) = (wi.start as usize, (wi.end as usize).min(rec_cost.len()));
            // Too short to judge: a 30 ms word scores badly by chance.
            if e < s + MIN_JUDGED_FRAMES {
                continue;
            }
            let a: f32 = path.frame_cost[s..e].iter().sum();
            let r: f32 = rec_cost[s..e].iter().sum();
            bad[w] = (a - r) / (e - s) as f32 > self.settings.mismatch_nats;
        }
        if !path.complete {
            if let Some(b) = bad.last_mut() {
                *b = true;
            }
        }
        let mut w = 0;
        while w < words.len() {
            if !bad[w] {
                w += 1;
                continue;
            }
            let first = w;
            while w < words.len() && bad[w] {
                w += 1;
            }
            let (s, e) = (words[first].start, words[w - 1].end);
            let names: Vec<&str> = words[first..w].iter().map(|x| x.word.as_str()).collect();
            warnings.push(format!(
                "the transcript does not match the speech at {:.2}-{:.2} s ({}): phones recognised there instead",
                f64::from(s) / FRAMES_PER_SECOND,
                f64::from(e) / FRAMES_PER_SECOND,
                preview(&names)
            ));
            phones = splice(&phones, &recognised.phones, s, e);
        }
        if !phones.iter().any(|p| p.phone.is_some()) {
            warnings.push("no speech was found in the audio (silence only)".into());
        }
        let timing = SpeechTiming {
            frames,
            phones,
            words,
            mode: Mode::Aligned,
            warnings,
        };
        let timing = delayed(timing, self.settings.delay_frames);
        Ok(speech_widened(
            timing,
            self.settings.onset_frames,
            self.settings.offset_frames,
        ))
    }
}

/// `timing` with every stretch of speech begun `onset` frames earlier and
/// ended `offset` frames later, into the silences around it (a silence
/// keeps at least one frame); the words move with their phones.
///
/// The silence model takes in the weak first frames of a word and the
/// decay of its last: against the reference alignments, a forced
/// alignment's speech began about 4 frames late after a silence and ended
/// about 2 early before one (after the delay that puts the boundaries
/// between phones right, [`EngineSettings::delay_frames`]).
fn speech_widened(mut timing: SpeechTiming, onset: u32, offset: u32) -> SpeechTiming {
    let n = timing.phones.len();
    for i in 0..n {
        let p = &timing.phones[i];
        if p.phone.is_some() || p.end - p.start <= 1 {
            continue;
        }
        let room = p.end - p.start - 1;
        let early = if i + 1 < n { onset.min(room) } else { 0 };
        let late = if i > 0 { offset.min(room - early) } else { 0 };
        let (old_start, old_end) = (p.start, p.end);
        if early > 0 {
            timing.phones[i].end -= early;
            timing.phones[i + 1].start -= early;
            for w in &mut timing.words {
                if w.start == old_end {
                    w.start -= early;
                }
            }
        }
        if late > 0 {
            timing.phones[i].start += late;
            timing.phones[i - 1].end += late;
            for w in &mut timing.words {
                if w.end == old_start {
                    w.end += late;
                }
            }
        }
    }
    timing
}

/// `timing` with every time `d` frames later, within `0..frames`.
fn delayed(mut timing: SpeechTiming, d: u32) -> SpeechTiming {
    let n = timing.frames;
    let mv = |t: u32| if t == 0 { 0 } else { (t + d).min(n) };
    for p in &mut timing.phones {
        p.start = mv(p.start);
        p.end = if p.end >= n { n } else { mv(p.end) };
    }
    timing.phones.retain(|p| p.end > p.start);
    if let Some(first) = timing.phones.first_mut() {
        if first.start > 0 {
            first.start = 0;
        }
    }
    for w in &mut timing.words {
        w.start = mv(w.start);
        w.end = if w.end >= n { n } else { mv(w.end) };
    }
    timing
}

/// The first few items, quoted.
fn preview(items: &[&str]) -> String {
    let shown: Vec<String> = items.iter().take(8).map(|w| format!("'{w}'")).collect();
    if items.len() > 8 {
        format!("{} ... ({} in all)", shown.join(" "), items.len())
    } else {
        shown.join(" ")
    }
}

/// `phones` with frames `s..e` replaced by those of `other`.
fn splice(phones: &[PhoneInterval], other: &[PhoneInterval], s: u32, e: u32) -> Vec<PhoneInterval> {
    let mut out = Vec::new();
    let clip = |p: &PhoneInterval, lo: u32, hi: u32, word: bool| {
        let (a, b) = (p.start.max(lo), p.end.min(hi));
        (a < b).then_some(PhoneInterval {
            phone: p.phone,
            start: a,
            end: b,
            word: if word { p.word } else { None },
        })
    };
    out.extend(phones.iter().filter_map(|p| clip(p, 0, s, true)));
    out.extend(other.iter().filter_map(|p| clip(p, s, e, false)));
    out.extend(phones.iter().filter_map(|p| clip(p, e, u32::MAX, true)));
    out
}

/// The `--timing` value that asks for timing from the video's own audio.
pub const AUTO: &str = "auto";

/// Whether a `--timing` path asks for timing from the audio ([`AUTO`]).
#[must_use]
pub fn is_auto(timing: &Path) -> bool {
    timing == Path::new(AUTO)
}

/// Timing from the audio track of `media`, as `--timing auto` makes it.
#[derive(Debug, Clone)]
pub struct AudioTimeline {
    /// The timeline; `None` when the file has no audio track or only
    /// silence (the notes say which): run without a tongue.
    pub timeline: Option<Timeline>,
    /// What the user should be told.
    pub notes: Vec<String>,
}

/// Reads the audio of `media` and finds its timing for a video at `fps`
/// with `video_frames` frames (0: unknown), aligned to `transcript` when
/// given, recognised otherwise. `progress(done, total)` counts 10 ms
/// frames.
pub fn timeline_from_audio(
    media: &Path,
    transcript: Option<&Transcript>,
    fps: f64,
    video_frames: u32,
    progress: Progress,
) -> Result<AudioTimeline> {
    let audio = crate::video::audio::read(media)?;
    let mut notes = Vec::new();
    if !audio.has_audio {
        notes.push(format!(
            "{} has no audio track: no timing can be found in it, so no tongue is inserted \
             (give a timing file with --timing FILE)",
            media.display()
        ));
        return Ok(AudioTimeline {
            timeline: None,
            notes,
        });
    }
    if audio.peak() < SILENCE_PEAK {
        notes.push(format!(
            "the audio track of {} is silent ({:.1} s, peak {}): no tongue is inserted",
            media.display(),
            audio.seconds(),
            audio.peak()
        ));
        return Ok(AudioTimeline {
            timeline: None,
            notes,
        });
    }
    let mut engine = Engine::new()?;
    let timing = match transcript {
        Some(t) => engine.align(&audio.samples, t, progress)?,
        None => engine.recognise(&audio.samples, progress)?,
    };
    notes.extend(
        timing
            .warnings
            .iter()
            .map(|w| format!("speech timing: {w}")),
    );
    if video_frames > 0 {
        let video_s = f64::from(video_frames) / fps;
        if (video_s - audio.seconds()).abs() > LENGTH_TOLERANCE_S {
            notes.push(format!(
                "the audio lasts {:.2} s and the video {video_s:.2} s: the timing follows the \
                 audio from the first frame",
                audio.seconds()
            ));
        }
    }
    if !timing.has_speech() {
        return Ok(AudioTimeline {
            timeline: None,
            notes,
        });
    }
    Ok(AudioTimeline {
        timeline: Some(timing.timeline(fps, media)),
        notes,
    })
}

/// Words shorter than this many 10 ms frames are not judged for a
/// mismatch with the speech.
pub const MIN_JUDGED_FRAMES: usize = 8;

/// What a frame of aligned silence costs more, per frame, where
/// `speech_in_silence` found it to be speech: more than any phone costs
/// over another, so the second alignment puts the transcript's phones there.
pub const SPEECH_NOT_SILENCE_NATS: f32 = 40.0;

/// A word aligned in fewer frames per phone than this is squeezed: every
/// phone near the three frames its HMM needs at least, where speech gives
/// a phone 60-100 ms.
pub const SQUEEZED_FRAMES_PER_PHONE: f32 = 4.5;

/// Whether the path's next word from frame `at` on (or the last one up
/// to it when `forward` is false), across any silence, is squeezed
/// ([`SQUEEZED_FRAMES_PER_PHONE`]); false when there is none.
fn squeezed(units: &[Unit], path: &[u32], at: usize, forward: bool) -> bool {
    let word_at = |t: usize| units[path[t] as usize].word.map(|w| (t, w));
    let found = if forward {
        (at..path.len()).find_map(word_at)
    } else {
        (0..=at.min(path.len().saturating_sub(1)))
            .rev()
            .find_map(word_at)
    };
    let Some((at, word)) = found else {
        return false;
    };
    let in_word = |t: &usize| units[path[*t] as usize].word == Some(word);
    let span: Vec<usize> = if forward {
        (at..path.len()).take_while(in_word).collect()
    } else {
        (0..=at).rev().take_while(in_word).collect()
    };
    let phones = 1 + span.windows(2).filter(|w| path[w[0]] != path[w[1]]).count();
    (span.len() as f32) / (phones as f32) < SQUEEZED_FRAMES_PER_PHONE
}

/// How far below the utterance's loud frames (90th percentile) a stretch
/// may lie and still count as speech in `speech_in_silence`, dB: a
/// breath or room noise lies 20-40 dB below the voice.
pub const SPEECH_LOUDNESS_DB: f32 = 12.0;

/// The level of every 10 ms frame of 16 kHz `audio`, dB of its mean
/// square (`frames` values; frames past the audio's end are silent).
fn frame_loudness(audio: &[i16], frames: usize) -> Vec<f32> {
    const HOP: usize = 160;
    (0..frames)
        .map(|t| {
            let a = &audio[(t * HOP).min(audio.len())..((t + 1) * HOP).min(audio.len())];
            let e: f64 =
                a.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>() / a.len().max(1) as f64;
            (10.0 * (e + 1.0).log10()) as f32
        })
        .collect()
}

/// The stretches (10 ms frames) that a forced alignment `path` calls
/// silence between two of its words but that hold speech: the free phone
/// recognition found phones there for at least [`MIN_JUDGED_FRAMES`]
/// frames in a row, the aligned silence costs more than `excess_nats` per
/// frame over the recognised phones, and the stretch is as loud as speech
/// (its median `loudness` within [`SPEECH_LOUDNESS_DB`] of the
/// utterance's 90th percentile), and a word next to it is squeezed into
/// its phones' shortest durations ([`squeezed`]).
///
/// Synthesised speech (espeak-ng's vowels in particular) can score worse
/// under the transcript's context-dependent phones than under silence, and
/// the alignment then squeezes a word into the few frames next to its
/// burst and calls the vowel silence. A silence that the recogniser scores
/// this much better as speech is no silence; real pauses, breaths and
/// noise are recognised as silence, score alike or are quieter, and stay;
/// a loud noisy pause (an interview's room) can score like speech, but the
/// words around it then have their own length.
/// Before the first word and after the last the speech may simply not be
/// in the transcript (a clip cut in mid-sentence), so those stay too.
fn speech_in_silence(
    units: &[Unit],
    path: &viterbi::Path,
    rec_phones: &[Option<Phoneme>],
    rec_cost: &[f32],
    loudness: &[f32],
    excess_nats: f32,
) -> Vec<std::ops::Range<usize>> {
    let n = path
        .units
        .len()
        .min(rec_phones.len())
        .min(rec_cost.len())
        .min(loudness.len());
    let in_word = |t: usize| units[path.units[t] as usize].word.is_some();
    let (Some(first), Some(last)) = ((0..n).find(|&t| in_word(t)), (0..n).rfind(|&t| in_word(t)))
    else {
        return Vec::new();
    };
    let mut sorted = loudness[..n].to_vec();
    sorted.sort_by(f32::total_cmp);
    let loud = sorted[n * 9 / 10] - SPEECH_LOUDNESS_DB;
    let candidate = |t: usize| {
        t > first
            && t < last
            && units[path.units[t] as usize].phone.is_none()
            && rec_phones[t].is_some()
    };
    let mut out = Vec::new();
    let mut t = 0;
    while t < n {
        if !candidate(t) {
            t += 1;
            continue;
        }
        let s = t;
        while t < n && candidate(t) {
            t += 1;
        }
        let excess: f32 = (s..t).map(|k| path.frame_cost[k] - rec_cost[k]).sum();
        let mut level = loudness[s..t].to_vec();
        level.sort_by(f32::total_cmp);
        if t - s >= MIN_JUDGED_FRAMES
            && excess / (t - s) as f32 > excess_nats
            && level[level.len() / 2] >= loud
            && ((s > 0 && squeezed(units, &path.units, s - 1, false))
                || squeezed(units, &path.units, t, true))
        {
            out.push(s..t);
        }
    }
    out
}

/// Audio whose peak sample stays below this (of 32767, about -50 dBFS)
/// is taken as silence.
pub const SILENCE_PEAK: u16 = 100;

/// Audio and video lengths differing by more than this many seconds get a
/// warning.
pub const LENGTH_TOLERANCE_S: f64 = 0.2;

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(phone: Option<&str>, start: u32, end: u32, word: Option<usize>) -> PhoneInterval {
        PhoneInterval {
            phone: phone.and_then(Phoneme::from_arpabet),
            start,
            end,
            word,
        }
    }

    #[test]
    fn speech_is_widened_into_the_silences_around_it_and_its_words_follow() {
        // silence 0..10, "at" 10..20, silence 20..22, "bee" 22..30, silence 30..40
        let timing = SpeechTiming {
            frames: 40,
            phones: vec![
                iv(None, 0, 10, None),
                iv(Some("AE"), 10, 15, Some(0)),
                iv(Some("T"), 15, 20, Some(0)),
                iv(None, 20, 22, None),
                iv(Some("B"), 22, 25, Some(1)),
                iv(Some("IY"), 25, 30, Some(1)),
                iv(None, 30, 40, None),
            ],
            words: vec![
                WordInterval {
                    word: "at".into(),
                    start: 10,
                    end: 20,
                },
                WordInterval {
                    word: "bee".into(),
                    start: 22,
                    end: 30,
                },
            ],
            mode: Mode::Aligned,
            warnings: vec![],
        };
        let w = speech_widened(timing, 3, 2);
        let spans: Vec<(u32, u32)> = w.phones.iter().map(|p| (p.start, p.end)).collect();
        // The first silence gives 3 frames to "at"; the 2-frame pause keeps
        // one frame and gives its other to "bee"'s onset; the last silence
        // gives 2 frames to "bee"'s end.
        assert_eq!(
            spans,
            vec![
                (0, 7),
                (7, 15),
                (15, 20),
                (20, 21),
                (21, 25),
                (25, 32),
                (32, 40)
            ]
        );
        assert_eq!((w.words[0].start, w.words[0].end), (7, 20));
        assert_eq!((w.words[1].start, w.words[1].end), (21, 32));
        // Phones still cover the utterance without gaps.
        assert!(w.phones.windows(2).all(|p| p[0].end == p[1].start));
    }
}
