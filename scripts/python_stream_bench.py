"""The Python streaming path against the command line, side by side in one run.

Runs ``innermouth apply`` on a clip, then the same clip through
``innermouth.Filter`` in a typical generator loop (ffmpeg decodes on one
thread, the filter runs on the main one, ffmpeg encodes on a third, as the
command line's own pipeline does), alternating the two ``--runs`` times, and
prints the median wall time of each and their ratio.

    python scripts/python_stream_bench.py CLIP TEETH LIPS [--frames N] [--runs R]
"""

from __future__ import annotations

import argparse
import queue
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import innermouth


def probe(video: Path) -> tuple[int, int]:
    out = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0",
         "-show_entries", "stream=width,height", "-of", "csv=p=0", str(video)],
        check=True, capture_output=True, text=True,
    ).stdout.strip().split(",")
    return int(out[0]), int(out[1])


def stream(clip: Path, teeth: Path, lips: Path, out: Path) -> int:
    w, h = probe(clip)
    dec = subprocess.Popen(
        ["ffmpeg", "-nostdin", "-v", "error", "-i", str(clip), "-map", "0:v:0",
         "-fps_mode", "passthrough", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
        stdout=subprocess.PIPE,
    )
    enc = subprocess.Popen(
        ["ffmpeg", "-nostdin", "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
         "-s", f"{w}x{h}", "-framerate", "25", "-i", "-", "-c:v", "libx264",
         "-preset", "veryfast", "-crf", "18", "-pix_fmt", "yuv420p", str(out)],
        stdin=subprocess.PIPE,
    )
    frames: queue.Queue = queue.Queue(maxsize=2)
    done: queue.Queue = queue.Queue(maxsize=2)

    def read() -> None:
        size = w * h * 3
        while True:
            raw = dec.stdout.read(size)
            if len(raw) < size:
                frames.put(None)
                return
            frames.put(np.frombuffer(raw, np.uint8).reshape(h, w, 3))

    def write() -> None:
        while (f := done.get()) is not None:
            enc.stdin.write(f.tobytes())
        enc.stdin.close()

    threads = [threading.Thread(target=read), threading.Thread(target=write)]
    for t in threads:
        t.start()
    f = innermouth.Filter(teeth, lips, fps=25)
    n = 0
    while (frame := frames.get()) is not None:
        done.put(f.process(frame))
        n += 1
    done.put(None)
    for t in threads:
        t.join()
    dec.wait()
    enc.wait()
    return n


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("clip", type=Path)
    p.add_argument("teeth", type=Path)
    p.add_argument("lips", type=Path)
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--runs", type=int, default=3)
    a = p.parse_args()
    exe = Path(sys.executable).parent / "innermouth"
    with tempfile.TemporaryDirectory() as d:
        clip = Path(d) / "clip.mp4"
        subprocess.run(["ffmpeg", "-v", "error", "-i", str(a.clip), "-frames:v",
                        str(a.frames), "-an", str(clip)], check=True)
        cli, py = [], []
        for _ in range(a.runs):
            t0 = time.perf_counter()
            subprocess.run([str(exe), "apply", "--quiet", "--video", str(clip), "--teeth",
                            str(a.teeth), "--lips", str(a.lips), "--out",
                            str(Path(d) / "cli.mp4")], check=True)
            cli.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            n = stream(clip, a.teeth, a.lips, Path(d) / "py.mp4")
            py.append(time.perf_counter() - t0)
        c, s = statistics.median(cli), statistics.median(py)
        print(f"{n} frames {probe(clip)[0]}x{probe(clip)[1]}, {a.runs} runs each, medians:")
        print(f"  command line  {c:6.2f} s  {n / c:5.1f} frames/s")
        print(f"  Python stream {s:6.2f} s  {n / s:5.1f} frames/s")
        print(f"  Python / command line: {s / c:.3f}")


if __name__ == "__main__":
    main()
