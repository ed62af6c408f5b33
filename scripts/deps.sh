#!/usr/bin/env bash
# Installs the Debian packages innermouth needs when they are missing:
# ffmpeg (video), libdlib-data (the 68-point landmark model), PocketSphinx
# with its US English model and pkg-config (the speech timing), espeak-ng
# (speech for the timing tests and the demo), and any extra
# package names given as arguments; python3 when there is none.
set -euo pipefail
want=(ffmpeg libdlib-data espeak-ng libpocketsphinx-dev libsphinxbase-dev pocketsphinx-en-us pkg-config "$@")
# Python (the extension module's build and its tests), when there is none.
command -v python3 >/dev/null || want+=(python3 python3-venv)
missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}" >&2
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
fi
