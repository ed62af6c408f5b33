//! Fuzz target: the per-frame phoneme id parser (StyleTalk table). Any input must give Ok or Err, never a panic; a parsed
//! timeline must also plan without panicking.
#![no_main]

use std::path::Path;

use innermouth::phonetics::Catalogue;
use innermouth::tongue::TonguePlan;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.input");
    let Ok(text) = innermouth::timing::decode_text(data, path) else { return };
    if let Ok(t) = innermouth::timing::phoneme_ids::parse(&text, path, 30.0, &innermouth::timing::phoneme_ids::IdTable::styletalk()) {
        for frames in [1, 30, 100_000] {
            let _ = TonguePlan::new(&t, frames, &Catalogue::full(60));
        }
        let _ = TonguePlan::new(&t, 100, &Catalogue::new([]));
    }
});
