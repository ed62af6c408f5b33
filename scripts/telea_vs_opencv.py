#!/usr/bin/env python3
"""Scores OpenCV's Telea inpainting (cv2.inpaint, INPAINT_TELEA) on the frames
of an `innermouth eval --dump DIR` run, beside the evaluation's own `telea`
method on the same frames: inner-mouth PSNR and temporal error as the
evaluation measures them, and how far the two fills differ.

    innermouth eval CLIPS... --lips lips.imdb --methods telea --dump DIR --out OUT
    scripts/telea_vs_opencv.py DIR [radius ...]

radius: OpenCV's inpainting radius, px (default: 5, the evaluation's). Needs
python3 with cv2 and numpy (`pip install opencv-python-headless`); exits 0
with a SKIPPED line when they are absent.
"""
import os
import re
import sys


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    try:
        import cv2
        import numpy as np
    except ImportError as e:
        print(f"SKIPPED: {e} (pip install opencv-python-headless)")
        return 0
    root = sys.argv[1]
    radii = [float(r) for r in sys.argv[2:]] or [5.0]
    clips = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
    if not clips:
        print(f"{root}: no clip folders (run innermouth eval with --dump {root})")
        return 1

    def psnr(a, b, m):
        d = a.astype(np.float64)[m] - b.astype(np.float64)[m]
        return 10.0 * np.log10(255.0**2 / np.mean(d * d))

    names = ["telea"] + [f"opencv r={r:g}" for r in radii]
    print(f"{'clip':28s} " + " ".join(f"{n:>24s}" for n in names) + "   |ours-opencv|")
    means = {n: ([], []) for n in names}
    diffs = []
    for clip in clips:
        d = os.path.join(root, clip)
        frames = sorted(
            int(m.group(1))
            for f in os.listdir(d)
            if (m := re.match(r"(\d+)_hole\.png$", f))
        )
        if not frames:
            print(f"{d}: no scored frames")
            continue
        if not os.path.exists(os.path.join(d, f"{frames[0]:05d}_telea.png")):
            print(f"{d}: no _telea.png frames (run the evaluation with --methods telea)")
            return 1
        scores = {n: ([], []) for n in names}
        prev = {}
        clip_diff = []
        for i in frames:
            read = lambda what: cv2.imread(os.path.join(d, f"{i:05d}_{what}.png"), cv2.IMREAD_COLOR)
            hole = cv2.imread(os.path.join(d, f"{i:05d}_hole.png"), cv2.IMREAD_GRAYSCALE)
            m = hole >= 128
            real, emptied = read("real"), read("emptied")
            outs = {"telea": read("telea")}
            for r, n in zip(radii, names[1:]):
                outs[n] = cv2.inpaint(emptied, np.where(m, 255, 0).astype(np.uint8), r, cv2.INPAINT_TELEA)
            clip_diff.append(np.abs(outs["telea"].astype(float) - outs[names[1]].astype(float))[m].mean() if m.any() else np.nan)
            for n, o in outs.items():
                if m.any():
                    scores[n][0].append(psnr(o, real, m))
                    if i - 1 in prev:
                        po, pg = prev[i - 1][n], prev[i - 1]["real"]
                        dt = (o.astype(float) - po) - (real.astype(float) - pg)
                        scores[n][1].append(np.abs(dt)[m].mean())
            prev = {i: {**{n: o.astype(float) for n, o in outs.items()}, "real": real.astype(float)}}
        row = []
        for n in names:
            p, t = np.nanmean(scores[n][0]), np.nanmean(scores[n][1]) if scores[n][1] else np.nan
            means[n][0].append(p)
            means[n][1].append(t)
            row.append(f"{p:7.2f} dB / {t:6.2f} temp")
        diffs.append(np.nanmean(clip_diff))
        print(f"{clip:28s} " + " ".join(f"{c:>24s}" for c in row) + f"   {diffs[-1]:6.2f}")
    row = [f"{np.nanmean(means[n][0]):7.2f} dB / {np.nanmean(means[n][1]):6.2f} temp" for n in names]
    print(f"{'mean':28s} " + " ".join(f"{c:>24s}" for c in row) + f"   {np.nanmean(diffs):6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
