//! The `.imdb` reader on arbitrary bytes: it must return a database or an
//! error, never panic, hang or read out of bounds.
//!
//! The checksums would stop almost every mutation at the header, so half of
//! the inputs (first byte odd) get their file length and both checksums
//! repaired before they are read: the fuzzer then reaches the metadata
//! decoder and the entries behind it. Every entry of a database that opens
//! is read (typed views, RGBA conversion) and the whole file verified.

#![no_main]

use innermouth::db::Database;
use libfuzzer_sys::fuzz_target;

const HEADER_LEN: usize = 64;

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// Sets the header's file length to the input's and recomputes the
/// metadata and header checksums (where the metadata range is in bounds).
fn repair(bytes: &mut [u8]) {
    if bytes.len() < HEADER_LEN {
        return;
    }
    let len = bytes.len() as u64;
    bytes[48..56].copy_from_slice(&len.to_le_bytes());
    let (off, n) = (u64_at(bytes, 32), u64_at(bytes, 40));
    if let Some(end) = off.checked_add(n) {
        if end <= len {
            let crc = crc32fast::hash(&bytes[off as usize..end as usize]);
            bytes[56..60].copy_from_slice(&crc.to_le_bytes());
        }
    }
    let crc = crc32fast::hash(&bytes[0..60]);
    bytes[60..64].copy_from_slice(&crc.to_le_bytes());
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = data.to_vec();
    if data.first().is_some_and(|b| b & 1 == 1) {
        repair(&mut bytes);
    }
    let Ok(db) = Database::from_bytes("fuzz.imdb", bytes) else {
        return;
    };
    let _ = db.stats();
    for (i, e) in db.entries().iter().enumerate() {
        match e.kind.channels() {
            3 => {
                let _ = db.rgb(i);
            }
            _ => {
                let _ = db.rgba(i);
            }
        }
        let _ = db.to_rgba(i);
    }
    let _ = db.verify();
});
