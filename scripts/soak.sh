#!/usr/bin/env bash
# A long run of `innermouth apply`: memory must stay flat and the speed
# steady, and Ctrl-C must leave nothing under the output name.
#
#   scripts/soak.sh [MINUTES] [OUT_DIR]
#
# MINUTES (default 60) of input: the shared FGNet "franck" clip (360x288,
# 24 fps, 200 s) looped with `ffmpeg -stream_loop`, its person's teeth
# photo, and a lip database of the clip (built once into OUT_DIR, or
# $SOAK_LIPS). Every minute the resident memory of `innermouth` (its own,
# and with its ffmpeg children) and the frames per second of that minute
# are written to OUT_DIR/soak.tsv (frames counted from the bytes it has
# read from the decoder: one frame is width x height x 3 bytes). The end
# prints the memory after minute 1 against minute 1 (the limit is 10 %).
#
# Then the Ctrl-C check: `apply` is interrupted (SIGINT) at 3, 10 and 30 s,
# and each time nothing may be left under the output name or beside it.
#
# Not a CI test: it takes the MINUTES of input's processing time and more.
set -euo pipefail

minutes=${1:-60}
out=${2:-target/soak}
here=$(cd "$(dirname "$0")/.." && pwd)
shared=${INNERMOUTH_SHARED:-$here/../shared}
clip=$shared/data/talking/fgnet_franck.mp4
teeth=$shared/data/teeth/fgnet_franck_04117.jpg
for f in "$clip" "$teeth"; do
    [ -f "$f" ] || { echo "soak: $f is missing (set INNERMOUTH_SHARED)" >&2; exit 2; }
done
mkdir -p "$out"
out=$(cd "$out" && pwd)

cargo build --release --quiet --manifest-path "$here/Cargo.toml"
bin=$here/target/release/innermouth

input=$out/franck_${minutes}min.mp4
if [ ! -f "$input" ]; then
    loops=$(( (minutes * 60 + 199) / 200 ))
    ffmpeg -loglevel error -y -stream_loop "$loops" -i "$clip" -t "$((minutes * 60))" \
        -c copy "$input.part.mp4"
    mv "$input.part.mp4" "$input"
fi
lips=${SOAK_LIPS:-$out/franck_lips.imdb}
if [ ! -f "$lips" ]; then
    "$bin" db lip build "$clip" --person franck --out "$lips" -q
fi

IFS=, read -r width height < <(ffprobe -v error -select_streams v:0 \
    -show_entries stream=width,height -of csv=p=0 "$input")
frame_bytes=$((width * height * 3))

rss_kb() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
tree_rss_kb() {
    local total=0 p
    for p in "$1" $(pgrep -P "$1" || true); do
        total=$((total + $(rss_kb "$p")))
    done
    echo "$total"
}
read_bytes() { awk '/^rchar:/ {print $2}' "/proc/$1/io" 2>/dev/null || echo 0; }

result=$out/soak_out.mp4
rm -f "$result"
tsv=$out/soak.tsv
printf 'minute\trss_mb\trss_with_ffmpeg_mb\tframes_per_s\tframes\n' > "$tsv"
start=$(date +%s)
"$bin" apply --video "$input" --teeth "$teeth" --lips "$lips" --out "$result" -q \
    > "$out/apply.log" 2>&1 &
pid=$!
minute=0
last=$(read_bytes "$pid")
first=$last
while kill -0 "$pid" 2>/dev/null; do
    for _ in $(seq 60); do
        sleep 1
        kill -0 "$pid" 2>/dev/null || break
    done
    kill -0 "$pid" 2>/dev/null || break
    minute=$((minute + 1))
    now=$(read_bytes "$pid")
    rss=$(rss_kb "$pid")
    tree=$(tree_rss_kb "$pid")
    fps=$(awk -v a="$last" -v b="$now" -v f="$frame_bytes" 'BEGIN {printf "%.1f", (b - a) / f / 60}')
    frames=$(( (now - first) / frame_bytes ))
    awk -v m="$minute" -v r="$rss" -v t="$tree" -v f="$fps" -v n="$frames" \
        'BEGIN {printf "%d\t%.1f\t%.1f\t%s\t%d\n", m, r / 1024, t / 1024, f, n}' | tee -a "$tsv"
    last=$now
done
wait "$pid" || { echo "soak: apply failed, see $out/apply.log" >&2; exit 1; }
elapsed=$(( $(date +%s) - start ))
echo "soak: $(ffprobe -v error -count_packets -select_streams v:0 -show_entries stream=nb_read_packets -of csv=p=0 "$result") frames in ${elapsed} s"
awk -F'\t' 'NR == 2 {m1 = $2} NR > 2 {if ($2 > max) max = $2; if (min == "" || $2 < min) min = $2}
    END {if (m1 > 0 && max > 0) printf "soak: RSS at minute 1 %.1f MB, after it %.1f to %.1f MB (%+.1f %% at most)\n", m1, min, max, 100 * (max - m1) / m1}' "$tsv"

# Ctrl-C at any point leaves nothing under the output name.
for after in 3 10 30; do
    rm -f "$out/cancelled.mp4"
    "$bin" apply --video "$input" --teeth "$teeth" --lips "$lips" --out "$out/cancelled.mp4" -q \
        > /dev/null 2>&1 &
    pid=$!
    sleep "$after"
    kill -INT "$pid"
    wait "$pid" && { echo "soak: apply ended 0 after SIGINT" >&2; exit 1; } || true
    left=$(find "$out" -maxdepth 1 -name '*cancelled*' | wc -l)
    if [ "$left" -ne 0 ]; then
        echo "soak: SIGINT after ${after} s left files: $(find "$out" -maxdepth 1 -name '*cancelled*')" >&2
        exit 1
    fi
    echo "soak: SIGINT after ${after} s left nothing behind"
done
