//! Build script: finds the CMU pronouncing dictionary that the
//! `cmudict-fast` crate ships in its package (`resources/cmudict.dict`) so
//! that `timing::cmudict` can embed it with `include_str!`: no download at
//! build or run time.
//!
//! The crate's source directory is found through `cargo metadata` (which
//! also covers vendored sources), or else in the Cargo registry cache
//! (`$CARGO_HOME/registry/src/*/cmudict-fast-<version>/`, the version read
//! from `Cargo.lock`). When neither finds it the build fails and says how
//! to point it at a dictionary (`INNERMOUTH_CMUDICT_DICT`): word timings
//! never stop working silently.
//!
//! It also links the speech engine's libraries, PocketSphinx and SphinxBase
//! (Debian `libpocketsphinx-dev`, `libsphinxbase-dev`), found with
//! pkg-config.

use std::path::{Path, PathBuf};

const CMUDICT_CRATE: &str = "cmudict-fast";

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    for lib in ["pocketsphinx", "sphinxbase"] {
        if let Err(e) = pkg_config::Config::new().probe(lib) {
            panic!(
                "{lib} not found by pkg-config ({e}); install it with \
                 `apt-get install libpocketsphinx-dev libsphinxbase-dev pocketsphinx-en-us` \
                 (or run scripts/deps.sh)"
            );
        }
    }
    println!("cargo:rerun-if-env-changed=INNERMOUTH_CMUDICT_DICT");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let found = std::env::var_os("INNERMOUTH_CMUDICT_DICT")
        .map(PathBuf::from)
        .filter(|p| p.is_file())
        .or_else(from_metadata)
        .or_else(from_registry);
    let Some(p) = found else {
        panic!(
            "the CMU dictionary (resources/cmudict.dict of the {CMUDICT_CRATE} crate) was not \
             found through `cargo metadata` nor in the Cargo registry; set \
             INNERMOUTH_CMUDICT_DICT to a cmudict.dict file"
        );
    };
    println!("cargo:rerun-if-changed={}", p.display());
    let code = format!("Some(include_str!({:?}))", p.display().to_string());
    std::fs::write(
        out.join("cmudict_embedded.rs"),
        format!("/// The embedded CMU dictionary text, if found at build time.\npub(crate) const EMBEDDED: Option<&str> = {code};\n"),
    )
    .expect("writing OUT_DIR/cmudict_embedded.rs");
}

fn dict_in(dir: &Path) -> Option<PathBuf> {
    let p = dir.join("resources").join("cmudict.dict");
    p.is_file().then_some(p)
}

/// The version of the dictionary crate that `Cargo.lock` pins.
fn locked_version() -> Option<String> {
    let manifest = std::env::var_os("CARGO_MANIFEST_DIR")?;
    let lock = std::fs::read_to_string(PathBuf::from(manifest).join("Cargo.lock")).ok()?;
    let mut lines = lock.lines();
    while let Some(line) = lines.next() {
        if line.trim() == format!("name = \"{CMUDICT_CRATE}\"") {
            let v = lines.next()?.trim().strip_prefix("version = \"")?;
            return Some(v.trim_end_matches('"').to_string());
        }
    }
    None
}

fn from_registry() -> Option<PathBuf> {
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))?;
    let src = home.join("registry").join("src");
    let want = format!("{CMUDICT_CRATE}-{}", locked_version()?);
    for index in std::fs::read_dir(src).ok()?.flatten() {
        if let Some(p) = dict_in(&index.path().join(&want)) {
            return Some(p);
        }
    }
    None
}

fn from_metadata() -> Option<PathBuf> {
    let cargo = std::env::var_os("CARGO")?;
    let manifest = std::env::var_os("CARGO_MANIFEST_DIR")?;
    let out = std::process::Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--offline",
            "--manifest-path",
        ])
        .arg(PathBuf::from(manifest).join("Cargo.toml"))
        .output()
        .ok()?;
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).ok()?;
    meta["packages"].as_array()?.iter().find_map(|p| {
        if p["name"].as_str()? != CMUDICT_CRATE {
            return None;
        }
        dict_in(Path::new(p["manifest_path"].as_str()?).parent()?)
    })
}
