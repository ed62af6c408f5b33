"""The Python package on real frames: the streaming filter gives the command
line's frames, apply() keeps every frame and the audio, bad input raises
innermouth.Error naming the file, and Ctrl-C stops a run cleanly.

Needs the shared footage (../shared, or $INNERMOUTH_SHARED) and ffmpeg.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import innermouth

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("INNERMOUTH_SHARED", ROOT.parent / "shared"))
TALKING = SHARED / "data" / "talking"
TEETH = SHARED / "data" / "teeth" / "lacamoire_smile.jpg"
#: The command the package installs beside this interpreter.
EXE = Path(sys.executable).parent / "innermouth"


def skips_fail() -> bool:
    """Under CI, or with INNERMOUTH_REQUIRE_SHARED=1, a missing input fails."""
    return os.environ.get("CI") in ("true", "1") or os.environ.get(
        "INNERMOUTH_REQUIRE_SHARED"
    ) in ("1", "true")


def need(*paths: Path) -> None:
    for p in paths:
        if not p.exists():
            reason = f"{p} is absent (real-footage test needs ../shared)"
            if skips_fail():
                pytest.fail(reason + ": a missing input fails the run under CI")
            pytest.skip(reason)


def ffmpeg(*args: str) -> None:
    subprocess.run(["ffmpeg", "-v", "error", "-y", *args], check=True)


def decode(video: Path) -> list[np.ndarray]:
    """Every frame as H x W x 3 RGB, decoded as the library decodes."""
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0",
         "-show_entries", "stream=width,height", "-of", "csv=p=0", str(video)],
        check=True, capture_output=True, text=True,
    ).stdout.split(",")
    w, h = int(probe[0]), int(probe[1])
    raw = subprocess.run(
        ["ffmpeg", "-nostdin", "-v", "error", "-i", str(video), "-map", "0:v:0",
         "-fps_mode", "passthrough", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
        check=True, capture_output=True,
    ).stdout
    frames = np.frombuffer(raw, dtype=np.uint8).reshape(-1, h, w, 3)
    return list(frames)


def streams(video: Path) -> list[str]:
    out = subprocess.run(
        ["ffprobe", "-v", "error", "-show_entries", "stream=codec_type",
         "-of", "csv=p=0", str(video)],
        check=True, capture_output=True, text=True,
    ).stdout
    return out.split()


@pytest.fixture(scope="session")
def lips(tmp_path_factory: pytest.TempPathFactory) -> Path:
    source = TALKING / "vr_face1_man_suit.mp4"
    need(source)
    d = tmp_path_factory.mktemp("lips")
    short = d / "vr1.mp4"
    ffmpeg("-i", str(source), "-frames:v", "60", "-an", str(short))
    out = d / "lips.imdb"
    seen: list[int] = []
    report = innermouth.build_lip_db([short], out, persons=["vr1"],
                                     progress=lambda done, total: seen.append(done))
    assert out.exists() and report["entries"] > 10, report
    assert report["videos"][0]["person"] == "vr1"
    assert seen and seen[-1] == 60
    return out


def test_the_streaming_filter_gives_the_command_lines_frames(tmp_path: Path, lips: Path) -> None:
    clip, timing = TALKING / "sty_li.mp4", TALKING / "sty_li.phonemes.json"
    need(clip, timing, TEETH)
    short = tmp_path / "short.mp4"
    ffmpeg("-i", str(clip), "-frames:v", "30", "-an", str(short))
    out = tmp_path / "frames"
    cli = subprocess.run(
        [str(EXE), "apply", "--quiet", "--video", str(short),
         "--teeth", str(TEETH), "--lips", str(lips), "--timing", str(timing),
         "--out", str(out)],
        capture_output=True, text=True,
    )
    assert cli.returncode == 0, cli.stderr
    from PIL import Image

    written = [np.asarray(Image.open(p).convert("RGB")) for p in sorted(out.iterdir())]
    frames = decode(short)
    assert len(written) == len(frames) == 30

    # The clip's own frame rate (StyleTalk clips are 30 frames/s), as the
    # command line takes it from the video: the landmark smoothing uses it.
    f = innermouth.Filter(TEETH, lips, fps=30, timing=timing, frames=len(frames),
                          reference=frames)
    tongue = 0
    for k, (frame, want) in enumerate(zip(frames, written)):
        got = f.process(frame)
        assert got.shape == frame.shape and got.dtype == np.uint8
        assert np.array_equal(got, want), f"frame {k} differs from the command line's"
        tongue += f.last_tongue
    assert tongue > 0, "the timing showed a tongue"
    assert f.frames == 30
    # The input frames are left as they were.
    assert np.array_equal(frames[5], decode(short)[5])


def test_apply_keeps_every_frame_and_the_audio(tmp_path: Path, lips: Path) -> None:
    clip = TALKING / "hdtf_rd_radio2.mp4"
    need(clip, TEETH)
    short = tmp_path / "with_audio.mp4"
    ffmpeg("-i", str(clip), "-t", "2", str(short))
    assert "audio" in streams(short)
    out = tmp_path / "out.mp4"
    seen: list[tuple[int, object]] = []
    report = innermouth.apply(short, TEETH, out, lips=lips,
                              progress=lambda d, t: seen.append((d, t)))
    frames_in = len(decode(short))
    assert report["frames"] == frames_in == 50
    assert len(decode(out)) == frames_in
    assert streams(out).count("audio") == 1
    assert report["teeth_frames"] > 0
    assert seen[-1][0] == frames_in


def test_bad_input_raises_an_error_naming_the_file(tmp_path: Path) -> None:
    need(TEETH)
    corrupt = tmp_path / "corrupt.mp4"
    corrupt.write_bytes(b"\x00\x01 not a video" * 100)
    with pytest.raises(innermouth.Error, match="corrupt.mp4"):
        innermouth.apply(corrupt, TEETH, tmp_path / "o.mp4")
    assert not (tmp_path / "o.mp4").exists()

    timing = tmp_path / "bad.TextGrid"
    timing.write_text('File type = "ooTextFile"\nObject class = "TextGrid"\nxmin = banana\n')
    with pytest.raises(innermouth.InputError, match="bad.TextGrid"):
        innermouth.Filter(TEETH, None, fps=25, timing=timing)

    no_face = tmp_path / "grey.png"
    ffmpeg("-f", "lavfi", "-i", "color=c=gray:s=320x240", "-frames:v", "1", str(no_face))
    with pytest.raises(innermouth.NoFaceError, match="grey.png"):
        innermouth.Filter(no_face, None, fps=25)
    assert issubclass(innermouth.NoFaceError, innermouth.Error)

    db = tmp_path / "damaged.imdb"
    db.write_bytes(b"IMDB" + b"\xff" * 64)
    with pytest.raises(innermouth.Error, match="damaged.imdb"):
        innermouth.Filter(None, db, fps=25)

    with pytest.raises(innermouth.Error, match="shape"):
        innermouth.Filter(None, None, fps=25).process(np.zeros((4, 4), np.uint8))


def test_ctrl_c_stops_a_long_apply_and_leaves_no_output(tmp_path: Path) -> None:
    clip = TALKING / "fgnet_franck.mp4"
    need(clip, TEETH)
    out = tmp_path / "long.mp4"
    done: list[int] = []
    # Ctrl-C half a second after the first frames are reported: the set-up
    # (databases, landmark model) takes a few seconds, more on a busy
    # machine, and an interrupt that came before any frame would not show
    # that a running apply stops.
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))

    def progress(d: int, t: int) -> None:
        if not done:
            timer.start()
        done.append(d)

    try:
        with pytest.raises(KeyboardInterrupt):
            innermouth.apply(clip, TEETH, out, progress=progress)
    finally:
        timer.cancel()
    assert done and done[-1] < 4800, "stopped before the end"
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith("long")], list(tmp_path.iterdir())


def test_landmarks_of_an_image_and_of_an_array() -> None:
    need(TEETH)
    faces = innermouth.landmarks(TEETH)
    assert len(faces) == 1
    left, top, right, bottom = faces[0]["box"]
    pts = np.array(faces[0]["landmarks"])
    assert pts.shape == (68, 2)
    assert (pts[:, 0] > left - 40).all() and (pts[:, 0] < right + 40).all()
    from PIL import Image

    arr = np.asarray(Image.open(TEETH).convert("RGB"))
    # Pillow's JPEG decoder rounds a little differently from the library's.
    again = innermouth.landmarks(arr)
    assert len(again) == 1
    assert np.abs(np.array(again[0]["landmarks"]) - pts).max() <= 3
    assert innermouth.landmarks(np.zeros((64, 64, 3), np.uint8)) == []


def test_the_command_is_the_binarys() -> None:
    assert EXE.exists(), EXE
    exe = str(EXE)
    r = subprocess.run([exe, "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"innermouth {innermouth.__version__}"
    r = subprocess.run([exe, "apply", "--video", "/nonexistent.mp4", "--out", "/tmp/x.mp4"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "/nonexistent.mp4" in r.stderr
    r = subprocess.run([exe, "no-such-command"], capture_output=True, text=True)
    assert r.returncode == 2


def test_the_landmark_model_is_looked_for_in_the_documented_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    packaged = tmp_path / "pkg" / "shape_predictor_68_face_landmarks.dat"
    packaged.parent.mkdir()
    packaged.write_bytes(b"model")
    fake = type(sys)("face_recognition_models")
    fake.pose_predictor_model_location = lambda: str(packaged)  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "face_recognition_models", fake)
    monkeypatch.delenv("INNERMOUTH_LANDMARK_MODEL", raising=False)
    # The argument first.
    assert innermouth.landmark_model("given.dat") == "given.dat"
    # The system path next: the library finds it itself.
    monkeypatch.setattr(innermouth, "SYSTEM_LANDMARK_MODEL", packaged)
    assert innermouth.landmark_model() is None
    # Without a system model, the Python package's file.
    monkeypatch.setattr(innermouth, "SYSTEM_LANDMARK_MODEL", tmp_path / "absent.dat")
    assert innermouth.landmark_model() == str(packaged)
    # The environment variable comes before the package: the library reads it.
    monkeypatch.setenv("INNERMOUTH_LANDMARK_MODEL", str(tmp_path / "env.dat"))
    assert innermouth.landmark_model() is None


def test_ffmpeg_is_looked_for_in_the_documented_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    packaged = tmp_path / "pkg" / "ffmpeg-linux64-v4.2.2"
    packaged.parent.mkdir()
    packaged.write_bytes(b"")
    fake = type(sys)("imageio_ffmpeg")
    fake.get_ffmpeg_exe = lambda: str(packaged)  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", fake)
    # The environment variable first.
    monkeypatch.setenv("INNERMOUTH_FFMPEG", "/given/ffmpeg")
    assert innermouth.ffmpeg_binary() == "/given/ffmpeg"
    # Then the PATH.
    monkeypatch.delenv("INNERMOUTH_FFMPEG")
    system = tmp_path / "bin" / "ffmpeg"
    system.parent.mkdir()
    system.write_bytes(b"")
    system.chmod(0o755)
    monkeypatch.setenv("PATH", str(system.parent))
    assert innermouth.ffmpeg_binary() == str(system)
    # Without one on the PATH, the Python package's binary.
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert innermouth.ffmpeg_binary() == str(packaged)


def test_the_command_runs_with_pips_ffmpeg_alone(tmp_path: Path) -> None:
    """``pip install innermouth[standalone]`` on a machine without the
    Debian ffmpeg: imageio-ffmpeg's binary, with no ffprobe, runs the filter
    and keeps the audio."""
    try:
        import imageio_ffmpeg  # type: ignore[import-not-found]
    except ImportError:
        reason = "imageio-ffmpeg is not installed (scripts/python_test.sh installs it)"
        if skips_fail():
            pytest.fail(reason)
        pytest.skip(reason)
    clip = TALKING / "hdtf_rd_radio2.mp4"
    need(clip, TEETH)
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    short = tmp_path / "short.mp4"
    subprocess.run([exe, "-v", "error", "-y", "-i", str(clip), "-t", "1", str(short)], check=True)
    env = {k: v for k, v in os.environ.items() if k != "INNERMOUTH_FFMPEG"}
    # Only the environment's own programs: no system ffmpeg or ffprobe.
    env["PATH"] = str(EXE.parent)
    out = tmp_path / "out.mp4"
    run = subprocess.run(
        [str(EXE), "apply", "--video", str(short), "--teeth", str(TEETH), "--out", str(out)],
        env=env, capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    assert "25 frames" in run.stderr, run.stderr
    listing = subprocess.run(
        [exe, "-hide_banner", "-i", str(out)], capture_output=True, text=True
    ).stderr
    assert "512x512" in listing and "Audio: aac" in listing, listing
