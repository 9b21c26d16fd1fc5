"""Plots of a run, drawn with matplotlib from its trajectory file, Parquet or CSV (never
from the engine)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from apfcc2d.metrics.run_metrics import force_series
from apfcc2d.render.frame import palette
from apfcc2d.runfiles.outputs import atomic_write_bytes_from
from apfcc2d.runfiles.trajectory import (
    count_rows,
    every_kth_step,
    is_parquet,
    load_trajectory,
    read_numeric,
)
from apfcc2d.world import World
from apfcc2d.world.outlines import shape_geometry

# Beyond PLOT_ROWS rows the plots draw every k-th step of a Parquet file, streamed, about
# PLOT_ROWS rows in all (RVO2's Circle-250, 320,000 rows: every 2nd step, 640 points a path,
# more than a 770-pixel figure shows; drawing and encoding every row cost it 0.1 s more); a
# CSV of more than MAX_ROWS is skipped (it is the format for small runs)
MAX_ROWS = 2_000_000
PLOT_ROWS = 200_000
PLOT_COLUMNS = ("t", "body", "x", "y", "fx", "fy")


# PNG's zlib level: 1 encodes a Circle-250 paths.png in 0.06 s against level 6's 0.09 s,
# the same pixels in a file 7% larger
PNG_LEVEL = 1


def _figure(figsize: tuple[float, float]):
    """A figure on its own Agg canvas: matplotlib's objects without pyplot, whose import
    and figure registry cost start-up time (the figure is freed with its last reference)."""
    FigureCanvasAgg, Figure = _matplotlib()
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _matplotlib():
    """(FigureCanvasAgg, Figure), imported with ``matplotlib.artist.kwdoc`` answering ""
    meanwhile: each Artist class matplotlib defines builds its ``set`` docstring, a table
    of every setter's documentation, from it (0.1 s CPU of the 0.3 its import costs), a
    docstring a run never reads; kwdoc is put back after (an Artist defined later has its
    table). The drawing does not depend on it: the same PNG bytes."""
    import matplotlib.artist as artist

    kwdoc = getattr(artist, "kwdoc", None)
    if kwdoc is None:  # a matplotlib without it: the plain import
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        return FigureCanvasAgg, Figure
    artist.kwdoc = _no_table
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    finally:
        if kwdoc is not _no_table:  # else another thread's import put it there: it puts
            artist.kwdoc = kwdoc  # the real one back
    return FigureCanvasAgg, Figure


def _no_table(_) -> str:
    """``kwdoc`` while matplotlib is imported (``_matplotlib``): no table."""
    return ""


def _subplots(figsize: tuple[float, float]):
    """(figure, its one axes)."""
    fig = _figure(figsize)
    return fig, fig.subplots()


def plot_run(path: Path, out_dir: Path, world: World) -> list[str]:
    """paths.png and forces.png for a finished run from its trajectory (Parquet or CSV);
    returns the names written."""
    rows = count_rows(path)
    if rows <= 0 or (rows > MAX_ROWS and not is_parquet(path)):
        return []
    m = len(world.agents) + len(world.obstacles)
    if rows > PLOT_ROWS and is_parquet(path):
        tr = every_kth_step(path, m, -(-rows // PLOT_ROWS), PLOT_COLUMNS)
    else:  # the plotted columns only, not the trajectory's twenty
        tr = read_numeric(path, PLOT_COLUMNS) if is_parquet(path) else load_trajectory(path)
    n = len(world.agents)
    body = tr["body"].astype(int)

    colours = palette(n)[:, ::-1] / 255.0  # BGR to RGB
    fig, ax = _subplots((7, 7))
    _paths(ax, tr, body, world, colours)
    if world.bounds is not None:
        (x0, y0), (x1, y1) = world.bounds
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{world.name}: paths (o start, x goal; grey: obstacles at t = 0, dotted: their "
                 "tracks)", fontsize=9)
    if n <= 12:
        ax.legend(fontsize=7, loc="best")
    names = [_save(fig, out_dir / "paths.png")]
    fig, ax = _subplots((8, 4))
    _commands(ax, tr, body, world, colours)
    names.append(_save(fig, out_dir / "forces.png"))
    return names


def _commands(ax, tr, body, world: World, colours: np.ndarray) -> None:
    """|planner command| of the first 12 agents against time, in its unit (m/s under
    velocity control, N under force control), with the limit it is clipped to: the
    planner may ask for more than the body is allowed, and the plot says so."""
    n = len(world.agents)
    force = world.control == "force"
    for a, ag in enumerate(world.agents[:12]):
        sel = body == a
        mag = np.hypot(tr["fx"][sel], tr["fy"][sel])
        ax.plot(tr["t"][sel], mag, color=colours[a], lw=1, label=ag.id)
    limits = {a.max_force if force else a.max_speed for a in world.agents[:12]}
    if len(limits) == 1:
        ax.axhline(limits.pop(), color="0.3", lw=0.8, ls="--",
                   label=f"{'max_force' if force else 'max_speed'} (clipped above)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|planner command| [N]" if force else "|planner command| [m/s]")
    ax.set_title(f"{world.name}: the planner's command before clipping, against time",
                 fontsize=9)
    if n <= 12:
        ax.legend(fontsize=7, loc="best")


def _tracks(tr: dict[str, np.ndarray], body: np.ndarray, ids: np.ndarray) -> list[np.ndarray]:
    """Each listed body's path as an (T, 2) array, from rows sorted by time (one split)."""
    sel = np.isin(body, ids)
    b, xy = body[sel], np.stack([tr["x"][sel], tr["y"][sel]], axis=1)
    order = np.argsort(b, kind="stable")  # rows stay in time order within a body
    cuts = np.searchsorted(b[order], ids)
    return np.split(xy[order], cuts[1:])


def _paths(ax, tr, body, world: World, colours: np.ndarray) -> None:
    """Every path as one LineCollection per kind: one draw call, not one per agent."""
    from matplotlib.collections import LineCollection, PatchCollection

    n = len(world.agents)
    obs = world.obstacles
    ax.add_collection(PatchCollection([_patch(o) for o in obs], color="0.6", alpha=0.6))
    for a, ag in enumerate(world.agents):  # routes, thin and dashed
        if ag.path:
            xy = np.array([ag.start, *ag.path], float)
            ax.plot(xy[:, 0], xy[:, 1], color=colours[a], lw=0.6, ls="--")
    moving = np.array([n + k for k, o in enumerate(obs) if o.moves], int)
    if len(moving):
        ax.add_collection(LineCollection(_tracks(tr, body, moving), colors="0.6", lw=0.8,
                                         linestyles=":"))
    lines = LineCollection(_tracks(tr, body, np.arange(n)), colors=colours, lw=1.2)
    ax.add_collection(lines)
    starts = np.array([a.start for a in world.agents])
    goals = np.array([a.goal for a in world.agents])
    ax.scatter(starts[:, 0], starts[:, 1], s=12, c=colours, marker="o")
    ax.scatter(goals[:, 0], goals[:, 1], s=30, c=colours, marker="x")
    if n <= 12:  # a legend only for a few agents
        for a, ag in enumerate(world.agents):
            ax.plot([], [], color=colours[a], lw=1.2, label=ag.id)
    ax.autoscale_view()


def _patch(o):
    """An obstacle's patch at t = 0: a circle, a polygon, or a polyline's thick outline."""
    from matplotlib.patches import Circle, Polygon

    if o.shape == "circle":
        return Circle(o.position, o.radius)

    g = shape_geometry(o)
    if o.shape == "polyline" and g.geom_type != "Polygon":
        g = g.buffer(max(float(o.radius or 0), 0.02))
    return Polygon(np.asarray(g.exterior.coords), closed=True)


def _save(fig, path: Path) -> str:
    """The figure laid out tight, as a PNG. tight_layout leaves a placeholder layout engine
    behind, for which savefig would draw the whole figure once more before the drawing it
    saves (0.04 s CPU for Circle-250's two plots); without an engine it draws once, the
    same pixels."""
    fig.tight_layout()
    fig.set_layout_engine(None)
    atomic_write_bytes_from(path, lambda f: fig.savefig(
        f, format="png", dpi=110, pil_kwargs={"compress_level": PNG_LEVEL}))
    return path.name


def paper_paths(path: Path, world: World, paths: dict[str, np.ndarray], planner: str,
                experiment: str) -> None:
    """Figures 2-5 of the paper: the robot's path by reading, obstacle, cone circle, start, goal."""
    from matplotlib.patches import Circle

    a = world.agents[0]
    fig, ax = _subplots((5, 6))
    for o in world.obstacles:
        R = a.radius + o.radius + float(a.planner.params.get("margin", 0.0))
        ax.add_patch(Circle(o.position, o.radius, color="0.55", label="obstacle"))
        ax.add_patch(Circle(o.position, R, fill=False, ls="--", color="0.3",
                            label=f"cone circle R = {R:g}"))
    styles = {"surface": ("tab:blue", "-"), "center": ("tab:orange", "--")}
    for reading, xy in paths.items():
        c, ls = styles.get(reading, ("k", "-"))
        ax.plot(xy[:, 0], xy[:, 1], ls, color=c, lw=1.6, label=f"path ({reading})")
        ax.plot(xy[-1, 0], xy[-1, 1], "o", color=c, ms=4)
    ax.plot(*a.start, "ks", ms=6, label="start")
    ax.plot(*a.goal, "k*", ms=10, label="goal")
    ax.set_xlim(-8, 8)
    ax.set_ylim(-13, 13)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{experiment.replace('_', ' ')}: {planner.upper()}")
    ax.legend(fontsize=7, loc="lower right")
    _save(fig, path)


def paper_forces(path: Path, series: dict[str, tuple[np.ndarray, np.ndarray]], dt: float,
                 planner: str, mass: float = 1.0) -> None:
    """Figures 6-7: m|a|, m R omega^2 and their sum against time, one panel per reading."""
    fig = _figure((7, 2.6 * len(series)))
    axes = fig.subplots(len(series), 1, squeeze=False)
    for ax, (reading, (t, xy)) in zip(axes[:, 0], series.items(), strict=True):
        f_acc, f_turn = force_series(xy, dt, mass)
        tt = t[1:]
        ax.plot(tt, f_acc, lw=1, label="m|a|")
        ax.plot(tt, f_turn, lw=1, label="m R omega^2")
        ax.plot(tt, f_acc + f_turn, lw=1.4, color="k", label="sum")
        E = float((f_acc + f_turn).sum() * dt)
        ax.set_title(f"{planner.upper()} ({reading}): E = {E:.2f}", fontsize=9)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"force [N] (m = {mass:g} kg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)
