"""The RVO2 Circle benchmark: N agents on a ring of radius 200 N / 250 swap to the antipodal
points (dt 0.25, radius 1.5, max speed 2; ORCA: preferred speed 1, neighbour distance 15,
10 neighbours, time horizon 10). apfcc2d runs APF-CC through its normal engine without
video; pyrvo runs ORCA on the identical starts and goals. Each measurement is its own
process, so peak memory is that run's alone.

Each row gives the median ms per step and the whole run's wall time (the sum of its steps).

    python tools/bench.py [-n 250,1000,5000] [--jitter 0.1] [--apfcc-dt 0.25,0.1]
                          [--max-time 250:2000,1000:4000,5000:150] [--skip-orca]
                          [--cli 1000] [--out FILE.json]
                          [--md FILE.md]

``--cli N`` adds the ring of N agents as a user pays it (``tools/bench_cli.py``): the whole
``apfcc2d run --no-video`` process with the default recording, on numba's default threads
and on one, and the median step in free flow with that recording, beside pyrvo's row of
the same N (0: none).

ORCA plans with a 10 s horizon at dt 0.25; a reactive force law needs a shorter period, so
apfcc2d is measured at each period of --apfcc-dt (0.25 is the same as ORCA's).

Prints a table, writes JSON, and (with --md) the markdown table for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

DT, RADIUS, MAX_SPEED, PREF_SPEED = 0.25, 1.5, 2.0, 1.0
# Free flow: the first 100 simulated seconds, long before any two agents meet (at 2 m/s
# an agent is 200 m along a ring of radius 800 m or more; ORCA's, at 1 m/s, 100 m)
T_FREE = 100.0


def free_flow_ms(times: list[float], dt: float) -> float:
    """Median ms of the steps within T_FREE."""
    k = max(1, int(round(T_FREE / dt)))
    return 1000 * float(np.median(times[:k]))


def ring(n: int, jitter: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Starts and antipodal goals of the Circle example (jitter moves starts only)."""
    R = 200.0 * n / 250.0
    a = 2 * math.pi * np.arange(n) / n
    p = R * np.stack([np.cos(a), np.sin(a)], axis=1)
    rng = np.random.default_rng(seed)
    ang = rng.uniform(0, 2 * math.pi, n)
    rad = jitter * np.sqrt(rng.uniform(0, 1, n))
    start = p + rad[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return start, -p


class Separation:
    """Minimum surface gap and overlap begins between agents, from positions alone."""

    def __init__(self) -> None:
        self.min_gap = math.inf
        self.overlap_begins = 0
        self.prev: set[tuple[int, int]] = set()

    def update(self, pos: np.ndarray) -> None:
        pairs = cKDTree(pos).query_pairs(2 * RADIUS + 1.0, output_type="ndarray")
        if len(pairs) == 0:
            self.prev = set()
            return
        d = np.hypot(*(pos[pairs[:, 0]] - pos[pairs[:, 1]]).T) - 2 * RADIUS
        self.min_gap = min(self.min_gap, float(d.min()))
        now = {tuple(p) for p in pairs[d < -1e-6]}
        self.overlap_begins += len(now - self.prev)
        self.prev = now


def run_apfcc(n: int, jitter: float, max_time: float, dt: float = DT) -> dict:
    from apfcc2d.sim.simulation import Simulation
    from apfcc2d.world import build

    start, goal = ring(n, jitter)
    max_steps = int(round(max_time / dt))
    doc = {"name": f"circle_bench_{n}", "dt": dt, "duration": max_time,
           "control": "velocity",
           "agents": [{"id": str(i), "start": start[i].tolist(), "goal": goal[i].tolist(),
                       "radius": RADIUS, "max_speed": MAX_SPEED, "goal_tolerance": RADIUS}
                      for i in range(n)]}
    sim = Simulation(build(doc))
    times = []
    sep = Separation()
    steps = 0
    while True:
        t0 = time.perf_counter()
        step = sim.observe()
        if sim.done or steps >= max_steps:
            times.append(time.perf_counter() - t0)
            break
        sim.advance(step)
        times.append(time.perf_counter() - t0)
        steps += 1
        sep.update(step.pos[:n])
    s = sim.metrics
    return {"engine": f"apfcc2d dt {dt:g}", "n": n, "dt": dt, "steps": steps,
            "sim_time": steps * dt,
            "all_arrived": bool(s.arrived.all()), "arrived": int(s.arrived.sum()),
            "ms_per_step": 1000 * float(np.median(times)), "wall_s": float(np.sum(times)),
            "ms_per_step_free": free_flow_ms(times, dt),
            "contacts": int(sim.engine.contact_kinds["agent"]),
            "overlap_begins": sep.overlap_begins, "min_gap": sep.min_gap}


def run_orca(n: int, jitter: float, max_time: float, dt: float = DT) -> dict:
    import pyrvo

    max_steps = int(round(max_time / DT))
    start, goal = ring(n, jitter)
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(DT)
    sim.set_agent_defaults(15.0, 10, 10.0, 10.0, RADIUS, MAX_SPEED)
    for i in range(n):
        sim.add_agent((float(start[i, 0]), float(start[i, 1])))
    gl = goal.tolist()
    pos = start.copy()
    times = []
    sep = Separation()
    steps = 0
    while True:
        t0 = time.perf_counter()
        # one full step as a Python user of pyrvo does it: preferred velocities in, step,
        # positions out
        for i in range(n):
            x, y = pos[i]
            gx, gy = gl[i][0] - x, gl[i][1] - y
            d = math.hypot(gx, gy)
            s = PREF_SPEED / d if d > PREF_SPEED else 1.0
            sim.set_agent_pref_velocity(i, (gx * s, gy * s))
        sim.do_step()
        pos = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)])
        times.append(time.perf_counter() - t0)
        steps += 1
        sep.update(pos)
        if np.all(np.hypot(*(pos - goal).T) <= RADIUS) or steps >= max_steps:
            break
    arrived = int(np.sum(np.hypot(*(pos - goal).T) <= RADIUS))
    return {"engine": "pyrvo ORCA dt 0.25", "n": n, "dt": DT, "steps": steps,
            "sim_time": steps * DT,
            "all_arrived": arrived == n, "arrived": arrived,
            "ms_per_step": 1000 * float(np.median(times)), "wall_s": float(np.sum(times)),
            "ms_per_step_free": free_flow_ms(times, DT),
            "contacts": None,
            "overlap_begins": sep.overlap_begins, "min_gap": sep.min_gap}


def child(engine: str, n: int, jitter: float, max_time: float, dt: float) -> None:
    r = (run_apfcc if engine == "apfcc" else run_orca)(n, jitter, max_time, dt)
    r["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    r["ms_per_sim_s"] = r["ms_per_step"] / r["dt"]
    print(json.dumps(r))


def measure(engine: str, n: int, jitter: float, max_time: float, dt: float = DT) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", engine, str(n), str(jitter),
                          str(max_time), str(dt)], capture_output=True, text=True)
    if out.returncode != 0:
        return {"engine": engine, "n": n, "error": out.stderr.strip().splitlines()[-1]}
    return json.loads(out.stdout)


def table(rows: list[dict]) -> str:
    head = ("| N | engine | ms/step (median) | ms per sim s | steps | sim s | wall s | arrived "
            "| contacts (pymunk) | overlap begins | min gap | peak RSS MB |")
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['n']} | {r['engine']} | error: {r['error']} |||||||")
            continue
        lines.append(
            f"| {r['n']} | {r['engine']} | {r['ms_per_step']:.2f} | {r['ms_per_sim_s']:.1f} | "
            f"{r['steps']} | {r['sim_time']:.0f} | {r['wall_s']:.1f} | "
            f"{r['arrived']}/{r['n']}{'' if r['all_arrived'] else ' (cap)'}"
            f" | {'-' if r['contacts'] is None else r['contacts']} | {r['overlap_begins']} | "
            f"{r['min_gap']:.3f} | {r['peak_rss_mb']:.0f} |")
    return "\n".join(lines)


def cli_rows(n: int, cap: float, orca: dict) -> dict:
    """The CLI runs of ``bench_cli`` for N = n (default threads, then one) and the free-flow
    step with recording, as rows and a markdown table beside pyrvo's ``orca`` row."""
    sys.path.insert(0, str(Path(__file__).parent))
    import bench_cli

    runs = [bench_cli.run_cli(n, DT, cap, threads) for threads in (0, 1)]
    free = bench_cli.free_flow_recorded(n, DT, cap)
    lines = [f"`apfcc2d run --no-video` on the ring of {n}, recording on (the whole process; "
             f"pyrvo: {orca['wall_s']:.1f} s of stepping):", "",
             "| numba threads | wall s | / pyrvo | sim s | arrived | contacts | "
             "trajectory.parquet MB | steps.parquet MB | peak RSS MB |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        mb = r["outputs_mb"]
        lines.append(f"| {r['threads']} | {r['wall_s']:.1f} | {r['wall_s'] / orca['wall_s']:.2f}"
                     f" | {r['sim_time']:.0f} | {r['arrived']}/{n} | {r['contacts']} | "
                     f"{mb.get('trajectory.parquet', 0):.1f} | {mb.get('steps.parquet', 0):.1f}"
                     f" | {r['peak_rss_mb']:.0f} |")
    lines += ["", f"- free flow (the first {T_FREE:g} s), median ms per step with that "
              f"recording: {free:.2f}, pyrvo {orca['ms_per_step_free']:.2f} (ratio "
              f"{free / orca['ms_per_step_free']:.2f})"]
    return {"runs": runs, "free_flow_ms_recorded": free, "markdown": "\n".join(lines)}


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]),
              float(sys.argv[6]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", default="250,1000,5000")
    ap.add_argument("--jitter", type=float, default=0.1)
    ap.add_argument("--max-time", default="250:2000,1000:4000,5000:150",
                    help="simulated seconds at most, per N")
    ap.add_argument("--apfcc-dt", default="0.25,0.1")
    ap.add_argument("--skip-orca", action="store_true")
    ap.add_argument("--cli", type=int, default=1000, help="N for the CLI rows (0: none)")
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    ap.add_argument("--md", default=None, help="write the markdown table here")
    a = ap.parse_args()
    caps = {int(k): float(v) for k, v in (x.split(":") for x in a.max_time.split(","))}
    dts = [float(x) for x in a.apfcc_dt.split(",")]
    rows = []
    for n in (int(x) for x in a.n.split(",")):
        cap = caps.get(n, 500.0)
        if not a.skip_orca:
            rows.append(measure("orca", n, a.jitter, cap))
            print(table(rows[-1:]).splitlines()[-1], flush=True)
        for dt in dts:
            rows.append(measure("apfcc", n, a.jitter, cap, dt))
            print(table(rows[-1:]).splitlines()[-1], flush=True)
    by = {(r["n"], r["engine"]): r for r in rows if "error" not in r}
    same = f"apfcc2d dt {DT:g}"
    ratios, walls = {}, {}
    for n in sorted({r["n"] for r in rows}):
        ours, theirs = by.get((n, same)), by.get((n, "pyrvo ORCA dt 0.25"))
        if ours and theirs:
            ratios[n] = ours["ms_per_step"] / theirs["ms_per_step"]
            walls[n] = ours["wall_s"] / theirs["wall_s"]
    text = table(rows)
    text += "\n\n" + "\n".join(f"- N = {n}: apfcc2d / pyrvo ms per step (same dt) = {v:.2f}, "
                               f"whole run wall time = {walls[n]:.2f}"
                               for n, v in ratios.items())
    if (1000, same) in by and (5000, same) in by:
        g = by[(5000, same)]["ms_per_step"] / by[(1000, same)]["ms_per_step"]
        text += f"\n- growth: apfcc2d ms/step at 5000 over 1000 = {g:.2f} (N log N would be 5.6)"
    cli = None
    if a.cli and (a.cli, "pyrvo ORCA dt 0.25") in by:
        cli = cli_rows(a.cli, caps.get(a.cli, 500.0), by[(a.cli, "pyrvo ORCA dt 0.25")])
        text += "\n\n" + cli["markdown"]
    machine = f"{platform.processor() or platform.machine()}, {platform.python_version()}"
    print(text)
    if a.out:
        Path(a.out).write_text(json.dumps({"machine": machine, "jitter": a.jitter,
                                           "rows": rows, "ratios": ratios,
                                           "wall_ratios": walls, "cli": cli},
                                          indent=2) + "\n")
    if a.md:
        Path(a.md).write_text(text + "\n")


if __name__ == "__main__":
    main()
