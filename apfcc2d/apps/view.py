"""``apfcc2d view RUN_DIR``: one self-contained HTML page that replays a recorded run in the
browser from the run folder's files alone (read through ``runfiles.reader``): no server,
no network, it opens from file://.

The run's arrays go into the page as float32 body by body, byte-shuffled and deflated (the
browser's own DecompressionStream inflates them) in base64; the page's code is the
hand-written canvas script of ``view_page.html`` beside this module. A long or large run
keeps every k-th step so that the data stay within a budget, and the page says so.
"""

from __future__ import annotations

import base64
import html
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apfcc2d.apps.cli_options import BUDGET_MB
from apfcc2d.render.frame import fill_colours, palette
from apfcc2d.runfiles.outputs import atomic_write_text
from apfcc2d.runfiles.reader import RunFolder, read_run
from apfcc2d.sim.capsule_table import Shapes
from apfcc2d.world import WorldError, build
from apfcc2d.world.bodies import Bodies
from apfcc2d.world.robot import effective_sensing, lidar_offsets

SHARES = {"main": 0.5, "detail": 0.25, "cones": 0.125, "sensed": 0.125}
DETAIL = ("fx", "fy", "att_x", "att_y", "rep_x", "rep_y", "cc_x", "cc_y", "cones")
PAGE = Path(__file__).with_name("view_page.html")
TERM_PLANNERS = ("apf", "apfcc")  # planners that record attraction, repulsion and cone terms


class ViewError(ValueError):
    """A run folder the viewer cannot replay; the message says why."""


def pack(a: np.ndarray) -> str:
    """An array as base64 of its bytes shuffled by byte position, deflated (zlib): floats of
    a smooth series then share their exponent bytes, which deflate finds."""
    a = np.ascontiguousarray(a)
    shuffled = a.view(np.uint8).reshape(-1, a.itemsize).T.tobytes()
    return base64.b64encode(zlib.compress(shuffled, 6)).decode("ascii")


def every(steps: int, per_step: float, budget: float) -> int:
    """The smallest k such that every k-th of ``steps`` steps, ``per_step`` bytes each,
    fits in ``budget`` bytes."""
    return max(1, math.ceil(steps * per_step / max(budget, 1.0)))


@dataclass
class Page:
    """What the page holds: its description (JSON) and its arrays (packed)."""

    meta: dict[str, Any]
    arrays: dict[str, tuple[str, list[int], str]]  # name: (dtype, shape, packed)

    def add(self, name: str, a: np.ndarray) -> None:
        dtype = {"float32": "f4", "int32": "i4", "uint8": "u1"}[str(a.dtype)]
        self.arrays[name] = (dtype, list(a.shape), pack(a))


def _world(run: RunFolder):
    try:
        return build(run.world(), source=str(run.path / "world.json"))
    except (WorldError, ValueError) as e:
        raise ViewError(f"{run.path}/world.json: {e}") from None


def _hex(bgr) -> str:
    return f"#{int(bgr[2]):02x}{int(bgr[1]):02x}{int(bgr[0]):02x}"


def _bodies_meta(world, bodies: Bodies) -> dict[str, Any]:
    """Ids, kinds, radii, colours, goals, outlines and routes: what never changes."""
    n = bodies.n
    kinds = ["agent"] * n + ["pedestrian" if o.behavior is not None else
                             "moving" if o.moves else "obstacle" for o in world.obstacles]
    shapes = Shapes.of(world, bodies)
    caps = None
    if shapes is not None:
        caps = {"body": shapes.body.tolist(), "a": shapes.la.tolist(), "b": shapes.lb.tolist(),
                "r": shapes.radius.tolist(), "angle0": shapes.angle0.tolist(),
                "omega": shapes.omega.tolist()}
    outlines = [None] * n + [None if o.shape == "circle" else
                             {"shape": o.shape, "pts": np.asarray(o.outline, float).tolist()}
                             for o in world.obstacles]
    return {"n": n, "m": bodies.m, "ids": list(bodies.ids), "kinds": kinds,
            "radius": bodies.radius.tolist(), "goal": bodies.goal.tolist(),
            "colour": [_hex(c) for c in palette(n)],
            "fill": [_hex(c) for c in fill_colours(world)], "outline": outlines,
            "angle0": [0.0] * n + [o.angle for o in world.obstacles],
            "omega": [0.0] * n + [o.angular_velocity for o in world.obstacles],
            "route": [[list(a.start), *map(list, a.path)] if a.path else None
                      for a in world.agents],
            "capsules": caps,
            "bounds": None if world.bounds is None else [list(world.bounds[0]),
                                                         list(world.bounds[1])]}


def _sensing_meta(world) -> dict[str, Any]:
    fov = []
    for a in world.agents:
        b = effective_sensing(world.sensing, a.sensing)
        fov.append(None if b is None else [float(b["fov"]), b["range"]])
    lid = None if world.lidar is None else lidar_offsets(world.lidar).tolist()
    return {"fov": fov, "lidar": lid}


def _step_records(run: RunFolder) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every step's time, contacts so far and cone count (one pass over steps.parquet)."""
    if not (run.path / "steps.parquet").is_file():
        raise ViewError(f"{run.path}: no steps.parquet (the contacts and cones of each step)")
    t, contacts, cones = [], [], []
    for ts, c, ci, _, _ in run.steps():
        t.append(ts)
        contacts.append(c)
        cones.append(len(ci))
    return np.array(t), np.array(contacts, np.int64), np.array(cones, np.int64)


def _cones(run: RunFolder, stride: int, page: Page) -> None:
    """The active cones of every ``stride``-th step: offsets per kept step, agent, the two
    tangent points."""
    off, agent, pts = [0], [], []
    for s, (_, _, ci, a, b) in enumerate(run.steps()):
        if s % stride:
            continue
        off.append(off[-1] + len(ci))
        agent.append(ci.astype(np.int32))
        pts.append(np.concatenate([a, b], axis=1))
    page.add("cone_off", np.array(off, np.int32))
    page.add("cone_agent", np.concatenate(agent or [np.zeros(0, np.int32)]))
    page.add("cone_pts", np.concatenate(pts or [np.zeros((0, 4))]).astype(np.float32))


def _perceived(run: RunFolder, n: int, stride: int, page: Page) -> bool:
    it = run.perceived()
    if it is None:
        return False
    off, agent, q, view = [0], [], [], []
    for s, (_, ((ai, qi), v)) in enumerate(it):
        if s % stride:
            continue
        off.append(off[-1] + len(ai))
        agent.append(ai.astype(np.int32))
        q.append(qi)
        view.append(v)
    page.add("seen_off", np.array(off, np.int32))
    page.add("seen_agent", np.concatenate(agent).astype(np.int32))
    page.add("seen_q", np.concatenate(q).astype(np.float32))
    page.add("view", np.array(view, np.float32).reshape(-1, n).T.copy())
    return True


def _lidar(run: RunFolder, n: int, stride: int, page: Page) -> bool:
    it = run.lidar(n)
    if it is None:
        return False
    scans = [r for s, (_, r) in enumerate(it) if s % stride == 0]
    page.add("lidar", np.array(scans, np.float32))  # (frames, n, beams)
    return True


def _sensed_bytes(run: RunFolder, steps: int, n: int) -> float:
    """Bytes a step of perceived and lidar data costs (from the files' sizes on disk)."""
    size = 0
    for name in ("perceived.parquet", "lidar.parquet"):
        p = run.path / name
        size += 3 * p.stat().st_size if p.is_file() else 0  # compressed there, raw here
    return size / max(steps, 1)


def _trajectory(run: RunFolder, m: int, stride: int, heading: bool) -> dict[str, np.ndarray]:
    cols = ("t", "x", "y", "vx", "vy", "arrived", *DETAIL, *(("heading",) if heading else ()))
    tr = run.trajectory(cols, every=stride, m=m)
    return {c: v.reshape(-1, m).T for c, v in tr.items()}  # (bodies, frames)


def _notes(world, k: int, j: dict[str, int], steps: int, budget_mb: float,
           recorded: dict[str, bool]) -> list[str]:
    """What the page leaves out or computes itself, in words the page shows."""
    dt = world.dt
    out = []
    if k > 1:
        out.append(f"Frames: one step in {k} of the run's {steps} (one frame per "
                   f"{k * dt:g} s) so that the page's data stay within {budget_mb:g} MB; the "
                   "slider, stepping and the plot move by kept frames; while it plays, bodies "
                   "move on straight lines between them.")
    what = {"detail": "The planner's terms and command", "cones": "Cones",
            "sensed": "Perceived bodies, fields of view and lidar"}
    for key, text in what.items():
        if j[key] > 1:
            out.append(f"{text}: one step in {k * j[key]}; between them the page shows the "
                       "last kept one and says at what time.")
    if not recorded["heading"]:
        out.append("Headings: not recorded (a run older than the heading column).")
    if not recorded["perceived"]:
        out.append("Sensing: not recorded: the robots perceive exactly (no sensing block).")
    if not recorded["lidar"]:
        out.append("Lidar: not recorded (the world has no lidar block).")
    types = sorted({a.planner.type for a in world.agents} - set(TERM_PLANNERS))
    if types:
        out.append(f"APF terms: the planner {', '.join(types)} reports none (recorded as "
                   "zeros); its command is recorded.")
    out.append("Clearance over time is not recorded (metrics.json has each agent's "
               "minimum): the plot computes it here from the kept frames, the gap between "
               "surfaces to every other body and shape (the run counts bodies within the "
               "planner's sensing range).")
    out.append("Contacts: the count so far is recorded per step; which bodies touched is not.")
    return out


def _budget_strides(run: RunFolder, world, bodies: Bodies, steps: int, cone_counts,
                    heading: bool, budget: float) -> tuple[int, dict[str, int]]:
    """The main stride k and, per kind of data, every how many kept frames it is kept."""
    n = bodies.n
    moving = n + int(np.count_nonzero(bodies.moves))
    k = every(steps, moving * 16 + n * (5 + 4 * heading), budget * SHARES["main"])
    frames = len(range(0, steps, k))
    per_frame = {"detail": n * 4 * len(DETAIL),
                 "cones": 20 * float(cone_counts.mean()) if len(cone_counts) else 0.0,
                 "sensed": _sensed_bytes(run, steps, n)}
    j = {key: every(frames, b, budget * SHARES[key]) for key, b in per_frame.items()}
    return k, j


def build_page(run_dir: Path, budget_mb: float = BUDGET_MB) -> Page:
    """The page's description and arrays for the run in ``run_dir``."""
    try:
        run = read_run(run_dir)
        cols = run.columns()
    except FileNotFoundError as e:
        raise ViewError(str(e)) from None
    world = _world(run)
    bodies = Bodies.of(world)
    n, m = bodies.n, bodies.m
    if run.rows() % m:
        raise ViewError(f"{run_dir}: the trajectory's rows are not whole steps of {m} bodies")
    steps = run.rows() // m
    if steps == 0:
        raise ViewError(f"{run_dir}: the trajectory holds no step")
    t_all, contacts, cone_counts = _step_records(run)
    heading = "heading" in cols
    k, j = _budget_strides(run, world, bodies, steps, cone_counts, heading,
                           budget_mb * 1e6)
    tr = _trajectory(run, m, k, heading)
    frames = tr["t"].shape[1]
    page = Page({}, {})
    for c in ("x", "y", "vx", "vy"):
        page.add(c, tr[c].astype(np.float32))
    page.add("arrived", tr["arrived"][:n].astype(np.uint8))
    if heading:
        page.add("heading", tr["heading"][:n].astype(np.float32))
    d = j["detail"]
    for c in DETAIL:
        page.add(c, tr[c][:n, ::d].astype(np.float32))
    _cones(run, k * j["cones"], page)
    recorded = {"heading": heading,
                "perceived": _perceived(run, n, k * j["sensed"], page),
                "lidar": _lidar(run, n, k * j["sensed"], page)}
    metrics = run.metrics() if (run.path / "metrics.json").is_file() else None
    page.meta = {
        "name": world.name, "dt": world.dt, "steps": steps, "stride": k, "every": j,
        "control": world.control, "unit": "m/s" if world.control == "velocity" else "N",
        "times": tr["t"][0].tolist(), "contacts": contacts[::k][:frames].tolist(),
        "t_last": float(t_all[-1]) if len(t_all) else float(tr["t"][0][-1]),
        "trail_seconds": world.render.trail_seconds,
        "show": {"trails": world.render.trails, "cones": world.render.show_cones,
                 "sensing": world.render.show_sensing},
        "recorded": recorded, "sensing": _sensing_meta(world),
        "planner": [a.planner.type for a in world.agents],
        "metrics": _agent_metrics(metrics), "summary": _summary(metrics),
        "notes": _notes(world, k, j, steps, budget_mb, recorded),
        **_bodies_meta(world, bodies)}
    return page


def _agent_metrics(metrics: dict[str, Any] | None) -> list[dict[str, Any]] | None:
    if metrics is None:
        return None
    keys = ("status", "time_to_goal", "min_clearance", "contacts", "path_length", "E")
    return [{k: a.get(k) for k in keys} for a in metrics["summary"]["agents"]]


def _summary(metrics: dict[str, Any] | None) -> dict[str, Any] | None:
    if metrics is None:
        return None
    s = metrics["summary"]
    return {k: s.get(k) for k in ("agents_total", "arrived", "success", "contacts",
                                  "min_clearance", "time_all_arrived")}


def _script_json(doc: Any) -> str:
    """JSON safe inside a <script> element (no '</' can close it)."""
    return json.dumps(doc, allow_nan=False).replace("</", "<\\/")


def render_page(page: Page, title: str) -> str:
    """The whole HTML page: the template with the description and arrays filled in."""
    arrays = {name: {"dtype": d, "shape": s} for name, (d, s, _) in page.arrays.items()}
    data = [f'<script type="application/json" id="meta">'
            f'{_script_json({**page.meta, "arrays": arrays})}</script>']
    data += [f'<script type="application/octet-stream" id="bin-{name}">{packed}</script>'
             for name, (_, _, packed) in page.arrays.items()]
    text = PAGE.read_text(encoding="utf-8")
    return (text.replace("<!--TITLE-->", html.escape(title))
            .replace("<!--DATA-->", "\n".join(data)))


def write_view(run_dir: Path, out: Path | None = None,
               budget_mb: float = BUDGET_MB) -> dict[str, Any]:
    """Write the viewer page (default RUN_DIR/view.html); returns its path, size, frames and
    the stride it kept."""
    page = build_page(Path(run_dir), budget_mb)
    out = Path(out) if out is not None else Path(run_dir) / "view.html"
    text = render_page(page, f"apfcc2d view: {page.meta['name']}")
    atomic_write_text(out, text)
    return {"path": out, "bytes": len(text.encode()), "frames": len(page.meta["times"]),
            "stride": page.meta["stride"], "steps": page.meta["steps"]}
