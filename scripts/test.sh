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
skip_log="${CARGO_TARGET_DIR:-target}/tmp/skipped.log"
rm -f "$skip_log"
cargo test --all-features --quiet
skipped=0
if [ -f "$skip_log" ]; then
  skipped=$(cut -d: -f1 "$skip_log" | sort -u | wc -l)
fi
echo "skipped: $skipped tests (inputs absent; under CI=true or INNERMOUTH_REQUIRE_SHARED=1 they fail instead)"
[ "$skipped" -eq 0 ] || sed 's/^/  /' "$skip_log"
scripts/python_test.sh
