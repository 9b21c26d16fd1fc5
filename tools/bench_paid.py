"""What a user pays, through the CLI (issue 23): start-up, small worlds warm with and without
numba, a busy core, the first run from a cold numba cache, the Circle runs on one thread
and on numba's default against pyrvo, free flow per step, and the trajectory's size.

    python tools/bench_paid.py [--quick] [--write] [--only small|startup|cold|circles]

Every measurement is its own ``apfcc2d`` process, as a user runs it, with Python's bytecode
cache on (an installed package has it; PYTHONDONTWRITEBYTECODE is dropped for the
children). ``--write`` puts the tables into docs/benchmarks.md (between ``<!-- paid -->``
and ``<!-- /paid -->``, each under the command that made it, naming the commit) and the raw
results into ``RAW`` beside it; tests/test_paid.py checks that the two agree.
``--quick`` runs every kind of measurement once on small cases, to check the tool (its
numbers are no results; it never writes). ``--only PART`` measures one part alone and
prints its rows (never writes; ``--only small`` with ``--worlds a,b`` only those worlds,
``[fast]`` against ``APFCC2D_NUMBA=0`` run by run, without the busy core). Take results on
a quiet machine only.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from bench import T_FREE, measure  # noqa: E402
from bench_cli import run_cli, world  # noqa: E402

PAGE, RAW = ROOT / "docs" / "benchmarks.md", ROOT / "docs" / "benchmarks_paid.json"
START, END = "<!-- paid -->", "<!-- /paid -->"
PLACE = "<!-- paid tables: python tools/bench_paid.py --write puts them here -->"
HEAVY = ("matplotlib", "pyarrow", "shapely", "scipy", "numba", "cv2")
SMALL = 16  # agents: the small worlds of target 2
CAPS = {250: 2000.0, 1000: 4000.0}


def env(**extra: str) -> dict[str, str]:
    """The children's environment: a user's (bytecode cache on) plus ``extra``."""
    e = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**e, **extra}


def cli() -> list[str]:
    """The ``apfcc2d`` console script of this interpreter's environment."""
    script = Path(sys.executable).parent / "apfcc2d"
    return [str(script)] if script.exists() else [sys.executable, "-m", "apfcc2d"]


def timed(args: list[str], e: dict[str, str]) -> tuple[float, str]:
    """Wall seconds of one process and its stderr (it must succeed: exit 0 or 1)."""
    t0 = time.perf_counter()
    r = subprocess.run(args, cwd=ROOT, env=e, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(args)}: exit {r.returncode}: {r.stderr.strip()[-300:]}")
    return wall, r.stderr


# a core kept busy until its parent (this benchmark) ends, even if the benchmark is killed
SPIN = "import os\nparent = os.getppid()\nwhile os.getppid() == parent:\n    pass\n"


class Busy:
    """Another process busy on one core while the block runs (ended by its own pid, or by
    this process's end, however it ends)."""

    def __enter__(self) -> Busy:
        self.proc = subprocess.Popen([sys.executable, "-c", SPIN])
        time.sleep(0.3)
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.kill()
        self.proc.wait()


def run_rounds(path: Path, settings: dict[str, dict[str, str]], repeat: int,
               busy: bool = False) -> dict[str, list[float]]:
    """Wall seconds of ``apfcc2d run WORLD --no-video --trajectory none`` under each setting,
    warm, in ``repeat`` rounds that run every setting once, back to back: a round's runs
    share the machine's state, so their ratio is fair where the load drifts."""
    with tempfile.TemporaryDirectory() as d:
        args = [*cli(), "run", str(path), "--no-video", "--trajectory", "none", "-o",
                str(Path(d) / "run"), "--force", "--quiet"]
        for e in settings.values():
            timed(args, e)  # warm: bytecode and numba's cache filled
        out: dict[str, list[float]] = {k: [] for k in settings}
        with Busy() if busy else contextlib.nullcontext():
            for _ in range(repeat):
                for k, e in settings.items():
                    out[k].append(timed(args, e)[0])
        return out


def modules(path: Path, e: dict[str, str]) -> set[str]:
    """Every module a run of the world imports (``-X importtime``)."""
    with tempfile.TemporaryDirectory() as d:
        args = [sys.executable, "-X", "importtime", "-m", "apfcc2d", "run", str(path),
                "--no-video", "--trajectory", "none", "-o", str(Path(d) / "r"), "--quiet"]
        log = timed(args, e)[1]
    return set(re.findall(r"import time:\s+\d+ \|\s+\d+ \|\s*(\S+)", log))


def loads_numba(names: set[str]) -> bool:
    """Whether a run imported numba: any of its modules (``-X importtime`` need not list
    the package's own line, as when ``fastpath`` imports it partway through a step)."""
    return any(n == "numba" or n.startswith("numba.") for n in names)


def paired(a: list[float], b: list[float]) -> float:
    """The median over rounds of a's run over b's run."""
    return statistics.median(x / y for x, y in zip(a, b, strict=True))


def small_worlds(quick: bool) -> list[tuple[str, int]]:
    """(world, agents) of every shipped world with at most SMALL agents."""
    from apfcc2d.world import load

    names = ["head_on", "crossing"] if quick else sorted(p.stem for p in
                                                         (ROOT / "worlds").glob("*.json"))
    out = [(n, len(load(ROOT / "worlds" / f"{n}.json").agents)) for n in names]
    return [(n, k) for n, k in out if k <= SMALL]


# each comparison beside its control: the same command twice, whose ratio is the noise
QUIET = {"fast": {}, "numpy": {"APFCC2D_NUMBA": "0"}, "fast_again": {}}
BUSY = {"busy_default": {}, "busy_one": {"NUMBA_NUM_THREADS": "1"}, "busy_default_again": {}}


def measure_world(name: str, agents: int, repeat: int, busy: bool) -> dict:
    """One small world's runs: [fast], numpy and [fast] again; on a busy core default
    threads, one thread and default again; medians and paired ratios."""
    path = ROOT / "worlds" / f"{name}.json"
    runs = run_rounds(path, {k: env(**v) for k, v in QUIET.items()}, repeat)
    if busy:
        runs |= run_rounds(path, {k: env(**v) for k, v in BUSY.items()}, repeat, busy=True)
    fast = modules(path, env())
    r = {"world": name, "agents": agents, "numba": loads_numba(fast), "runs": runs,
         "same_modules": fast == modules(path, env(APFCC2D_NUMBA="0"))}
    r |= {k: statistics.median(v) for k, v in runs.items()}
    r["ratio"] = paired(runs["fast"], runs["numpy"])
    r["control"] = paired(runs["fast"], runs["fast_again"])
    if busy:
        r["busy_ratio"] = paired(runs["busy_default"], runs["busy_one"])
        r["busy_control"] = paired(runs["busy_default"], runs["busy_default_again"])
    return r


def measure_small(quick: bool, repeat: int, names: list[str] | None = None,
                  busy: bool = True) -> list[dict]:
    rows = []
    for name, agents in small_worlds(quick):
        if names is None or name in names:
            rows.append(measure_world(name, agents, repeat, busy))
            print(f"  {name}: {({k: v for k, v in rows[-1].items() if k != 'runs'})}",
                  flush=True)
    return rows


def startup(repeat: int) -> dict:
    """``apfcc2d --help``'s wall time, and the heavy modules --help and a plain run import."""
    e = env()
    timed([*cli(), "--help"], e)
    helps = [timed([*cli(), "--help"], e)[0] for _ in range(repeat)]
    with tempfile.TemporaryDirectory() as d:
        run = [sys.executable, "-X", "importtime", "-m", "apfcc2d", "run", "worlds/head_on.json",
               "--no-video", "--trajectory", "none", "-o", str(Path(d) / "r"), "--quiet"]
        loaded = {"help": imported(timed([sys.executable, "-X", "importtime", "-m", "apfcc2d",
                                          "--help"], e)[1]),
                  "run": imported(timed(run, e)[1])}
    return {"help_s": statistics.median(helps), "imports": loaded}


def imported(importtime: str) -> list[str]:
    """The heavy packages a ``-X importtime`` log shows loaded."""
    names = {m.group(1).split(".")[0]
             for m in re.finditer(r"import time:\s+\d+ \|\s+\d+ \|\s*(\S+)", importtime)}
    return sorted(names & set(HEAVY))


def cold(quick: bool) -> list[dict]:
    """First runs from a cold numba cache (a fresh NUMBA_CACHE_DIR): crossing as target 4
    names it, and a Circle ring that needs the kernels; the notice each printed."""
    rows = []
    n = 60 if quick else 250
    with tempfile.TemporaryDirectory() as d:
        ring = Path(d) / "ring.json"
        ring.write_text(json.dumps(world(n, 0.25, 50.0 if quick else 200.0)))
        cases = [("worlds/crossing.json", "crossing", []),
                 (str(ring), f"circle_{n} ({'50' if quick else '200'} s simulated)", [])]
        for path, label, extra in cases:
            cache = Path(d) / f"cache-{len(rows)}"
            e = env(NUMBA_CACHE_DIR=str(cache))
            args = [*cli(), "run", path, "--no-video", "-o", str(Path(d) / f"o{len(rows)}"),
                    "--quiet", *extra]
            wall, err = timed(args, e)
            again, _ = timed(args + ["--force"], e)
            notice = [ln for ln in err.splitlines() if ln.startswith("apfcc2d:")]
            rows.append({"run": label, "cold_s": wall, "warm_s": again,
                         "notice": notice[0] if notice else ""})
            print(f"  cold {rows[-1]}", flush=True)
    return rows


def free_flow(n: int, threads: int) -> float:
    """bench_cli.free_flow_recorded (the Circle-n run's first T_FREE s) in its own process
    on ``threads`` numba threads."""
    code = (f"import sys; sys.path.insert(0, {str(ROOT / 'tools')!r}); import bench_cli; "
            f"print(bench_cli.free_flow_recorded({n}, 0.25, {CAPS.get(n, 100.0)}))")
    e = env(**({"NUMBA_NUM_THREADS": str(threads)} if threads else {}))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=e, capture_output=True,
                         text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def circles(quick: bool) -> dict:
    """Circle-250 and -1000 through the CLI (one thread, default threads, and at 250 with
    a busy core) against pyrvo's stepping of the same ring; free flow at the largest N."""
    sizes = {60: 100.0} if quick else CAPS
    out: dict = {"rings": []}
    for n, cap in sizes.items():
        orca = measure("orca", n, 0.1, cap)
        ring = {"n": n, "pyrvo_s": orca["wall_s"], "pyrvo_free_ms": orca["ms_per_step_free"],
                "one": run_cli(n, 0.25, cap, 1), "default": run_cli(n, 0.25, cap, 0)}
        if n == min(sizes):
            with Busy():
                ring["busy_one"] = run_cli(n, 0.25, cap, 1)
                ring["busy_default"] = run_cli(n, 0.25, cap, 0)
        out["rings"].append(ring)
        print(f"  ring {n}: pyrvo {orca['wall_s']:.1f} s, one {ring['one']['wall_s']:.1f} s, "
              f"default {ring['default']['wall_s']:.1f} s", flush=True)
    n = max(sizes)
    out["free"] = {"n": n, "one_ms": free_flow(n, 1), "default_ms": free_flow(n, 0),
                   "pyrvo_ms": out["rings"][-1]["pyrvo_free_ms"]}
    return out


def yes(ok: bool) -> str:
    return "**met**" if ok else "**not met**"


def summary(r: dict) -> list[str]:
    """The issue's table, each row a ratio from one run, with its target."""
    s, small, c = r["startup"], r["small"], r["circles"]
    lines = ["| what the user runs | measured | target | |", "|---|---|---|---|",
             f"| `apfcc2d --help` | {s['help_s']:.2f} s | < 0.3 s | {yes(s['help_s'] < 0.3)} |"]
    for what, key in (("`apfcc2d --help`", "help"),
                      ("`apfcc2d run worlds/head_on.json --no-video --trajectory none`",
                       "run")):
        got = s["imports"][key]
        lines.append(f"| {what}: heavy modules imported | {', '.join(got) or 'none'} | none "
                     f"of {', '.join(HEAVY)} | {yes(not got)} |")
    for ring in c["rings"]:
        for label, key in (("`NUMBA_NUM_THREADS=1`", "one"), ("default threads", "default")):
            w = ring[key]["wall_s"]
            lines.append(f"| Circle-{ring['n']} whole run, `apfcc2d run --no-video`, {label} | "
                         f"{w:.1f} s against pyrvo's {ring['pyrvo_s']:.1f} s "
                         f"({w / ring['pyrvo_s']:.2f}) | <= 1.00 (one thread) | "
                         f"{yes(w <= ring['pyrvo_s']) if key == 'one' else '-'} |")
    f = c["free"]
    lines.append(f"| Circle-{f['n']} per step in free flow (the whole run's first {T_FREE:g} s), "
                 "recording on, one thread | "
                 f"{f['one_ms']:.2f} ms against pyrvo's {f['pyrvo_ms']:.2f} "
                 f"({f['one_ms'] / f['pyrvo_ms']:.2f}; default threads {f['default_ms']:.2f}) "
                 f"| <= 1.00 | {yes(f['one_ms'] <= f['pyrvo_ms'])} |")
    worst = max(small, key=lambda x: x["fast"])
    lines.append(f"| {len(small)} shipped worlds of <= {SMALL} agents, `--no-video "
                 f"--trajectory none`, warm, `[fast]` | slowest {worst['fast']:.2f} s "
                 f"(`{worst['world']}`) | < 1 s each | {yes(worst['fast'] < 1.0)} |")
    loaded = sum(x["numba"] for x in small)
    lines.append(ratio_row(small, "ratio", "control", "the same, `[fast]` against "
                           f"`APFCC2D_NUMBA=0` (numba loaded in {loaded} of {len(small)})",
                           True))
    lines.append(ratio_row(small, "busy_ratio", "busy_control", "the same with one core "
                           "busy, default threads against one", False))
    ring = c["rings"][0]
    b = ring["busy_default"]["wall_s"] / ring["busy_one"]["wall_s"]
    lines.append(f"| Circle-{ring['n']} whole run with one core busy, default threads "
                 f"against one | {ring['busy_default']['wall_s']:.1f} s against "
                 f"{ring['busy_one']['wall_s']:.1f} s ({b:.2f}) | <= 1.00, within 5% (one run "
                 f"each, no control) | {yes(b <= 1.05)} |")
    for k in r["cold"]:
        ok = k["cold_s"] < 15 if k["run"] == "crossing" else None
        lines.append(f"| first run from a cold numba cache: `{k['run']}`, `--no-video` | "
                     f"{k['cold_s']:.1f} s (then {k['warm_s']:.1f} s); says: "
                     f"{k['notice'] or '(nothing: no kernel compiled)'} | "
                     f"{'< 15 s' if ok is not None else 'one line'} | "
                     f"{yes(ok) if ok is not None else yes(bool(k['notice']))} |")
    mb = c["rings"][-1]["default"]["outputs_mb"]
    tr = mb.get("trajectory.parquet", 0.0)
    lines.append(f"| Circle-{c['rings'][-1]['n']} trajectory.parquet (default recording) | "
                 f"{tr:.1f} MB (steps.parquet {mb.get('steps.parquet', 0.0):.1f} MB) | < 120 MB "
                 f"| {yes(tr < 120)} |")
    return lines


def ratio_row(small: list[dict], key: str, control: str, what: str, modules: bool) -> str:
    """A ratio's row: its worst world beside the worst of the same command run twice (the
    noise of 40 comparisons). Met when every world that loads numba is no worse than 1.00
    or that noise. A world that never loads numba runs the same code in both settings
    (``modules``: checked, the same modules imported with ``[fast]`` as without; else the
    thread count, which only numba reads): its ratio is the noise's, as the control shows."""
    worst = max(small, key=lambda x: x[key])
    noise = max(x[control] for x in small)
    fast = [x for x in small if x["numba"]]
    rest = len(small) - len(fast)
    same = sum(x["same_modules"] for x in small if not x["numba"]) if modules else rest
    timed_ok = all(x[key] <= max(1.0, noise) for x in fast)
    how = (f"the same modules imported with and without `[fast]` in {same} of the other "
           f"{rest}" if modules else f"the other {rest} never import it")
    return (f"| {what} | worst ratio {worst[key]:.2f} (`{worst['world']}`); the same command "
            f"twice: worst {noise:.2f}; numba loaded in {len(fast)}, {how} | each world that "
            "loads numba <= 1.00, or no worse than the same command twice"
            f"{'; each other one the same modules' if modules else ''} | "
            f"{yes(timed_ok and same == rest)} |")


def small_table(small: list[dict]) -> list[str]:
    lines = ["| world | agents | numba loaded | `[fast]` s | `APFCC2D_NUMBA=0` s | ratio | "
             "control | busy core, default threads s | busy core, one thread s | ratio | "
             "control |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for x in small:
        lines.append(f"| `{x['world']}` | {x['agents']} | {'yes' if x['numba'] else 'no'} | "
                     f"{x['fast']:.2f} | {x['numpy']:.2f} | {x['ratio']:.2f} | "
                     f"{x['control']:.2f} | {x['busy_default']:.2f} | {x['busy_one']:.2f} | "
                     f"{x['busy_ratio']:.2f} | {x['busy_control']:.2f} |")
    return lines


def markdown(r: dict) -> str:
    """The section of docs/benchmarks.md, from the raw results alone."""
    return "\n".join([
        START, "", f"`python tools/bench_paid.py --write` at commit {r['commit']} "
        f"({r['machine']}; {r['minutes']:.0f} minutes; each measurement its own `apfcc2d` "
        "process; Circle: dt 0.25, RVO2's parameters, pyrvo's stepping alone as its whole run, "
        "the median of one run each):", "", *summary(r), "",
        "Small worlds (`apfcc2d run WORLD --no-video --trajectory none`, warm; "
        f"{r['repeat']} rounds, each running every setting once back to back; seconds are "
        "medians over rounds, a ratio the median over rounds of the two runs' ratio; control: "
        "the first setting run again in the same round, the noise; the busy core is a Python "
        "loop that spins until its block ends):", "",
        *small_table(r["small"]), "", END])


def commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                         capture_output=True, text=True, check=False)
    return out.stdout.strip() or "unknown"


def write(r: dict) -> None:
    RAW.write_text(json.dumps(r, indent=1) + "\n")
    text, block = PAGE.read_text(), markdown(r)
    if START in text:
        text = text.split(START)[0] + block + text.split(END, 1)[1]
    else:
        text = text.replace(PLACE, block)
    PAGE.write_text(text)


def part(only: str, quick: bool, repeat: int, names: list[str] | None) -> None:
    """One part of the benchmark, printed (``--only``)."""
    print(f"{only}: commit {commit()}, load average {os.getloadavg()[0]:.2f}", flush=True)
    if only == "small":
        rows = measure_small(quick, repeat, names, busy=False)
        print("| world | agents | numba loaded | `[fast]` s | `APFCC2D_NUMBA=0` s | ratio | "
              "control |")
        print("|---|---|---|---|---|---|---|")
        for x in rows:
            print(f"| `{x['world']}` | {x['agents']} | {'yes' if x['numba'] else 'no'} | "
                  f"{x['fast']:.2f} | {x['numpy']:.2f} | {x['ratio']:.2f} | "
                  f"{x['control']:.2f} |")
    elif only == "startup":
        print(startup(2 if quick else 5))
    elif only == "cold":
        cold(quick)
    else:
        print(json.dumps(circles(quick), indent=1))
    print(f"load average after: {os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small cases, once each (no results)")
    ap.add_argument("--write", action="store_true", help="write docs/benchmarks.md and JSON")
    ap.add_argument("--only", choices=("small", "startup", "cold", "circles"),
                    help="measure one part alone and print it (never writes)")
    ap.add_argument("--worlds", help="with --only small: these worlds (comma-separated)")
    ap.add_argument("--repeat", type=int, default=None, help="runs per median (default 3)")
    a = ap.parse_args()
    if (a.quick or a.only) and a.write:
        ap.error("--quick and --only measure no full result: they never write")
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # every child, bench_cli's too, as a user
    t0 = time.perf_counter()
    repeat = a.repeat or (1 if a.quick else 3)
    if a.only:
        part(a.only, a.quick, repeat, a.worlds.split(",") if a.worlds else None)
        return
    print("start-up", flush=True)
    r = {"commit": commit(), "repeat": repeat, "startup": startup(2 if a.quick else 5)}
    print("first runs, cold cache", flush=True)
    r["cold"] = cold(a.quick)
    print("small worlds", flush=True)
    r["small"] = measure_small(a.quick, repeat)
    print("Circle rings", flush=True)
    r["circles"] = circles(a.quick)
    r["minutes"] = (time.perf_counter() - t0) / 60
    r["machine"] = f"{os.cpu_count()} cores, Python {sys.version.split()[0]}"
    print(markdown(r))
    print(f"(free flow: the first {T_FREE:g} simulated seconds of the whole Circle run's world)")
    if a.write:
        write(r)


if __name__ == "__main__":
    main()
