#!/usr/bin/env bash
# The test suite: installs what the tests need when missing, checks
# formatting and lints, builds the benchmarks, runs every test.
# Tests that need ../shared (real footage) print SKIPPED when it is absent.
# Last, the Python package: wheel, fresh venv, pytest (scripts/python_test.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
cargo fmt --all -- --check
cargo clippy --all-targets --all-features --quiet -- -D warnings
cargo clippy -p innermouth-python --quiet -- -D warnings
cargo bench --no-run --quiet
cargo test --all-features --quiet
scripts/python_test.sh
