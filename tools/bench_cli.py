"""The Circle benchmark as a user pays it: ``apfcc2d run WORLD --no-video`` with the default
recording (trajectory.parquet, steps.parquet, metrics, plots), against pyrvo's whole run
of the same ring (``tools/bench.py``'s, in its own process), on this machine.

    python tools/bench_cli.py [-n 1000] [--dt 0.25] [--max-time 4000] [--threads 0,1]

Prints one line per engine: wall time of the whole process, simulated time, arrivals,
contacts, output sizes and peak memory; then the median ms per step in free flow (the first
``bench.T_FREE`` simulated seconds) with the same recording on, against pyrvo's. Each
``--threads`` value is one CLI run with NUMBA_NUM_THREADS set to it (0: numba's default,
one per core); the results are the same bit for bit, only the time differs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from bench import MAX_SPEED, RADIUS, T_FREE, free_flow_ms, measure, ring  # noqa: E402


def world(n: int, dt: float, max_time: float) -> dict:
    start, goal = ring(n, 0.1)
    return {"name": f"circle_{n}", "dt": dt, "duration": max_time, "control": "velocity",
            "stop_when_arrived": True,
            "agents": [{"id": str(i), "start": start[i].tolist(), "goal": goal[i].tolist(),
                        "radius": RADIUS, "max_speed": MAX_SPEED, "goal_tolerance": RADIUS}
                       for i in range(n)]}


def run_cli(n: int, dt: float, max_time: float, threads: int = 0) -> dict:
    """One ``apfcc2d run --no-video`` process on the ring (after one short run that fills
    numba's cache, as any second run finds it)."""
    env = dict(os.environ)
    if threads:
        env["NUMBA_NUM_THREADS"] = str(threads)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "w.json"
        path.write_text(json.dumps(world(n, dt, 2 * dt)))
        subprocess.run([sys.executable, "-m", "apfcc2d", "run", str(path), "--no-video",
                        "-o", str(Path(d) / "warm"), "--quiet"], check=True, cwd=ROOT,
                       capture_output=True, env=env)
        path.write_text(json.dumps(world(n, dt, max_time)))
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "apfcc2d", "run", str(path),
                                 "--no-video", "-o", str(Path(d) / "run"), "--quiet"],
                                cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)  # this child's own peak memory
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"apfcc2d run failed with status {status}")
        m = json.loads((Path(d) / "run" / "metrics.json").read_text())
        sizes = {p.name: round(p.stat().st_size / 1e6, 1) for p in (Path(d) / "run").iterdir()}
    s = m["summary"]
    rss = usage.ru_maxrss / 1024
    return {"engine": f"apfcc2d run --no-video, dt {dt:g}", "threads": threads or "default",
            "wall_s": wall, "sim_time": m["t_end"], "arrived": s["arrived"],
            "contacts": s["contacts"], "outputs_mb": sizes, "peak_rss_mb": rss}


class StepTimer:
    """A recorder that notes the time of every step (after the others have recorded it)."""

    def __init__(self) -> None:
        self.stamps: list[float] = []

    def start(self, sim) -> None:
        self.stamps.append(time.perf_counter())

    def record(self, step) -> None:
        self.stamps.append(time.perf_counter())

    def close(self, complete: bool = True) -> list[str]:
        return []


def free_flow_recorded(n: int, dt: float, max_time: float) -> float:
    """Median ms per step over the first T_FREE simulated seconds of the ring, run as
    ``apfcc2d run --no-video`` runs it (the default recorders, into a temporary folder):
    the world of the whole Circle run (``max_time``), stopped after T_FREE, so that every
    choice made from the run's length (numba's, ``apfcc2d.fastpath``) is the whole run's."""
    from apfcc2d.recording.recorders import default_recorders
    from apfcc2d.recording.runner import run
    from apfcc2d.world import build

    timer = StepTimer()
    k = int(round(T_FREE / dt)) + 2  # the steps free_flow_ms reads, and the first
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "run"
        recs = default_recorders(out, False, True, True, None, "") + [timer]
        run(build(world(n, dt, max_time)), out, recorders=recs,
            stop=lambda: int(len(timer.stamps) > k))
    return free_flow_ms(list(np.diff(timer.stamps)[1:]), dt)  # the first holds set-up


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("--dt", type=float, default=0.25)
    ap.add_argument("--max-time", type=float, default=4000.0)
    ap.add_argument("--threads", default="0,1", help="NUMBA_NUM_THREADS per run (0: default)")
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    a = ap.parse_args()
    orca = measure("orca", a.n, 0.1, a.max_time)
    print(f"pyrvo ORCA dt 0.25: wall {orca['wall_s']:.1f} s (stepping only), sim "
          f"{orca['sim_time']:.0f} s, arrived {orca['arrived']}/{a.n}, overlap begins "
          f"{orca['overlap_begins']}, peak RSS {orca['peak_rss_mb']:.0f} MB", flush=True)
    runs = []
    for threads in (int(x) for x in a.threads.split(",")):
        ours = run_cli(a.n, a.dt, a.max_time, threads)
        runs.append(ours)
        print(f"{ours['engine']} (threads {ours['threads']}): wall {ours['wall_s']:.1f} s "
              f"(the whole process), sim {ours['sim_time']:.0f} s, arrived "
              f"{ours['arrived']}/{a.n}, contacts {ours['contacts']}, outputs "
              f"{ours['outputs_mb']} MB, peak RSS {ours['peak_rss_mb']:.0f} MB; wall-time "
              f"ratio apfcc2d / pyrvo {ours['wall_s'] / orca['wall_s']:.2f}", flush=True)
    free = free_flow_recorded(a.n, a.dt, a.max_time)
    print(f"free flow (t < {T_FREE:g} s), median ms per step: apfcc2d with recording "
          f"{free:.2f}, pyrvo {orca['ms_per_step_free']:.2f}, ratio "
          f"{free / orca['ms_per_step_free']:.2f}")
    if a.out:
        Path(a.out).write_text(json.dumps({"orca": orca, "cli": runs,
                                           "free_flow_ms_recorded": free}, indent=2) + "\n")


if __name__ == "__main__":
    main()
