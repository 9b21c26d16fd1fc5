"""The ``run`` command and what every command shares: ``apfcc2d.apps.cli`` loads this
module alone for ``apfcc2d run`` (the other commands' module, ``commands``, and what it
brings, the sweep, report, viewer and paper, cost a run's start-up some 10 ms) and
``commands`` for the others. ``run_command`` turns bad input, a full disk and signals into
one line and the documented status.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from apfcc2d.apps.cli_options import (
    EXIT_INPUT,
    Interrupted,
    StopFlag,
    parse_values,
    raise_on_signals,
)
from apfcc2d.apps.tables import summary_text
from apfcc2d.planners import get_planner
from apfcc2d.recording.runner import run
from apfcc2d.runfiles.outputs import (
    CLAIMED,
    OutputError,
    choose_out_dir,
    read_marker,
    release_locks,
    remove_partials,
)
from apfcc2d.sim.simulation import check_runnable
from apfcc2d.world import WorldError, load, with_planner
from apfcc2d.world.errors import safe_text
from apfcc2d.world.robot import with_kinematics, with_sensing

EXIT_OK, EXIT_EXPECT = 0, 1


class UsageError(Exception):
    pass


def _err(msg: str) -> None:
    """One line on stderr; nothing from a file reaches the terminal raw (no escapes)."""
    print(f"apfcc2d: {safe_text(msg, limit=1000)}", file=sys.stderr)


def _load(path: str, values: dict[str, Any] | None = None):
    try:
        return load(path, values)
    except WorldError as e:
        raise UsageError(f"{path}: {e}") from None


def _out_dir(wanted: Path, force: bool, kind: str, keep: list[str] | tuple = ()) -> Path:
    """The output folder, claimed: ``wanted``, or a new numbered one beside it (said on
    stdout). ``keep``: the inputs, whose folder --force never replaces."""
    try:
        out = choose_out_dir(wanted, force=force, kind=kind,
                             keep=tuple(Path(k) for k in keep))
    except OutputError as e:
        raise UsageError(str(e)) from None
    if os.path.abspath(out) != os.path.abspath(wanted):
        what = ("holds an earlier run" if read_marker(wanted) is not None else
                "holds files apfcc2d did not write")
        print(f"{wanted} {what}: wrote {out} instead"
              + (" (--force replaces it)" if what.startswith("holds an") else ""))
    return out


def _world_for_run(args: argparse.Namespace):
    """The world to run: loaded, with --planner applied, and runnable (or UsageError)."""
    try:
        values = parse_values(args.set or [])
    except ValueError as e:
        raise UsageError(str(e)) from None
    world = _load(args.world, values)
    if args.planner:
        try:
            get_planner(args.planner)
        except KeyError as e:
            raise UsageError(f"--planner: {e.args[0]}") from None
        world = with_planner(world, args.planner)
    world = _robot_overrides(world, args)
    try:
        check_runnable(world)
    except WorldError as e:
        raise UsageError(f"{args.world}: {e}") from None
    return world


def _robot_overrides(world, args: argparse.Namespace):
    """--kinematics and --sensing, applied as --planner is."""
    try:
        if getattr(args, "kinematics", None):
            world = with_kinematics(world, args.kinematics)
        if getattr(args, "sensing", None):
            world = with_sensing(world, args.sensing)
    except WorldError as e:
        raise UsageError(f"--{str(e).split('.')[0].split(':')[0]}: {e}") from None
    return world


def _time_bar(quiet: bool, world):
    """A progress bar in simulated seconds on a terminal (None otherwise), and its callback."""
    if quiet or not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=round(world.duration, 6), unit="s", desc=world.name,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} sim s "
               "[{elapsed}<{remaining}]")

    def progress(t: float) -> None:
        bar.n = min(t, bar.total)
        bar.refresh() if int(t / world.dt) % 20 == 0 else None

    return bar, progress


def _finish_bar(bar, m: dict[str, Any]) -> None:
    """The bar counts to the world's duration, but a run ends as soon as every agent has
    arrived: a finished run's bar ends at 100% of the time it took, not stopped at 30%."""
    if bar is None:
        return
    if not m["interrupted"] and m["t_end"] > 0:
        bar.total = bar.n = m["t_end"]
        bar.refresh()
    bar.close()


def _report_run(m: dict[str, Any], files: list[str], out_dir: Path, quiet: bool,
                signum: int) -> int:
    """Print a finished run's outcome; its exit status."""
    if signum and not m["interrupted"]:  # a signal after the last step: files complete
        _err(f"interrupted by signal {signum} after the run; its files are complete in "
             f"{out_dir}")
        return 128 + signum
    if m["interrupted"]:
        _err(f"interrupted by signal {m['signal']} at t = {m['t_end']:.2f} s; the results so "
             f"far are in {out_dir}: {', '.join(files)}")
        return 128 + int(m["signal"])
    if not quiet:
        print(summary_text(m))
    for note in m["notes"]:
        print(f"note: {note}")
    print(f"wrote {out_dir}: {', '.join(files)}")
    failed = [c for c in m["expect"]["checks"] if not c["ok"]]
    for c in failed:
        print(f"expectation failed: {c['key']}: wanted {c['want']}, got {c['got']}")
    return EXIT_EXPECT if failed else EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    world = _world_for_run(args)
    out_dir = _out_dir(Path(args.output) if args.output else Path("runs") / world.name,
                       args.force, "run", [args.world])
    bar, progress = _time_bar(args.quiet, world)
    with StopFlag() as stop:
        try:  # run() refuses what only a run can find (a missing extra) before writing
            result = run(world, out_dir, video=not args.no_video, progress=progress, stop=stop,
                         trajectory=args.trajectory, cones_every=args.cones_every)
        except WorldError as e:
            raise UsageError(f"{args.world}: {e}") from None
    _finish_bar(bar, result.metrics)
    return _report_run(result.metrics, result.files, out_dir, args.quiet, stop.signum)


def _os_problem(e: OSError, folder: Path | None) -> str:
    """An OSError as ``path: problem`` (the path as given, or the output folder being
    written; the system's words)."""
    where = e.filename if e.filename is not None else (folder or "(output)")
    return f"{where}: {e.strerror or type(e).__name__}"


def run_command(args: argparse.Namespace, runners: dict[str, Callable[..., int]]) -> int:
    """Run the parsed command (its function in ``runners``); bad input, OS errors and
    signals become one line and the documented exit status, and no half-written file is
    left."""
    try:
        with raise_on_signals():
            return int(runners[args.fn](args))
    except UsageError as e:
        _err(str(e))
        return EXIT_INPUT
    except BrokenPipeError:  # the reader went away (`apfcc2d planners | head`): no traceback

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as e:  # a full disk, a read-only folder, a name too long: one line
        where = CLAIMED[-1] if CLAIMED else None
        remove_partials()
        _err(_os_problem(e, where))
        return EXIT_INPUT
    except (Interrupted, KeyboardInterrupt) as e:  # before or between the step loops
        remove_partials()
        signum = e.signum if isinstance(e, Interrupted) else 2
        _err(f"interrupted by signal {signum}; every file written is complete, no "
             "half-written file is left")
        return 128 + signum
    finally:
        release_locks()


def dispatch(args: argparse.Namespace) -> int:
    """``apfcc2d run``: the command alone, handled as every command is."""
    return run_command(args, {"run": cmd_run})
