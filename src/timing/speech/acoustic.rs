//! The acoustic model: PocketSphinx's US English model turning 16 kHz
//! audio into per-frame senone scores, behind a safe wrapper.
//!
//! # Design
//!
//! PocketSphinx's own searches (forced alignment, phone loop) are not used:
//! its alignment fails outright on some clips and its phone loop is weak on
//! conversational speech. Only its front end and its acoustic scoring are
//! kept, and the search is the crate's own ([`super::viterbi`]). The
//! decoder is created only to load the model with PocketSphinx's defaults
//! (`feat.params` included); a second acoustic-model object is made from its
//! configuration, fed the whole utterance at once (batch cepstral mean
//! normalisation, as the model was trained) and asked for the scores of
//! exactly the senones the search needs, which is most of the speed.

#![allow(unsafe_code)]

use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};
use std::ptr;
use std::sync::atomic::{AtomicU64, Ordering};

use super::ffi;
use super::model::{ModelDef, STATES};
use crate::error::{Error, Result};

/// Where Debian's `pocketsphinx-en-us` puts the US English model.
pub const DEFAULT_MODEL_DIR: &str = "/usr/share/pocketsphinx/model/en-us";

/// Environment variable naming another model directory (with `en-us/`,
/// the acoustic model, and `en-us-phone.lm.bin` inside).
pub const MODEL_DIR_ENV: &str = "INNERMOUTH_SPEECH_MODEL";

/// Audio sample rate the model expects.
pub const SAMPLE_RATE: u32 = 16_000;

/// Audio samples per 10 ms frame.
pub const FRAME_SAMPLES: usize = (SAMPLE_RATE / 100) as usize;

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

fn model_err(path: &Path, what: impl Into<String>) -> Error {
    Error::SpeechModel {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// A file in the temporary directory removed on drop.
struct TempFile(PathBuf);

impl TempFile {
    fn new(stem: &str, contents: Option<&str>) -> Result<TempFile> {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("innermouth-{}-{n}-{stem}", std::process::id()));
        if let Some(c) = contents {
            std::fs::write(&p, c).map_err(|e| Error::io("writing", &p, e))?;
        }
        Ok(TempFile(p))
    }

    fn c_path(&self) -> Result<CString> {
        c_string(&self.0)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn c_string(p: &Path) -> Result<CString> {
    CString::new(p.to_string_lossy().as_bytes()).map_err(|_| Error::Invalid {
        what: "path",
        value: p.display().to_string(),
        expected: "a path without NUL bytes".into(),
    })
}

/// Senone scores of an utterance for a chosen set of senones.
#[derive(Debug, Clone)]
pub struct SenoneScores {
    /// Number of 10 ms frames.
    pub frames: usize,
    /// Column of each senone of the model (`u32::MAX`: not scored).
    column: Vec<u32>,
    /// Columns per frame.
    width: usize,
    /// `frames x width` costs in nats (negative log-likelihoods relative
    /// to the best scored senone of the frame, so `>= 0`).
    cost: Vec<f32>,
}

impl SenoneScores {
    /// The column of `senone`, if it was scored.
    #[must_use]
    pub fn column(&self, senone: u16) -> Option<u32> {
        self.column
            .get(senone as usize)
            .copied()
            .filter(|&c| c != u32::MAX)
    }

    /// Adds `nats` to the cost of `column` at frame `t` (no-op outside the
    /// table).
    pub fn add_cost(&mut self, t: usize, column: u32, nats: f32) {
        if t < self.frames && (column as usize) < self.width {
            self.cost[t * self.width + column as usize] += nats;
        }
    }

    /// The costs of frame `t`, by column.
    #[must_use]
    pub fn frame(&self, t: usize) -> &[f32] {
        &self.cost[t * self.width..(t + 1) * self.width]
    }
}

/// PocketSphinx's acoustic model, loaded once and used for many utterances.
pub struct AcousticModel {
    ps: *mut ffi::Decoder,
    acmod: *mut ffi::Acmod,
    /// The model's structure.
    pub def: ModelDef,
    /// Nats per unit of PocketSphinx's senone scores.
    unit: f32,
    /// The model directory.
    pub dir: PathBuf,
}

impl std::fmt::Debug for AcousticModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AcousticModel")
            .field("dir", &self.dir)
            .field("senones", &self.def.n_senones)
            .finish_non_exhaustive()
    }
}

impl AcousticModel {
    /// The model directory: `$INNERMOUTH_SPEECH_MODEL`, else Debian's.
    #[must_use]
    pub fn default_dir() -> PathBuf {
        std::env::var_os(MODEL_DIR_ENV)
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(DEFAULT_MODEL_DIR))
    }

    /// Loads the model in `dir` (which holds `en-us/`).
    pub fn load(dir: &Path) -> Result<AcousticModel> {
        let hmm = dir.join("en-us");
        if !hmm.join("mdef").is_file() {
            return Err(model_err(&hmm, "no acoustic model (mdef) there"));
        }
        let dict = TempFile::new("words.dict", Some("a AH\n"))?;
        let hmm_c = c_string(&hmm)?;
        let dict_c = dict.c_path()?;
        // `-remove_silence no`: the front end's voice activity detection
        // would drop silent frames and shift every time after them.
        // `-topn 2`: two Gaussians per codebook instead of four, a third
        // faster at no measured loss.
        let args: [&CStr; 12] = [
            c"-hmm",
            &hmm_c,
            c"-dict",
            &dict_c,
            c"-logfn",
            c"/dev/null",
            c"-compallsen",
            c"no",
            c"-remove_silence",
            c"no",
            c"-topn",
            c"2",
        ];
        // SAFETY: cmd_ln_init takes NUL-terminated strings ending with a
        // NULL pointer; ps_args() is a static table. The strings outlive
        // the call (cmd_ln_init copies them).
        let config = unsafe {
            ffi::cmd_ln_init(
                ptr::null_mut(),
                ffi::ps_args(),
                1,
                args[0].as_ptr(),
                args[1].as_ptr(),
                args[2].as_ptr(),
                args[3].as_ptr(),
                args[4].as_ptr(),
                args[5].as_ptr(),
                args[6].as_ptr(),
                args[7].as_ptr(),
                args[8].as_ptr(),
                args[9].as_ptr(),
                args[10].as_ptr(),
                args[11].as_ptr(),
                ptr::null::<std::os::raw::c_char>(),
            )
        };
        if config.is_null() {
            return Err(model_err(&hmm, "PocketSphinx refused its configuration"));
        }
        // SAFETY: config is valid; ps_init takes a reference to it and
        // returns NULL on failure.
        let ps = unsafe { ffi::ps_init(config) };
        // SAFETY: ps_init retained the config; this drops our reference.
        unsafe { ffi::cmd_ln_free_r(config) };
        if ps.is_null() {
            return Err(model_err(&hmm, "PocketSphinx could not load the model"));
        }
        let mut model = AcousticModel {
            ps,
            acmod: ptr::null_mut(),
            def: ModelDef::default(),
            unit: 1.0,
            dir: dir.to_path_buf(),
        };
        // SAFETY: ps is a live decoder; the getters return borrowed
        // pointers it owns; acmod_init retains fe and feat.
        unsafe {
            let cfg = ffi::ps_get_config(ps);
            let lmath = ffi::ps_get_logmath(ps);
            model.unit =
                (ffi::logmath_get_base(lmath).ln() * f64::from(1u32 << ffi::SENSCR_SHIFT)) as f32;
            model.acmod = ffi::acmod_init(cfg, lmath, ffi::ps_get_fe(ps), ffi::ps_get_feat(ps));
            if model.acmod.is_null() {
                return Err(model_err(
                    &hmm,
                    "PocketSphinx could not set up its acoustic model",
                ));
            }
            ffi::acmod_set_grow(model.acmod, 1);
            let mdef_c = c_string(&hmm.join("mdef"))?;
            let bin = ffi::bin_mdef_read(cfg, mdef_c.as_ptr());
            if bin.is_null() {
                return Err(model_err(&hmm.join("mdef"), "unreadable model definition"));
            }
            let text = TempFile::new("mdef.txt", None)?;
            let rc = ffi::bin_mdef_write_text(bin, text.c_path()?.as_ptr());
            ffi::bin_mdef_free(bin);
            if rc != 0 {
                return Err(model_err(&text.0, "could not write the model definition"));
            }
            let t =
                std::fs::read_to_string(&text.0).map_err(|e| Error::io("reading", &text.0, e))?;
            model.def = ModelDef::parse(&t, &hmm.join("mdef"))?;
        }
        model.def.read_tmat(&hmm.join("transition_matrices"))?;
        if model.def.base("SIL").is_none() {
            return Err(model_err(&hmm, "the model has no SIL phone"));
        }
        Ok(model)
    }

    /// The phone bigram of the model directory's `en-us-phone.lm.bin`:
    /// `lp[prev][next]`, natural-log probabilities, by base phone index
    /// (`SIL` for the sentence ends; phones the model lacks get the
    /// lowest score seen).
    pub fn phone_bigram(&self) -> Result<Vec<Vec<f32>>> {
        let path = self.dir.join("en-us-phone.lm.bin");
        if !path.is_file() {
            return Err(model_err(&path, "no phone language model there"));
        }
        let n = self.def.bases.len();
        let path_c = c_string(&path)?;
        // SAFETY: ps is live; the model is freed below; word strings are
        // NUL-terminated and outlive the calls.
        unsafe {
            let cfg = ffi::ps_get_config(self.ps);
            let lmath = ffi::ps_get_logmath(self.ps);
            let ln_base = ffi::logmath_get_base(lmath).ln() as f32;
            let lm = ffi::ngram_model_read(cfg, path_c.as_ptr(), ffi::NGRAM_AUTO, lmath);
            if lm.is_null() {
                return Err(model_err(&path, "unreadable phone language model"));
            }
            let wid: Vec<i32> = self
                .def
                .bases
                .iter()
                .map(|b| {
                    let name = if b == "SIL" { "<s>" } else { b.as_str() };
                    let c = CString::new(name).unwrap_or_default();
                    ffi::ngram_wid(lm, c.as_ptr())
                })
                .collect();
            let end = ffi::ngram_wid(lm, c"</s>".as_ptr());
            let mut out = vec![vec![f32::NEG_INFINITY; n]; n];
            let mut lowest = 0f32;
            for i in 0..n {
                for j in 0..n {
                    let w = if self.def.bases[j] == "SIL" {
                        end
                    } else {
                        wid[j]
                    };
                    if wid[i] < 0 || w < 0 {
                        continue;
                    }
                    let mut used = 0i32;
                    let s = ffi::ngram_bg_score(lm, w, wid[i], &mut used) as f32 * ln_base;
                    out[i][j] = s;
                    lowest = lowest.min(s);
                }
            }
            ffi::ngram_model_free(lm);
            for row in &mut out {
                for v in row.iter_mut() {
                    if !v.is_finite() {
                        *v = lowest;
                    }
                }
            }
            Ok(out)
        }
    }

    /// Scores `audio` (16 kHz mono) for `senones`; `progress(done, total)`
    /// is called every few hundred frames.
    pub fn score(
        &mut self,
        audio: &[i16],
        senones: &[u16],
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<SenoneScores> {
        let mut column = vec![u32::MAX; self.def.n_senones];
        let mut width = 0usize;
        for &s in senones {
            let c = column.get_mut(s as usize).ok_or_else(|| Error::Invalid {
                what: "senone",
                value: s.to_string(),
                expected: format!("below {}", self.def.n_senones),
            })?;
            if *c == u32::MAX {
                *c = width as u32;
                width += 1;
            }
        }
        let mut wanted: Vec<u16> = vec![0; width];
        for (s, &c) in column.iter().enumerate() {
            if c != u32::MAX {
                wanted[c as usize] = s as u16;
            }
        }
        let dithered = dither(audio);
        let mut raw = dithered.as_ptr();
        let mut left = dithered.len();
        // SAFETY: acmod is live; process_raw reads `left` samples from
        // `raw` (a live slice) and advances both.
        let frames = unsafe {
            ffi::acmod_start_utt(self.acmod);
            let n = ffi::acmod_process_raw(self.acmod, &mut raw, &mut left, 1);
            ffi::acmod_end_utt(self.acmod);
            n
        };
        let frames = usize::try_from(frames).unwrap_or(0);
        let mut cost = vec![0f32; frames * width];
        // SAFETY: the Hmm is a plain struct of the layout acmod reads; a
        // non-multiplex HMM's senones are read from `senid` only.
        unsafe {
            ffi::acmod_clear_active(self.acmod);
            let mut h: ffi::Hmm = std::mem::zeroed();
            h.n_emit_state = STATES as u8;
            for chunk in wanted.chunks(STATES) {
                for k in 0..STATES {
                    h.senid[k] = chunk[k.min(chunk.len() - 1)];
                }
                ffi::acmod_activate_hmm(self.acmod, &mut h);
            }
        }
        let mut varied = width < 2;
        for t in 0..frames {
            let mut idx = t as i32;
            // SAFETY: with growing feature buffers any computed frame can be
            // scored; the result points at n_senones scores owned by acmod,
            // valid until the next call.
            let scores = unsafe {
                let p = ffi::acmod_score(self.acmod, &mut idx);
                if p.is_null() || idx != t as i32 {
                    return Err(Error::Speech {
                        what: format!("PocketSphinx could not score frame {t} of {frames}"),
                    });
                }
                std::slice::from_raw_parts(p, self.def.n_senones)
            };
            let row = &mut cost[t * width..(t + 1) * width];
            for (c, &s) in row.iter_mut().zip(&wanted) {
                *c = f32::from(scores[s as usize]) * self.unit;
            }
            if !varied && row.iter().any(|&c| c != row[0]) {
                varied = true;
            }
            if t % 500 == 499 {
                progress(t + 1, frames);
            }
        }
        progress(frames, frames);
        if frames > 10 && !varied {
            return Err(Error::Speech {
                what: "PocketSphinx returned equal scores for every senone: its library does \
                       not match the 5prealpha layout this crate was written for"
                    .into(),
            });
        }
        Ok(SenoneScores {
            frames,
            column,
            width,
            cost,
        })
    }
}

impl Drop for AcousticModel {
    fn drop(&mut self) {
        // SAFETY: both were created by load() and are freed once.
        unsafe {
            if !self.acmod.is_null() {
                ffi::acmod_free(self.acmod);
            }
            ffi::ps_free(self.ps);
        }
    }
}

impl SenoneScores {
    /// Scores made from a `frames x width` cost table, column `c` being
    /// senone `c` (for tests and stand-ins).
    #[must_use]
    pub fn from_costs(frames: usize, width: usize, cost: Vec<f32>) -> SenoneScores {
        assert_eq!(cost.len(), frames * width, "cost table size");
        SenoneScores {
            frames,
            column: (0..width as u32).collect(),
            width,
            cost,
        }
    }
}

/// The audio with one level of noise added to every sample (a fixed
/// pseudo-random sequence, so a run is repeatable).
///
/// The model was trained on recordings, whose silence is never exactly
/// zero. Synthesised speech (espeak-ng) and edited tracks hold stretches of
/// digital zeros, whose log energy sits at the front end's floor, far from
/// any frame the silence model saw: there the silence model lost to any
/// phone and the phones scored more like silence than like speech, so a
/// forced alignment put the speech of short words into silence.
/// PocketSphinx's own `-dither` does the same, with a seed from the clock.
fn dither(audio: &[i16]) -> Vec<i16> {
    let mut state: u32 = 0x9e37_79b9;
    audio
        .iter()
        .map(|&s| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            // -1, 0, 1 or 1 from the top two bits.
            let d = ((state >> 30) as i16 - 1).min(1);
            s.saturating_add(d)
        })
        .collect()
}
