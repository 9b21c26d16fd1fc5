"""Command line: argument parsing, output folders, progress, summary, exit codes.

Exit status: 0 the world's expectations hold, 1 they do not, 2 bad input (one line on
stderr naming the file, field and problem), 130 / 143 interrupted by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os

from apfcc2d import __version__
from apfcc2d.apps.cli_options import (
    BUDGET_MB,
    Parser,
    output_options,
    render_options,
    robot_options,
    sweep_options,
)

#: the module that runs the commands, loaded only once the arguments are parsed, so that
#: ``apfcc2d --help`` (or a usage error) imports neither numpy nor the simulation
COMMANDS_MODULE = "apfcc2d.apps.commands"
#: ``apfcc2d run``'s own module: a run does not load the other commands (sweep, report,
#: viewer, paper: some 10 ms of start-up)
RUN_MODULE = "apfcc2d.apps.run_command"
#: the program's young-generation threshold for the cyclic collector (Python's is 700): its
#: start-up (numpy, pyarrow, pymunk, then numba and matplotlib) makes objects that nearly
#: all live to the end, which collections every 700 only walk again (0.03 s CPU of a
#: Circle-250 run); a step's objects die by their reference counts
PROGRAM_YOUNG = 50_000
#: BLAS threads for the program, unless the environment says: OpenBLAS (numpy's and
#: scipy's, each its own) starts a thread per core at import, and a run's arrays are
#: (n, 2), never a product that a second thread would share (0.05 s CPU at start-up)
BLAS_THREADS = "1"


def _cones_every(text: str) -> int:
    """--cones-every K: a whole number >= 0."""
    try:
        k = int(text)
    except ValueError:
        k = -1
    if k < 0:
        raise argparse.ArgumentTypeError(f"wants a whole number >= 0, got {text!r}")
    return k



DESCRIPTION = """\
apfcc2d simulates robots that avoid each other, moving obstacles, walls and pedestrians
with the fused artificial potential field + collision cone method (APF-CC), in a pymunk
2D world, and writes each run to a folder: an H.264 video, metrics.json, the trajectory
and plots. Start with: apfcc2d run worlds/crossing.json"""

EPILOG = """\
exit status: 0 done (a run: the world's expectations hold), 1 a run's expectations fail,
2 bad input (one line on stderr naming the file, field and problem), 130 / 143
interrupted by SIGINT / SIGTERM. 'apfcc2d COMMAND --help' describes each command."""

COMMANDS = {  # name: (one line for the list, the command's own description)
    "run": ("run a world: video, metrics, trajectory, plots",
            "Simulate one world file and write its run folder: video.mp4, metrics.json, "
            "trajectory.parquet, steps.parquet, world.json, paths.png and forces.png. Exit 1 "
            "if the world's expect block does not hold."),
    "render": ("draw a recorded run's video again, from its files",
               "Draw a run folder's video again from its recorded files, without simulating: "
               "at another size, frame rate or speed, or with cones, forces or sensing."),
    "view": ("replay a recorded run in the browser: one self-contained HTML page",
             "Write RUN_DIR/view.html, one page that replays the run from its recorded files "
             "in any browser, from file:// (no server, no network): play, pause, speed, a "
             "time slider and frame stepping; click a body to follow it and read its id, "
             "speed, goal, cones, APF terms and command; trails, cones, sensing and lidar; "
             "its clearance and speed over time. A long or large run keeps every k-th step "
             "(the page says so)."),
    "validate": ("check world files",
                 "Check world files against the format; every problem of a file is one line, "
                 "FILE: field.path: problem. Exit 2 if any file is refused."),
    "schema": ("print the JSON Schema of the world format",
               "Print the JSON Schema of the world format (with every registered planner's "
               "parameters)."),
    "paper": ("reproduce the seed paper's experiments: report, figures",
              "Run the seed paper's local-minimum and smoothness experiments with APF and "
              "APF-CC under both readings of the repulsion distance; write report.md, "
              "Figures 2-7 and two videos."),
    "compare": ("run worlds with several planners; table, CSV, markdown",
                "Run every world with every planner (no video) and set them side by side: a "
                "table, compare.csv and compare.md."),
    "sweep": ("many runs: worlds x planners x seeds x values",
              "Run worlds x planners x seeds x swept values in parallel; write results.csv "
              "(one row per run, resumable), summary.csv, summary.md and plots."),
    "report": ("one self-contained report.html for a run or sweep folder",
               "Write report.html into a run or sweep folder: one self-contained page."),
    "planners": ("list planners and their parameters",
                 "List the registered planners, each parameter with its default."),
}


def _command(sub, name: str):
    """A subcommand's parser, with its one line and its description."""
    short, long = COMMANDS[name]
    return sub.add_parser(name, help=short, description=long)


def build_parser() -> argparse.ArgumentParser:
    """The whole command line; every level's --help says what it does, with defaults."""
    p = Parser(prog="apfcc2d", description=DESCRIPTION, epilog=EPILOG)
    p.add_argument("--version", action="version", version=f"apfcc2d {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser,
                           metavar="COMMAND")
    r = _command(sub, "run")
    r.add_argument("world", metavar="WORLD", help="the world file (JSON; see docs/world-format.md)")
    output_options(r, None, "output folder (default runs/<world name>)")
    r.add_argument("--planner", help="plan every agent with this planner (default: as the "
                   "world says; see 'apfcc2d planners')")
    robot_options(r)
    r.add_argument("--no-video", action="store_true", help="skip the MP4")
    r.add_argument("--trajectory", choices=("parquet", "csv", "none"), default="parquet",
                   help="trajectory file format (csv for small runs; none for no "
                   "trajectory, plots or later render)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="set one value of the world for this run, e.g. planner.lead=1.25, "
                   "seed=3 or dt=0.05 (repeatable; planner.KEY reaches every agent's "
                   "planner; world.json records the result; 'apfcc2d sweep --set' runs "
                   "several values)")
    r.add_argument("--cones-every", type=_cones_every, default=1, metavar="K",
                   help="record the active cones in steps.parquet every K-th step (0: "
                   "never; a later 'apfcc2d render' draws cones on those steps only)")
    r.set_defaults(fn="run")
    rd = _command(sub, "render")
    render_options(rd)
    rd.set_defaults(fn="render")
    vw = _command(sub, "view")
    vw.add_argument("run_dir", metavar="RUN_DIR",
                    help="a run folder (world.json, trajectory.parquet or .csv, steps.parquet)")
    vw.add_argument("-o", "--output", help="the page to write (default RUN_DIR/view.html)")
    vw.add_argument("--budget-mb", type=float, default=BUDGET_MB,
                    help="MB of recorded arrays the page keeps before compression; a run "
                    "that needs more keeps every k-th step")
    vw.add_argument("--quiet", action="store_true", help="print only the file written")
    vw.set_defaults(fn="view")
    v = _command(sub, "validate")
    v.add_argument("worlds", nargs="+", metavar="WORLD", help="world files to check")
    v.set_defaults(fn="validate")
    _command(sub, "schema").set_defaults(fn="schema")
    pa = _command(sub, "paper")
    output_options(pa, "runs/paper")
    pa.add_argument("--worlds", default="worlds", help="folder with the paper_*.json worlds")
    pa.set_defaults(fn="paper")
    c = _command(sub, "compare")
    c.add_argument("worlds", nargs="+", metavar="WORLD", help="world files to compare")
    c.add_argument("--planners", default="apf,apfcc", help="comma-separated planner names")
    robot_options(c)
    output_options(c, "runs/compare")
    c.set_defaults(fn="compare")
    sw = _command(sub, "sweep")
    sweep_options(sw)
    sw.set_defaults(fn="sweep")
    rp = _command(sub, "report")
    rp.add_argument("folder", help="a run folder or a sweep folder")
    rp.set_defaults(fn="report")
    _command(sub, "planners").set_defaults(fn="planners")
    return p


def _program_start() -> None:
    """The program's own settings, before numpy loads (``PROGRAM_YOUNG``,
    ``BLAS_THREADS``); a caller of ``main(argv)`` keeps its own."""
    old = gc.get_threshold()
    gc.set_threshold(max(old[0], PROGRAM_YOUNG), *old[1:])
    os.environ.setdefault("OPENBLAS_NUM_THREADS", BLAS_THREADS)


def main(argv: list[str] | None = None) -> int:
    """Parse, then hand the arguments to the command (its exit status). Without ``argv``
    this is the program (the ``apfcc2d`` script, ``python -m apfcc2d``), which ends on
    return: its objects are frozen first, so that the interpreter's last collection walks
    none of them (0.3 s CPU after a Circle-250 run, with numba's and matplotlib's)."""
    args = build_parser().parse_args(argv)
    module = RUN_MODULE if args.fn == "run" else COMMANDS_MODULE
    if argv is None:
        _program_start()
    status = importlib.import_module(module).dispatch(args)
    if argv is None:
        gc.freeze()
    return status


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.exit(main())
