#!/usr/bin/env bash
# The Python package: builds the wheel (maturin, from PyPI), installs it
# into a fresh virtual environment and runs its pytest suite on real frames.
# Prints the wheel's size and the install time.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
  scripts/deps.sh python3-venv
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/build"
"$work/build/bin/pip" install -q --disable-pip-version-check "maturin>=1.7,<2" patchelf
PATH="$work/build/bin:$PATH" maturin build --release --quiet --out "$work/wheels"
wheel=$(ls "$work"/wheels/innermouth-*.whl)
echo "wheel: $(basename "$wheel"), $(du -h "$wheel" | cut -f1)"
python3 -m venv "$work/venv"
start=$(date +%s%N)
"$work/venv/bin/pip" install -q --disable-pip-version-check "$wheel"
echo "pip install: $(( ($(date +%s%N) - start) / 1000000 )) ms"
"$work/venv/bin/pip" install -q --disable-pip-version-check pytest pillow imageio-ffmpeg
cd "$work"
"$work/venv/bin/python" -m pytest -q -p no:cacheprovider "$root/python/tests"
