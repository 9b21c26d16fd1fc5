"""Argument-parser pieces the commands share: one-line errors, output options, robot
overrides, and the longer option sets of ``render`` and ``sweep``."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
from collections.abc import Iterator
from typing import Any

from apfcc2d.presets import KINEMATICS, SENSING_PRESETS

EXIT_INPUT = 2
#: MB of recorded arrays ``apfcc2d view`` keeps before compression (the page is about a
#: third of it)
BUDGET_MB = 24.0


class Formatter(argparse.HelpFormatter):
    """Help that shows each option's default (unless its text already says it, or it has
    none to show)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        if ("default" in text or d in (None, False, argparse.SUPPRESS)
                or isinstance(d, bool) or not action.option_strings):
            return text
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) and help that shows defaults."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_INPUT, f"apfcc2d: {message} (see --help)\n")


def output_options(p: argparse.ArgumentParser, default: str | None,
                    help: str = "output folder", force: bool = True) -> None:
    """-o, --quiet and --force, the same on every command that writes a folder (a sweep
    resumes into its folder, so it has no --force)."""
    p.add_argument("-o", "--output", default=default, help=help)
    p.add_argument("--quiet", action="store_true",
                   help="no progress and no table: only the files written and any problem")
    if force:
        p.add_argument("--force", action="store_true", help="replace an existing output folder")


def robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kinematics", choices=list(KINEMATICS),
                   help="move every agent by this model (its default limits)")
    p.add_argument("--sensing", choices=list(SENSING_PRESETS),
                   help="perception preset for every agent (noisy: noise 0.05 m, estimated "
                   "velocities, latency 0.1 s, fov 240)")


def parse_values(items: list[str]) -> dict[str, Any]:
    """``run --set``: ['planner.lead=1.25', 'seed=3'] to {'planner.lead': 1.25, 'seed': 3},
    each value read as JSON (else as text); ValueError names the item and the problem."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip() or "" in key.split("."):
            raise ValueError(f"--set: {item!r} is not like planner.lead=1.25")
        if key.split(".")[0] in ("agents", "obstacles", "generate"):
            raise ValueError(f"--set: {key}: a list of the world file; edit the file")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text.strip()
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"--set: {key}: {text} is not a finite number")
        out[key] = value
    return out


def render_options(rd: argparse.ArgumentParser) -> None:
    """The options of ``apfcc2d render``: the world's render block, overridden."""
    rd.add_argument("run_dir", metavar="RUN_DIR",
                    help="a run folder (world.json, trajectory.parquet or .csv, steps.parquet)")
    rd.add_argument("-o", "--output", help="the MP4 to write (default RUN_DIR/render.mp4)")
    rd.add_argument("--width", type=int, help="pixels (default: the world's render.width)")
    rd.add_argument("--height", type=int, help="pixels (default: the world's render.height)")
    rd.add_argument("--fps", type=int, help="video frames per second")
    rd.add_argument("--speed", type=float, help="simulated seconds per video second")
    rd.add_argument("--trail-seconds", type=float, help="trail length (simulated s)")
    for flag, what in (("cones", "each agent's active collision cones"),
                       ("forces", "each agent's planner command"),
                       ("sensing", "fields of view, perceived bodies and lidar rays "
                                   "(as recorded)")):
        g = rd.add_mutually_exclusive_group()
        g.add_argument(f"--show-{flag}", dest=f"show_{flag}", action="store_true",
                       default=None, help=f"draw {what}")
        g.add_argument(f"--no-{flag}", dest=f"show_{flag}", action="store_false",
                       help=f"do not draw {what}")
    g = rd.add_mutually_exclusive_group()
    g.add_argument("--trails", dest="trails", action="store_true", default=None,
                   help="draw fading trails")
    g.add_argument("--no-trails", dest="trails", action="store_false", help="no trails")
    rd.add_argument("--label", help="the status line's name (default: the world's name)")
    rd.add_argument("--quiet", action="store_true", help="print nothing on success")


def sweep_options(sw: argparse.ArgumentParser) -> None:
    """The options of ``apfcc2d sweep``."""
    sw.add_argument("worlds", nargs="+", metavar="WORLD",
                    help="world files (JSON); every one runs under every combination")
    sw.add_argument("--planners", default="apfcc", help="comma-separated planner names")
    sw.add_argument("--seeds", default="0", help="e.g. 0-99 or 1,2,5")
    sw.add_argument("--set", action="append", metavar="KEY=V1,V2",
                    help="sweep a value, e.g. planner.mu=0.5,1,2 (repeatable)")
    sw.add_argument("--kinematics", metavar="MODELS",
                    help="sweep the agents' model, e.g. holonomic,unicycle (each at its "
                    "default limits, as run --kinematics)")
    sw.add_argument("--sensing", metavar="PRESETS",
                    help="sweep a perception preset, e.g. exact,noisy (as run --sensing)")
    sw.add_argument("-j", "--jobs", type=int, default=0,
                    help="worker processes (default 0: one per core)")
    sw.add_argument("--scheduler", help="a Dask scheduler address (tcp://host:8786), or "
                    "'local' for an in-process cluster")
    sw.add_argument("--video", action="store_true", help="keep every run's video")
    output_options(sw, "runs/sweep", "output folder (resumable: a rerun skips finished runs)",
                    force=False)


class Interrupted(BaseException):
    """SIGTERM (or SIGINT) outside the step loop: the command stops where it is."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _raise(signum, frame) -> None:
    raise Interrupted(signum)


@contextlib.contextmanager
def raise_on_signals() -> Iterator[None]:
    """SIGTERM and SIGINT raise Interrupted (loading, building, writing a table), so a long
    phase outside the step loop stops at once instead of running on."""
    old = {sig: signal.signal(sig, _raise) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


class StopFlag:
    """SIGINT and SIGTERM set a flag that the step loop polls, so a signal never lands in
    the middle of writing a file; a second signal exits at once. Until the loop first polls
    (the world and its physics are still being built) a signal raises Interrupted."""

    def __init__(self) -> None:
        self.signum = 0
        self.polled = False
        self._old: dict[int, Any] = {}

    def __call__(self) -> int:
        self.polled = True
        return self.signum

    def _handle(self, signum, frame) -> None:
        if not self.polled:
            raise Interrupted(signum)
        if self.signum:
            raise SystemExit(128 + signum)
        self.signum = signum

    def __enter__(self) -> StopFlag:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
