"""How far foresight takes CrowdNav++'s unicycle robot (issue 27): a bound, not a planner.

    python tools/unicycle_bound.py [--cases 50] [-j 2] [--beam 3000] [--no-cv]

CrowdNav++'s humans do not see the robot, so their paths in a case do not depend on it: the
tool runs each case with the robot parked far away and keeps the humans' positions every
step. Over them it searches the robot's controls, with the limits of
``tools/bench_crowdnav.py``'s unicycle row (per 0.25 s step the heading turns by at most
0.06 rad and the speed changes by at most 0.087 m/s, from -1 to 1 m/s; turn first, then
drive, as CrowdNav++'s ``compute_position``), for a way to the goal (0.6 m) that no human's
swept disc touches (CrowdNav's collision rule):

- **foresight**: a beam search that knows every human's whole future. It shows what any
  planner could reach; the cases it fails have no way out it could find.
- **constant velocity**: the same search, replanned every step over the next ``--horizon``
  steps against each human seen within 5 m moving on at its last step's velocity, its
  disc grown by ``--growth`` m/s of look-ahead: what a planner without a learnt predictor
  knows. Where no sequence survives, it turns toward the goal and speeds up.

Cases 0, 2, ...: the first ``--cases`` of CrowdNav++'s published episodes' cases, those of
the bench's unicycle row.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from apfcc2d.apps.sweep.execute import one_thread

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
DT, VMAX, DV, DTH, TOL, RANGE = 0.25, 1.0, 0.087, 0.06, 0.6, 5.0
AV, ATH = (a.ravel() for a in np.meshgrid(np.linspace(-DV, DV, 3), np.linspace(-DTH, DTH, 5)))


def humans(case: int) -> dict:
    """The humans' positions (steps, humans, 2) and radii in ``case`` without the robot,
    and the robot's start, goal and radius."""
    from bench_crowdnav import PP_UNICYCLE_ROBOT, WORLD

    from apfcc2d.sim.simulation import Simulation
    from apfcc2d.world import build, document, load
    doc = load(WORLD, {"seed": case, "duration": 49, "generate.protocol": "crowdnav_pp",
                       "generate.humans": 20, "generate.scenario": "circle_crossing",
                       "generate.robot": PP_UNICYCLE_ROBOT["robot"]})
    robot = doc.agents[0]
    d = document(doc)
    d["agents"][0].update(start=[500.0, 500.0], goal=[500.0, 500.0])
    d["stop_when_arrived"] = False
    sim = Simulation(build(d))
    n = len(d["agents"])
    pos = []
    while True:
        step = sim.observe()
        pos.append(step.pos[n:].copy())
        if sim.k >= sim.world.steps:
            break
        sim.advance(step)
    return {"H": np.array(pos), "R": np.array([o.radius for o in doc.obstacles]) + robot.radius,
            "start": np.array(robot.start, float), "goal": np.array(robot.goal, float)}


def swept_hit(px, py, nx, ny, h0, h1, R) -> np.ndarray:
    """(B,) whether a move (p -> n) comes within R of a human moving h0 -> h1 in the same
    step: the least distance along the straight relative segment."""
    ax, ay = px[:, None] - h0[None, :, 0], py[:, None] - h0[None, :, 1]
    ex, ey = nx[:, None] - h1[None, :, 0] - ax, ny[:, None] - h1[None, :, 1] - ay
    s = np.clip(-(ax * ex + ay * ey) / np.maximum(ex * ex + ey * ey, 1e-12), 0.0, 1.0)
    cx, cy = ax + s * ex, ay + s * ey
    return ((cx * cx + cy * cy) < (R * R)[None, :]).any(axis=1)


def expand(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every control from every state (x, y, heading, speed; rows): (from, to)."""
    v = np.clip(s[:, 3:4] + AV[None], -VMAX, VMAX).ravel()
    th = (s[:, 2:3] + ATH[None]).ravel()
    frm = np.repeat(s, len(AV), axis=0)
    return frm, np.stack([frm[:, 0] + v * np.cos(th) * DT, frm[:, 1] + v * np.sin(th) * DT,
                          th, v], 1)


def prune(to: np.ndarray, dist: np.ndarray, beam: int) -> np.ndarray:
    """Rows kept: one per state cell (0.1 m, 0.06 rad, 0.087 m/s), then the beam nearest
    the goal, half of it the nearest of each 0.5 m cell (so one gap is not all it tries)."""
    key = np.round(to / [0.1, 0.1, DTH, DV]).astype(np.int64)
    key[:, 2] %= int(round(2 * np.pi / DTH))
    u = np.unique(key, axis=0, return_index=True)[1]
    u = u[np.argsort(dist[u], kind="stable")]
    if len(u) <= beam:
        return u
    cells = np.unique(np.round(to[u, :2] / 0.5).astype(np.int64), axis=0, return_index=True)[1]
    spread = u[np.sort(cells)][: beam // 2]
    rest = u[~np.isin(u, spread)][: beam - len(spread)]
    return np.concatenate([spread, rest])


def foresight(c: dict, beam: int) -> float | None:
    """The time of the quickest way found to the goal knowing the humans' futures."""
    H, R, g = c["H"], c["R"], c["goal"]
    s = np.array([[*c["start"], np.arctan2(*(g - c["start"])[::-1]), 0.0]])
    for k in range(len(H) - 1):
        frm, to = expand(s)
        ok = ~swept_hit(frm[:, 0], frm[:, 1], to[:, 0], to[:, 1], H[k], H[k + 1], R)
        to = to[ok]
        dist = np.hypot(*(g[None] - to[:, :2]).T)
        if not len(to) or np.count_nonzero(dist <= TOL):
            return (k + 1) * DT if len(to) else None
        s = to[prune(to, dist, beam)]
    return None


def receding_control(s: np.ndarray, g: np.ndarray, future: np.ndarray, R: np.ndarray,
                     beam: int, growth: float) -> int | None:
    """The first control of the sequence that survives longest against the predicted
    positions ``future`` (steps + 1, humans, 2) and ends nearest the goal (None: none
    survives one step)."""
    first, best = np.arange(len(AV)), None
    for k in range(len(future) - 1):
        frm, to = expand(s)
        f = first if k == 0 else np.repeat(first, len(AV))
        ok = ~swept_hit(frm[:, 0], frm[:, 1], to[:, 0], to[:, 1], future[k], future[k + 1],
                        R + growth * (k + 1) * DT)
        if not np.count_nonzero(ok):
            return best
        to, f = to[ok], f[ok]
        dist = np.hypot(*(g[None] - to[:, :2]).T)
        if np.count_nonzero(dist <= TOL):
            return int(f[np.argmax(dist <= TOL)])
        keep = prune(to, dist, beam)
        s, first, best = to[keep], f[keep], int(f[keep][0])
    return best


def predicted(H: np.ndarray, k: int, horizon: int, truth: bool) -> np.ndarray:
    """(horizon + 1, humans, 2): the humans' true next positions, or their present ones
    moved on at their last step's velocity (held at the end of the run)."""
    if truth:
        return H[np.minimum(np.arange(k, k + horizon + 1), len(H) - 1)]
    V = (H[k] - H[k - 1]) / DT if k else np.zeros_like(H[0])
    return H[k][None] + V[None] * (np.arange(horizon + 1) * DT)[:, None, None]


def receding(c: dict, horizon: int, beam: int, growth: float, truth: bool) -> str:
    """success, collision or timeout of the receding-horizon search on the true run,
    replanned every step over the humans seen within 5 m."""
    H, R, g = c["H"], c["R"], c["goal"]
    s = np.array([[*c["start"], np.arctan2(*(g - c["start"])[::-1]), 0.0]])
    for k in range(len(H) - 1):
        seen = np.hypot(*(H[k] - s[0, :2]).T) - R <= RANGE
        a = receding_control(s, g, predicted(H, k, horizon, truth)[:, seen], R[seen], beam,
                             growth) if np.count_nonzero(seen) else None
        if a is None:  # nobody near, or no way out: toward the goal, speeding up
            want = np.arctan2(*(g - s[0, :2])[::-1]) - s[0, 2]
            a = int(np.argmin(np.abs(ATH - np.clip((want + np.pi) % (2 * np.pi) - np.pi,
                                                    -DTH, DTH)) - AV * 1e-6))
        to = expand(s)[1][a:a + 1]
        if swept_hit(s[:, 0], s[:, 1], to[:, 0], to[:, 1], H[k], H[k + 1], R)[0]:
            return "collision"
        s = to
        if np.hypot(*(g - s[0, :2])) <= TOL:
            return "success"
    return "timeout"


def one(job: tuple) -> tuple[int, float | None, dict[str, str]]:
    case, beam, horizons, growth = job
    c = humans(case)
    rows = {f"{name} {h}": receding(c, h, 300, growth if name == "constant velocity"
                                          else 0.0, name == "true future")
            for h in horizons for name in ("true future", "constant velocity")}
    return case, foresight(c, beam), rows


def section(rec: dict) -> str:
    """The table, from a record's per-case results alone."""
    res = rec["results"]
    n, times = len(res), [r["foresight"] for r in res if r["foresight"] is not None]
    out = ["| what the search knows of the humans | success | collision | timeout |",
           "|---|---|---|---|",
           f"| their whole future (beam search, {rec['beam']} states) | "
           f"{len(times) / n:.3f} | no way found: {1 - len(times) / n:.3f} | - |"]
    for row in res[0]["receding"]:
        r = [c["receding"][row] for c in res]
        what, h = row.rsplit(" ", 1)
        look = f"next {int(h) * DT:g} s" + (f", discs grown {rec['growth']:g} m/s"
                                             if what == "constant velocity" else "")
        out.append(f"| {what}, {look}, replanned each step | "
                   + " | ".join(f"{r.count(x) / n:.3f}" for x in ("success", "collision",
                                                                  "timeout")) + " |")
    mean = f"{np.mean(times):.2f} s" if times else "-"
    return "\n".join([*out, "", f"Cases 0, 2, ..., {2 * n - 2} ({n}); the whole future's "
                      f"mean time {mean}; no way found in cases "
                      f"{[r['case'] for r in res if r['foresight'] is None]}."])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=50)
    ap.add_argument("-j", "--jobs", type=int, default=1)
    ap.add_argument("--beam", type=int, default=3000)
    ap.add_argument("--horizons", default="5,12,24", help="receding searches: steps ahead "
                    "(comma-separated; empty for the whole future alone)")
    ap.add_argument("--growth", type=float, default=0.1, help="constant velocity: m/s")
    ap.add_argument("--write", action="store_true", help="keep the record unicycle_bound "
                    "and write its block of docs/crowdnav.md")
    args = ap.parse_args(argv)
    import records

    rec = {**records.start(" ".join(["python tools/unicycle_bound.py", *(argv or sys.argv[1:])])),
           "beam": args.beam, "growth": args.growth}
    horizons = [int(h) for h in args.horizons.split(",") if h]
    jobs = [(2 * k, args.beam, horizons, args.growth) for k in range(args.cases)]
    with ProcessPoolExecutor(args.jobs, initializer=one_thread) as ex:
        rec["results"] = [{"case": k, "foresight": t, "receding": rows}
                          for k, t, rows in ex.map(one, jobs)]
    print(section(rec))
    if args.write:
        records.write("unicycle_bound", rec, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
