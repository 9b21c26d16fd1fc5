import copy
import json
from pathlib import Path

import pytest

# The commands' module (the simulation, recorders, renderers) loads once per test process,
# here, not inside the first test that calls main(): the tests that time a refusal time the
# check, not that import (which ``apfcc2d --help`` never pays).
import apfcc2d.apps.commands  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ROOT / "worlds"

BASE = {
    "name": "t",
    "dt": 0.05,
    "duration": 5,
    "bounds": {"min": [-10, -10], "max": [10, 10]},
    "agents": [
        {"id": "a", "start": [-5, 0], "goal": [5, 0]},
        {"id": "b", "start": [5, 3], "goal": [-5, 3]},
    ],
    "obstacles": [
        {"id": "o", "position": [0, -5], "radius": 1.0},
        {"id": "p", "radius": 0.5, "waypoints": [[-3, 6], [3, 6]], "loop": True},
    ],
}


@pytest.fixture
def base_doc():
    return copy.deepcopy(BASE)


@pytest.fixture
def write_world(tmp_path):
    def write(doc, name="w.json"):
        p = tmp_path / name
        p.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
        return p

    return write


def cli_process(*args, cwd):
    """``python -m apfcc2d ARGS`` as a child process (for signals and tracebacks), running
    this checkout's apfcc2d whatever is installed (a relative PYTHONPATH would not follow
    the child into ``cwd``)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.Popen([sys.executable, "-m", "apfcc2d", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def probe(path):
    """ffmpeg's description of a media file (its codec, size, ...)."""
    import subprocess

    import imageio_ffmpeg

    r = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)],
                       capture_output=True, text=True)
    return r.stderr


def count_frames(path):
    """Frames OpenCV decodes from a video file."""
    import cv2

    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n
