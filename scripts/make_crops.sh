#!/usr/bin/env bash
# Builds lip-database and test crops (241x201 px mouth crops, METHOD.md 3.2)
# from the shared talking-head clips, for the synthesis tests and benches.
#
#   scripts/make_crops.sh OUT_DIR [SHARED_DIR]
#
# OUT_DIR/db/    2213 crops from 10 clips of 9 people (the paper's lip-database size)
# OUT_DIR/test/  200 crops of a held-out person (hdtf_wda_ocasiocortez), never in db/
# OUT_DIR/small/ 64 crops (every 30th db crop) for quick tests
#
# One fixed crop per clip: the mouth centre (cx, cy) was read from the dlib
# landmarks in shared/oracle/landmarks/dlib_cpp_reference.jsonl (points 48-67)
# where that file has the clip, otherwise from a frame with a grid drawn on it.
# The crop is X = cx - 120, Y = cy - 100. Clips that are not 512x512 are first
# scaled to 512x512 (their faces are centred like HDTF's).
set -euo pipefail
out=${1:?usage: make_crops.sh OUT_DIR [SHARED_DIR]}
shared=${2:-$(dirname "$0")/../../shared}
talk="$shared/data/talking"
command -v ffmpeg >/dev/null || { echo "ffmpeg is required" >&2; exit 1; }
mkdir -p "$out/db" "$out/test" "$out/small"

# clip  frames  X  Y
crop() {
  local clip=$1 n=$2 x=$3 y=$4 dir=$5
  ffmpeg -v error -y -i "$talk/$clip.mp4" \
    -vf "scale=512:512,crop=241:201:$x:$y" -frames:v "$n" \
    "$dir/${clip}_%04d.png"
}
crop hdtf_rd_radio2         200 130 275 "$out/db"
crop hdtf_rd_radio34        200 121 280 "$out/db"
crop hdtf_wda_markey        200 149 308 "$out/db"
crop hdtf_wda_menendez      200 124 287 "$out/db"
crop lp_d0_man_greenscreen   78 128 261 "$out/db"
crop lp_d10_woman           448 134 272 "$out/db"
crop lp_d12_man_glasses     183 171 241 "$out/db"
crop vr_face5_woman_glasses 122 154 280 "$out/db"
crop sty_noem               542 133 280 "$out/db"
crop sty_ng                  40 110 248 "$out/db"
crop hdtf_wda_ocasiocortez  200 176 274 "$out/test"
# the full test frames too (for Poisson blending back into the frame)
mkdir -p "$out/test_frames"
ffmpeg -v error -y -i "$talk/hdtf_wda_ocasiocortez.mp4" -frames:v 200 "$out/test_frames/f_%04d.png"
echo "176 274" > "$out/test_frames/crop_origin.txt"

i=0
for f in "$out"/db/*.png; do
  if (( i % 30 == 0 )); then cp "$f" "$out/small/"; fi
  i=$((i + 1))
done
echo "db: $(ls "$out/db" | wc -l) crops, test: $(ls "$out/test" | wc -l), small: $(ls "$out/small" | wc -l)"
