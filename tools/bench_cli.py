"""The Circle benchmark as a user pays it: ``apfcc2d run WORLD --no-video`` with the default
recording (trajectory.parquet, steps.parquet, metrics, plots), against pyrvo's whole run
of the same ring (``tools/bench.py``'s, in its own process), on this machine.

    python tools/bench_cli.py [-n 1000] [--dt 0.25] [--max-time 4000]

Prints one line per engine: wall time of the whole process, simulated time, arrivals,
contacts, output sizes and peak memory.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from bench import MAX_SPEED, RADIUS, measure, ring  # noqa: E402


def world(n: int, dt: float, max_time: float) -> dict:
    start, goal = ring(n, 0.1)
    return {"name": f"circle_{n}", "dt": dt, "duration": max_time, "control": "velocity",
            "stop_when_arrived": True,
            "agents": [{"id": str(i), "start": start[i].tolist(), "goal": goal[i].tolist(),
                        "radius": RADIUS, "max_speed": MAX_SPEED, "goal_tolerance": RADIUS}
                       for i in range(n)]}


def run_cli(n: int, dt: float, max_time: float) -> dict:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "w.json"
        path.write_text(json.dumps(world(n, dt, max_time)))
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "apfcc2d", "run", str(path), "--no-video",
                        "-o", str(Path(d) / "run"), "--quiet"], check=False, cwd=ROOT,
                       capture_output=True)
        wall = time.perf_counter() - t0
        m = json.loads((Path(d) / "run" / "metrics.json").read_text())
        sizes = {p.name: round(p.stat().st_size / 1e6, 1) for p in (Path(d) / "run").iterdir()}
    s = m["summary"]
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"engine": f"apfcc2d run --no-video, dt {dt:g}", "wall_s": wall,
            "sim_time": m["t_end"], "arrived": s["arrived"], "contacts": s["contacts"],
            "outputs_mb": sizes, "peak_rss_mb": rss}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("--dt", type=float, default=0.25)
    ap.add_argument("--max-time", type=float, default=4000.0)
    a = ap.parse_args()
    orca = measure("orca", a.n, 0.1, a.max_time)
    print(f"pyrvo ORCA dt 0.25: wall {orca['wall_s']:.1f} s (stepping only), sim "
          f"{orca['sim_time']:.0f} s, arrived {orca['arrived']}/{a.n}, overlap begins "
          f"{orca['overlap_begins']}, peak RSS {orca['peak_rss_mb']:.0f} MB", flush=True)
    ours = run_cli(a.n, a.dt, a.max_time)
    print(f"{ours['engine']}: wall {ours['wall_s']:.1f} s (the whole process), sim "
          f"{ours['sim_time']:.0f} s, arrived {ours['arrived']}/{a.n}, contacts "
          f"{ours['contacts']}, outputs {ours['outputs_mb']} MB, peak RSS "
          f"{ours['peak_rss_mb']:.0f} MB")
    print(f"wall-time ratio apfcc2d / pyrvo: {ours['wall_s'] / orca['wall_s']:.2f}")


if __name__ == "__main__":
    main()
