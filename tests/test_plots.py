"""paths.png and forces.png say what they plot: axes in their units, titles that name what
is drawn (the command before clipping, in m/s or N by the control mode), and the clip line."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from apfcc2d.recording.runner import run
from apfcc2d.render import plots
from apfcc2d.world import build
from tests.conftest import WORLDS


@pytest.fixture
def figures(monkeypatch):
    """The figures plot_run makes, by file name, kept open for inspection."""
    made: dict[str, object] = {}

    def keep(fig, path):
        made[path.name] = fig
        return path.name

    monkeypatch.setattr(plots, "_save", keep)
    return made


def _plot(tmp_path, figures, control: str) -> dict:
    doc = json.loads((WORLDS / "head_on.json").read_text())
    doc.update(control=control, duration=3.0)
    world = build(doc)
    run(world, tmp_path, video=False, plots=False)
    assert plots.plot_run(tmp_path / "trajectory.parquet", tmp_path, world) == [
        "paths.png", "forces.png"]
    return {name: fig.axes[0] for name, fig in figures.items()}


@pytest.mark.parametrize("control, unit, limit", [("velocity", "[m/s]", "max_speed"),
                                                  ("force", "[N]", "max_force")])
def test_the_plots_name_their_axes_units_and_what_they_draw(tmp_path, figures, control, unit,
                                                            limit):
    ax = _plot(tmp_path, figures, control)
    paths, forces = ax["paths.png"], ax["forces.png"]
    assert (paths.get_xlabel(), paths.get_ylabel()) == ("x [m]", "y [m]")
    assert "paths" in paths.get_title() and "o start, x goal" in paths.get_title()
    assert forces.get_xlabel() == "t [s]"
    assert forces.get_ylabel() == f"|planner command| {unit}"
    assert "command before clipping" in forces.get_title()
    labels = [t.get_text() for t in forces.get_legend().get_texts()]
    assert f"{limit} (clipped above)" in labels
    assert {"east", "west"} <= set(labels)  # one line per agent, beside the limit


def test_plot_run_draws_without_pyplot(tmp_path):
    """The plots are drawn on Figure + Agg canvas objects: pyplot's import and its figure
    registry are start-up time a run does not need (a fresh process: the suite may have
    imported pyplot already)."""
    doc = json.loads((WORLDS / "head_on.json").read_text())
    doc.update(duration=1.0)
    run(build(doc), tmp_path, video=False, plots=False)
    probe = ("import json, sys\nfrom pathlib import Path\nfrom apfcc2d.render import plots\n"
             "from apfcc2d.world import build\nd = Path(sys.argv[1])\n"
             "w = build(json.loads((d / 'world.json').read_text()))\n"
             "print(plots.plot_run(d / 'trajectory.parquet', d, w),"
             " 'matplotlib.pyplot' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", probe, str(tmp_path)], capture_output=True,
                         text=True, check=True).stdout.split()
    assert out == ["['paths.png',", "'forces.png']", "False"]
    assert (tmp_path / "paths.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_plot_is_drawn_once_when_saved(tmp_path):
    """tight_layout leaves a placeholder layout engine, for which savefig would draw the
    whole figure once more before drawing it for the file; ``_save`` removes it."""
    fig, ax = plots._subplots((3, 3))
    ax.plot([0, 1], [0, 1])
    draws = []
    draw = fig.draw
    fig.draw = lambda renderer: (draws.append(1), draw(renderer))
    plots._save(fig, tmp_path / "one.png")
    assert len(draws) == 1
    assert (tmp_path / "one.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_matplotlib_imported_for_the_plots_keeps_its_docstrings_after():
    """``_figure`` imports matplotlib without its setters' property tables (``kwdoc``, most
    of its import) nor ``set``'s signatures, and puts both back: an Artist defined later
    has its table and signature, kwdoc works, and a class imported meanwhile still has
    its own ``set``, which sets its properties (a fresh process: the suite may have
    imported matplotlib already)."""
    probe = ("from apfcc2d.render import plots\nplots._figure((1, 1))\n"
             "import inspect\n"
             "import matplotlib.artist as a\nfrom matplotlib.lines import Line2D\n"
             "class Mine(a.Artist):\n    def set_mine(self, v):\n        'Mine.'\n"
             "line = Line2D([0], [0])\nline.set(linewidth=3)\n"
             "print('mine' in Mine.set.__doc__, 'linewidth' in a.kwdoc(Line2D),\n"
             "      'mine' in inspect.signature(Mine.set).parameters,\n"
             "      Line2D.set is not a.Artist.set, line.get_linewidth() == 3)\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["True"] * 5


def test_the_fixed_margins_keep_every_label_inside_the_figure(tmp_path, monkeypatch):
    """Run plots take ``MARGINS`` rather than tight_layout: tick labels of five characters
    (-1000) at either end of the axes, the axis labels and the title still lie inside
    both figures."""
    made = {}

    def keep(fig, path):
        made[path.name] = fig
        return real(fig, path)

    real = plots._save
    monkeypatch.setattr(plots, "_save", keep)
    doc = json.loads((WORLDS / "head_on.json").read_text())
    for a, x in zip(doc["agents"], (-1000.0, 1000.0), strict=True):
        a["start"], a["goal"] = [x, 0.0], [-x, 0.0]
    doc.update(duration=3.0)
    doc.pop("bounds", None)
    world = build(doc)
    run(world, tmp_path, video=False, plots=False)
    plots.plot_run(tmp_path / "trajectory.parquet", tmp_path, world)
    for name, fig in made.items():
        fig.canvas.draw()  # at the figure's own dpi, which fig.bbox is in
        renderer = fig.canvas.get_renderer()
        ax = fig.axes[0]
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        texts = [t for t in ax.get_xticklabels() if x0 <= t.get_position()[0] <= x1]
        texts += [t for t in ax.get_yticklabels() if y0 <= t.get_position()[1] <= y1]
        texts += [ax.xaxis.label, ax.yaxis.label, ax.title]  # the ticks drawn, and the rest
        box = fig.bbox
        for t in texts:
            if not t.get_text() or not t.get_visible():
                continue
            e = t.get_window_extent(renderer)
            assert box.x0 <= e.x0 and e.x1 <= box.x1 and box.y0 <= e.y0 and e.y1 <= box.y1, (
                name, t.get_text())
    assert any("1000" in t.get_text() for t in made["paths.png"].axes[0].get_xticklabels())
