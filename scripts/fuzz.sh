#!/usr/bin/env bash
# Fuzzes the .imdb reader (fuzz/fuzz_targets/imdb.rs) for SECONDS seconds
# (default 600) from a seed database written by examples/imdb_seed.rs.
# Needs cargo-fuzz (`cargo install cargo-fuzz`); see fuzz/README.md.
# Not part of the test command: its figures go in the README.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
corpus=fuzz/corpus/imdb
mkdir -p "$corpus"
cargo run --quiet --example imdb_seed -- "$corpus/seed.imdb"
cd fuzz
RUSTC_BOOTSTRAP=1 cargo fuzz run imdb "corpus/imdb" -- -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=2048
