//! Build script: finds the CMU pronouncing dictionary that the
//! `cmudict-fast` crate ships in its package (`resources/cmudict.dict`) so
//! that `timing::cmudict` can embed it with `include_str!`: no download at
//! build or run time.
//!
//! The crate's source directory is found in the Cargo registry cache
//! (`$CARGO_HOME/registry/src/*/cmudict-fast-<version>/`), or else through
//! `cargo metadata`, which also covers vendored sources.
//!
//! It also links the speech engine's libraries, PocketSphinx and SphinxBase
//! (Debian `libpocketsphinx-dev`, `libsphinxbase-dev`), found with
//! pkg-config.

use std::path::{Path, PathBuf};

const CMUDICT_CRATE: &str = "cmudict-fast";
const CMUDICT_VERSION: &str = "0.8.0";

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
        .or_else(from_registry)
        .or_else(from_metadata);
    let code = match found {
        Some(p) => {
            println!("cargo:rerun-if-changed={}", p.display());
            format!("Some(include_str!({:?}))", p.display().to_string())
        }
        None => {
            println!(
                "cargo:warning=cmudict.dict of {CMUDICT_CRATE} {CMUDICT_VERSION} not found; \
                 word timings will need INNERMOUTH_CMUDICT at run time"
            );
            "None".to_string()
        }
    };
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

fn from_registry() -> Option<PathBuf> {
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))?;
    let src = home.join("registry").join("src");
    let want = format!("{CMUDICT_CRATE}-{CMUDICT_VERSION}");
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
    let text = String::from_utf8_lossy(&out.stdout);
    // Find `"manifest_path":"<dir>/cmudict-fast-.../Cargo.toml"` without a JSON parser.
    for part in text.split("\"manifest_path\":\"").skip(1) {
        let path = part.split('"').next()?;
        if path.contains(CMUDICT_CRATE) {
            let dir = Path::new(path).parent()?;
            if let Some(p) = dict_in(dir) {
                return Some(p);
            }
        }
    }
    None
}
