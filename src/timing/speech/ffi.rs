//! Hand-written declarations of the few PocketSphinx 5prealpha and
//! SphinxBase functions the engine calls (Debian `libpocketsphinx-dev`,
//! `libsphinxbase-dev`; linked by `build.rs` through pkg-config).
//!
//! Only the decoder's model loading, the acoustic model (`acmod_*`, which
//! turns audio into per-frame senone scores) and the n-gram reader are used:
//! the search itself is done in Rust ([`super::viterbi`]). `acmod_*` and
//! `bin_mdef_*` are exported by `libpocketsphinx.so.3` though not declared
//! in its installed headers; their signatures are those of its
//! `acmod.h`/`bin_mdef.h`.
//!
//! The one structure whose layout is relied on is [`Hmm`], passed to
//! `acmod_activate_hmm` to mark the senones to compute (non-multiplex, so
//! only `senid`, `mpx` and `n_emit_state` are read). The layout is checked
//! at start-up by comparing scores with and without an active list
//! ([`super::acoustic`]).

#![allow(unsafe_code)]

use std::os::raw::{c_char, c_double, c_int, c_void};

/// `cmd_ln_t`.
#[repr(C)]
pub struct CmdLn {
    _private: [u8; 0],
}
/// `arg_t`.
#[repr(C)]
pub struct Arg {
    _private: [u8; 0],
}
/// `ps_decoder_t`.
#[repr(C)]
pub struct Decoder {
    _private: [u8; 0],
}
/// `acmod_t`.
#[repr(C)]
pub struct Acmod {
    _private: [u8; 0],
}
/// `logmath_t`.
#[repr(C)]
pub struct LogMath {
    _private: [u8; 0],
}
/// `bin_mdef_t`.
#[repr(C)]
pub struct BinMdef {
    _private: [u8; 0],
}
/// `ngram_model_t`.
#[repr(C)]
pub struct NgramModel {
    _private: [u8; 0],
}

/// `HMM_MAX_NSTATE` of `hmm.h`.
pub const HMM_MAX_NSTATE: usize = 5;
/// `SENSCR_SHIFT` of `hmm.h`: senone scores are log-likelihoods in the
/// log-math base, negated and shifted right by this many bits.
pub const SENSCR_SHIFT: u32 = 10;
/// `NGRAM_AUTO` of `ngram_model.h`.
pub const NGRAM_AUTO: c_int = 0;

/// `hmm_t` of `hmm.h` (5prealpha).
#[repr(C)]
pub struct Hmm {
    pub ctx: *mut c_void,
    pub score: [i32; HMM_MAX_NSTATE],
    pub history: [i32; HMM_MAX_NSTATE],
    pub out_score: i32,
    pub out_history: i32,
    pub ssid: u16,
    pub senid: [u16; HMM_MAX_NSTATE],
    pub bestscore: i32,
    pub tmatid: i16,
    pub frame: i32,
    pub mpx: u8,
    pub n_emit_state: u8,
}

extern "C" {
    pub fn ps_args() -> *const Arg;
    pub fn ps_init(config: *mut CmdLn) -> *mut Decoder;
    pub fn ps_free(ps: *mut Decoder) -> c_int;
    pub fn ps_get_config(ps: *mut Decoder) -> *mut CmdLn;
    pub fn ps_get_logmath(ps: *mut Decoder) -> *mut LogMath;
    pub fn ps_get_fe(ps: *mut Decoder) -> *mut c_void;
    pub fn ps_get_feat(ps: *mut Decoder) -> *mut c_void;

    pub fn acmod_init(
        config: *mut CmdLn,
        lmath: *mut LogMath,
        fe: *mut c_void,
        feat: *mut c_void,
    ) -> *mut Acmod;
    pub fn acmod_free(acmod: *mut Acmod);
    pub fn acmod_set_grow(acmod: *mut Acmod, grow: c_int) -> c_int;
    pub fn acmod_start_utt(acmod: *mut Acmod) -> c_int;
    pub fn acmod_end_utt(acmod: *mut Acmod) -> c_int;
    pub fn acmod_process_raw(
        acmod: *mut Acmod,
        inout_raw: *mut *const i16,
        inout_n_samps: *mut usize,
        full_utt: c_int,
    ) -> c_int;
    pub fn acmod_score(acmod: *mut Acmod, inout_frame_idx: *mut c_int) -> *const i16;
    pub fn acmod_clear_active(acmod: *mut Acmod);
    pub fn acmod_activate_hmm(acmod: *mut Acmod, hmm: *mut Hmm);

    pub fn bin_mdef_read(config: *mut CmdLn, path: *const c_char) -> *mut BinMdef;
    pub fn bin_mdef_write_text(mdef: *mut BinMdef, path: *const c_char) -> c_int;
    pub fn bin_mdef_free(mdef: *mut BinMdef) -> c_int;
}

extern "C" {
    pub fn cmd_ln_init(inout: *mut CmdLn, defn: *const Arg, strict: c_int, ...) -> *mut CmdLn;
    pub fn cmd_ln_free_r(config: *mut CmdLn) -> c_int;
    pub fn logmath_get_base(lmath: *mut LogMath) -> c_double;
    pub fn ngram_model_read(
        config: *mut CmdLn,
        path: *const c_char,
        file_type: c_int,
        lmath: *mut LogMath,
    ) -> *mut NgramModel;
    pub fn ngram_model_free(model: *mut NgramModel) -> c_int;
    pub fn ngram_wid(model: *mut NgramModel, word: *const c_char) -> i32;
    pub fn ngram_bg_score(model: *mut NgramModel, w: i32, h: i32, n_used: *mut i32) -> i32;
}
