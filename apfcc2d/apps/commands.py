"""The commands behind the command line (``apfcc2d.apps.cli`` parses, this module runs):
each ``cmd_*`` takes the parsed arguments and returns the exit status; ``dispatch`` turns
bad input, a full disk and signals into one line and the documented status. It loads the
simulation, recorders and renderers, so ``apfcc2d --help`` never imports it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from apfcc2d.apps import compare, sweep
from apfcc2d.apps.cli_options import (
    EXIT_INPUT,
    Interrupted,
    StopFlag,
    parse_values,
    raise_on_signals,
)
from apfcc2d.apps.paper import run_paper
from apfcc2d.apps.report import ReportError, write_report
from apfcc2d.apps.tables import count, format_table, summary_text
from apfcc2d.apps.view import ViewError, write_view
from apfcc2d.planners import get_planner, planner_names
from apfcc2d.recording.runner import run
from apfcc2d.render.replay import RenderError, render_run
from apfcc2d.runfiles.outputs import (
    CLAIMED,
    OutputError,
    choose_out_dir,
    claim_resumable,
    lock_dir,
    read_marker,
    release_locks,
    remove_partials,
    written_here,
)
from apfcc2d.sim.simulation import check_runnable
from apfcc2d.world import WorldError, load, schema, with_planner
from apfcc2d.world.build import problems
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


def _say_running(quiet: bool):
    """A progress callback that names each run on stderr (silent with --quiet)."""
    def say(what: str) -> None:
        if not quiet:
            print(f"running {what}", file=sys.stderr)

    return say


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


def _os_problem(e: OSError, folder: Path | None) -> str:
    """An OSError as ``path: problem`` (the path as given, or the output folder being
    written; the system's words)."""
    where = e.filename if e.filename is not None else (folder or "(output)")
    return f"{where}: {e.strerror or type(e).__name__}"


def dispatch(args: argparse.Namespace) -> int:
    """Run the parsed command; bad input, OS errors and signals become one line and the
    documented exit status, and no half-written file is left."""
    try:
        with raise_on_signals():
            return int(RUNNERS[args.fn](args))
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


