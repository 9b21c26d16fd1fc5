"""The commands behind the command line (``apfcc2d.apps.cli`` parses, this module runs):
each ``cmd_*`` takes the parsed arguments and returns the exit status; ``dispatch`` turns
bad input, a full disk and signals into one line and the documented status
(``run_command``, which holds ``run`` and is loaded alone for it). It loads the
simulation, recorders and renderers, so ``apfcc2d --help`` never imports it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from apfcc2d.apps import compare, sweep
from apfcc2d.apps.cli_options import EXIT_INPUT
from apfcc2d.apps.paper import run_paper
from apfcc2d.apps.report import ReportError, write_report
from apfcc2d.apps.run_command import (
    EXIT_OK,
    UsageError,
    _err,
    _load,
    _out_dir,
    _robot_overrides,
    cmd_run,
    run_command,
)
from apfcc2d.apps.tables import count, format_table
from apfcc2d.apps.view import ViewError, write_view
from apfcc2d.planners import get_planner, planner_names
from apfcc2d.render.replay import RenderError, render_run
from apfcc2d.runfiles.outputs import (
    OutputError,
    claim_resumable,
    lock_dir,
    read_marker,
    written_here,
)
from apfcc2d.sim.simulation import check_runnable
from apfcc2d.world import WorldError, schema, with_planner
from apfcc2d.world.build import problems


def _planner_list(text: str) -> list[str]:
    """--planners apf,apfcc to names, each one registered."""
    names = [p.strip() for p in text.split(",") if p.strip()]
    for p in names:
        try:
            get_planner(p)
        except KeyError as e:
            raise UsageError(f"--planners: {e.args[0]}") from None
    if not names:
        raise UsageError("--planners: names no planner")
    return names


def _say_running(quiet: bool):
    """A progress callback that names each run on stderr (silent with --quiet)."""
    def say(what: str) -> None:
        if not quiet:
            print(f"running {what}", file=sys.stderr)

    return say


def _output_file(run_dir: Path, output: str | None, default: str, what: str) -> Path:
    """The file a command writes from a run folder (``-o``, else RUN_DIR/default), checked
    and its folder locked: never a file apfcc2d did not write."""
    if not run_dir.is_dir():
        raise UsageError(f"{run_dir}: not a folder")
    out = Path(output) if output else run_dir / default
    suffix = Path(default).suffix
    if out.suffix.lower() != suffix:
        raise UsageError(f"-o: {out}: the {what}; name it *{suffix}")
    if not out.parent.is_dir():
        raise UsageError(f"-o: {out}: the folder {out.parent} does not exist")
    if out.is_dir():
        raise UsageError(f"-o: {out}: is a folder")
    if (out.exists() or out.is_symlink()) and not written_here(out):
        raise UsageError(f"-o: {out}: exists and apfcc2d did not write it; not replacing it "
                         "(remove it or choose another name)")
    try:
        if read_marker(out.parent) is not None:
            lock_dir(out.parent)  # no two commands writing one run folder at once
    except OutputError as e:
        raise UsageError(str(e)) from None
    return out


def cmd_render(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir)
    out = _output_file(run_dir, args.output, "render.mp4", "video is an MP4")
    opts = {k: getattr(args, k) for k in ("width", "height", "fps", "speed", "trail_seconds")
            if getattr(args, k) is not None}
    for k, v in opts.items():
        if not math.isfinite(v) or v <= 0:
            raise UsageError(f"--{k.replace('_', '-')}: must be a finite number > 0, not {v}")
    for flag in ("show_cones", "show_forces", "show_sensing", "trails"):
        if getattr(args, flag) is not None:
            opts[flag] = getattr(args, flag)
    try:
        info = render_run(run_dir, out, opts, args.label or "")
    except RenderError as e:
        raise UsageError(str(e)) from None
    except (ValueError, KeyError, IndexError) as e:  # a truncated or foreign Parquet file
        why = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise UsageError(f"{run_dir}: cannot read the run's files ({why})") from None
    if not args.quiet:
        print(f"wrote {out}: {info['frames']} frames, {info['width']}x{info['height']} at "
              f"{info['fps']} fps, up to t = {info['t_end']:g} s")
    return EXIT_OK


def cmd_view(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir)
    out = _output_file(run_dir, args.output, "view.html", "viewer is an HTML page")
    if not math.isfinite(args.budget_mb) or args.budget_mb <= 0:
        raise UsageError(f"--budget-mb: must be a finite number > 0, not {args.budget_mb}")
    try:
        info = write_view(run_dir, out, args.budget_mb)
    except ViewError as e:
        raise UsageError(str(e)) from None
    except (ValueError, KeyError, IndexError) as e:  # a truncated or foreign Parquet file
        why = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise UsageError(f"{run_dir}: cannot read the run's files ({why})") from None
    kept = ("every step" if info["stride"] == 1 else
            f"one step in {info['stride']} of {info['steps']}")
    if not args.quiet:
        print(f"{info['frames']} frames ({kept}), {info['bytes'] / 1e6:.1f} MB")
    print(f"wrote {out}")
    return EXIT_OK


def cmd_validate(args: argparse.Namespace) -> int:
    """Each file: ok with its sizes, or every problem found, one line each."""
    bad = 0
    for path in args.worlds:
        w, found = problems(path)
        for line in found:
            _err(f"{path}: {line}")
        if w is None:
            bad += 1
            continue
        print(f"{path}: ok ({count(len(w.agents), 'agent')}, "
              f"{count(len(w.obstacles), 'obstacle')}, {count(w.steps, 'step')} of "
              f"{w.dt:g} s, {count(w.substeps, 'substep')})")
    return EXIT_INPUT if bad else EXIT_OK


def cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(schema(), indent=2))
    return EXIT_OK


def cmd_planners(args: argparse.Namespace) -> int:
    for name in planner_names():
        info = get_planner(name)
        print(f"{name}: {info.doc}")
        for k, p in info.params.items():
            print(f"    {k} = {json.dumps(p.default)}: {p.doc}")
    return EXIT_OK


def cmd_paper(args: argparse.Namespace) -> int:
    worlds = Path(args.worlds)
    for name in ("paper_local_minimum.json", "paper_smoothness.json"):
        if not (worlds / name).is_file():
            raise UsageError(f"--worlds: {worlds / name} not found (run from the checkout, "
                             "or point --worlds at its worlds/ folder)")
        _load(str(worlds / name))
    out_dir = _out_dir(Path(args.output), args.force, "paper", [str(worlds)])

    res = run_paper(out_dir, worlds, _say_running(args.quiet))
    p = res["table"]["paper"]
    rows = [["paper", p["E_apf"], p["E_apfcc"], p["ratio"]]]
    for reading, s in res["table"]["smoothness"].items():
        rows.append([reading, s["E_apf"], s["E_apfcc"], s["ratio"]])
    if not args.quiet:
        print(format_table(["reading", "E_APF", "E_APF-CC", "ratio"], rows))
    print(f"wrote {out_dir}: {', '.join(res['files'])}")
    return EXIT_OK


def _cannot_run(worlds: list, planners: list[str]) -> set[tuple[str, str]]:
    """The (world, planner) pairs that cannot run, each said in one line and left out; a
    planner that can run none of the worlds is refused (UsageError)."""
    skip: set[tuple[str, str]] = set()
    for p in planners:
        errors = []
        for w in worlds:
            try:
                check_runnable(with_planner(w, p))
            except WorldError as e:
                errors.append(e)
                skip.add((w.name, p))
        if errors and len(errors) == len(worlds):
            raise UsageError(f"--planners {p}: {errors[0]}")
    for w in worlds:
        for p in planners:
            if (w.name, p) in skip:
                print(f"apfcc2d: not running {p} on {w.name}: it cannot run there "
                      f"(apfcc2d run {w.name} --planner {p} says why)", file=sys.stderr)
    return skip


def cmd_compare(args: argparse.Namespace) -> int:
    planners = _planner_list(args.planners)
    worlds = [_robot_overrides(_load(w), args) for w in args.worlds]


    skip = _cannot_run(worlds, planners)
    out_dir = _out_dir(Path(args.output), args.force, "compare", args.worlds)
    rows = compare.compare(worlds, planners, _say_running(args.quiet), skip)
    cols = ["world", "planner", "success", "arrived", "contacts", "min_clearance",
            "time_all_arrived", "path_length", "E"]
    if not args.quiet:
        print(format_table(["world", "planner", "success", "arrived", "contacts", "min clear",
                            "time [s]", "length", "E"],
                           [[r[c] if c != "arrived" else f"{r['arrived']}/{r['agents']}"
                             for c in cols] for r in rows]))
    files = compare.write(rows, out_dir)
    print(f"wrote {out_dir}: {', '.join(files)}")
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:


    planners = _planner_list(args.planners)
    try:
        seeds = sweep.parse_seeds(args.seeds)
        sets = {**sweep.parse_sets(args.set or []),
                **sweep.parse_robot_sets(args.kinematics, args.sensing)}
    except sweep.SweepError as e:
        raise UsageError(str(e)) from None
    for w in args.worlds:
        _load(w)
    if args.jobs < 0:
        raise UsageError("-j: must be >= 0 (0: one per core)")
    workers = args.jobs or os.cpu_count() or 1
    bars = []

    def start(total: int, done: int) -> None:
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bars.append(tqdm(total=total, initial=done, unit="run", desc="sweep"))

    try:
        sweep.check_sweep(args.worlds, planners, seeds, sets, args.scheduler)
        for w in sweep.seedless(args.worlds, planners, seeds, sets):
            print(f"note: {w} uses no randomness (no generator, no noise): its "
                  f"{len(seeds)} seeds are {len(seeds)} identical runs")
        out = Path(args.output)
        if out.is_dir() and not out.is_symlink():
            sweep.read_results(out / "results.csv")  # an earlier sweep's, before marking it
        claim_resumable(out, "sweep", "results.csv")
        res = sweep.run_sweep(Path(args.output), args.worlds, planners, seeds, sets, workers,
                              args.scheduler, args.video, on_start=start,
                              on_row=lambda row: [b.update(1) for b in bars])
    except (sweep.SweepError, OutputError) as e:
        raise UsageError(str(e)) from None
    for b in bars:
        b.close()
    cols = [c for c in res.summary[0] if not c.endswith("_sd")] if res.summary else []
    if not args.quiet:
        print(format_table(cols, [[r[c] for c in cols] for r in res.summary]))
    where = f"Dask {args.scheduler}" if args.scheduler else f"{workers} process(es)"
    print(f"{count(res.ran, 'run')} in {res.wall:.1f} s on {where}; {res.errors} failed; "
          f"wrote {args.output}: {', '.join(res.files)}")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    try:
        path = write_report(Path(args.folder))
    except ReportError as e:
        raise UsageError(str(e)) from None
    print(f"wrote {path}")
    return EXIT_OK


RUNNERS = {"run": cmd_run, "render": cmd_render, "view": cmd_view, "validate": cmd_validate,
           "schema": cmd_schema, "paper": cmd_paper, "compare": cmd_compare,
           "sweep": cmd_sweep, "report": cmd_report, "planners": cmd_planners}


def dispatch(args: argparse.Namespace) -> int:
    """Run the parsed command (``run_command.run_command``'s handling of errors and
    signals)."""
    return run_command(args, RUNNERS)
