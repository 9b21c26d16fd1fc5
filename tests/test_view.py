"""apfcc2d view in a real browser: Playwright drives Debian's headless Chromium (never a
browser build of its own) over the page as a reader opens it, from file://. What the page
drew (``window.viewer.drawn``) must be the recorded trajectory at the slider's time, a real
mouse click on a body's drawn pixel must fill the panel with that body's recorded values,
and the clearance the page computes must meet the run's recorded minimum."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from apfcc2d.apps.cli import main
from apfcc2d.runfiles.reader import read_run

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--no-first-run", "--disable-sync"]

WORLD = {
    "name": "view_small", "dt": 0.1, "duration": 4.0,
    "bounds": {"min": [-8, -6], "max": [8, 6]},
    "agents": [{"id": "a", "start": [-5, 0], "goal": [5, 0]},
               {"id": "b", "start": [5, 0.4], "goal": [-5, 0.4]}],
    "obstacles": [{"id": "rock", "position": [0, -3], "radius": 0.8},
                  {"id": "cart", "position": [-4, 3], "radius": 0.5, "velocity": [1, 0]},
                  {"id": "wall", "shape": "polyline", "points": [[-3, 2], [3, 2]],
                   "radius": 0.1}],
}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("view")
    (d / "w.json").write_text(json.dumps(WORLD))
    assert main(["run", str(d / "w.json"), "--no-video", "-o", str(d / "run"), "--quiet"]) == 0
    assert main(["view", str(d / "run"), "--quiet"]) == 0
    return d / "run"


@pytest.fixture(scope="module")
def browser():
    assert CHROMIUM, "headless Chromium is missing: bash tools/test-deps.sh installs it"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def recorded(run_dir):
    """The trajectory as (steps, bodies) arrays, and the bodies' ids."""
    run = read_run(run_dir)
    m = len(run.world()["agents"]) + len(run.world()["obstacles"])
    tr = run.trajectory(("t", "x", "y", "vx", "vy"))
    return {c: v.reshape(-1, m) for c, v in tr.items()}


def open_page(browser, path):
    page = browser.new_page(viewport={"width": 1280, "height": 1000})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.as_uri())
    page.wait_for_function("window.viewer.ready === true || window.viewer.error", timeout=30000)
    assert page.evaluate("window.viewer.error || null") is None
    assert not errors, errors
    page.js_errors = errors  # filled by any later error: each test asserts it stays empty
    return page


def pixel(page, u, v):
    """The canvas's colour at CSS pixel (u, v), as #rrggbb."""
    return page.evaluate("""([u, v]) => {
        const c = document.getElementById('view'), r = window.devicePixelRatio || 1;
        const d = c.getContext('2d').getImageData(Math.round(u * r), Math.round(v * r), 1, 1).data;
        return '#' + [d[0], d[1], d[2]].map((x) => x.toString(16).padStart(2, '0')).join('');
    }""", [u, v])


def test_the_drawn_bodies_are_the_trajectory_at_the_slider_time(run_dir, browser):
    tr = recorded(run_dir)
    page = open_page(browser, run_dir / "view.html")
    meta = page.evaluate("window.viewer.meta")
    assert meta["stride"] == 1 and len(meta["times"]) == len(tr["t"])
    k = 2 * len(tr["t"]) // 3
    page.locator("#slider").fill(str(k))  # the slider, as a reader drags it
    drawn = page.evaluate("window.viewer.drawn")
    assert drawn["frame"] == k and drawn["t"] == tr["t"][k, 0]
    assert drawn["ids"] == ["a", "b", "rock", "cart", "wall"]
    for c in ("x", "y"):  # float32 in the page: the recorded float64 to its nearest float32
        assert drawn[c] == [float(np.float32(v)) for v in tr[c][k]]
        np.testing.assert_allclose(drawn[c], tr[c][k], atol=1e-5)
    for a in range(2):  # and drawn there: the agent's colour fills its disc at that pixel
        u, v = drawn["px"][a], drawn["py"][a]
        r = 0.25 * 0.5 * drawn["scale"]
        colour = meta["colour"][a]
        assert colour in {pixel(page, u + du, v + dv) for du, dv in
                          ((r, 0), (-r, 0), (0, r), (0, -r))}, (a, colour)
    # the cart has moved (not where it started) and the page drew it where it was
    assert drawn["x"][3] == pytest.approx(tr["x"][k, 3], abs=1e-5) and tr["x"][k, 3] > -3.9
    page.close()


def test_a_click_on_a_body_shows_its_recorded_values(run_dir, browser):
    tr = recorded(run_dir)
    metrics = json.loads((run_dir / "metrics.json").read_text())
    page = open_page(browser, run_dir / "view.html")
    k = len(tr["t"]) // 2
    page.locator("#slider").fill(str(k))
    drawn = page.evaluate("window.viewer.drawn")
    box = page.locator("#view").bounding_box()
    page.mouse.click(box["x"] + drawn["px"][1], box["y"] + drawn["py"][1])  # agent b
    assert page.evaluate("window.viewer.selected") == 1
    assert page.inner_text("#p-id") == "b"
    speed = float(np.hypot(np.float32(tr["vx"][k, 1]), np.float32(tr["vy"][k, 1])))
    shown = float(page.get_attribute("#p-speed", "data-value"))
    assert shown == pytest.approx(float(np.hypot(tr["vx"][k, 1], tr["vy"][k, 1])), rel=1e-6)
    assert page.inner_text("#p-speed") == f"{speed:.3f}"
    assert float(page.get_attribute("#p-t", "data-value")) == tr["t"][k, 0]
    # the linked plot's clearance, computed by the page from every frame, meets the
    # recorded minimum of metrics.json (the same gap, from float32 positions)
    clear = page.evaluate("Array.from(window.viewer.series.clear)")
    assert min(clear) == pytest.approx(metrics["summary"]["agents"][1]["min_clearance"],
                                       abs=1e-4)
    # a click on the moving cart selects it; stepping moves the panel's time by one frame
    page.locator("#t-follow").uncheck()
    drawn = page.evaluate("window.viewer.drawn")
    page.mouse.click(box["x"] + drawn["px"][3], box["y"] + drawn["py"][3])
    assert page.inner_text("#p-id") == "cart"
    page.locator("#fwd").click()
    assert float(page.get_attribute("#p-t", "data-value")) == tr["t"][k + 1, 0]
    assert not page.js_errors, page.js_errors
    page.close()


def test_a_page_over_budget_keeps_every_kth_step_and_says_so(run_dir, browser):
    tr = recorded(run_dir)
    out = run_dir / "small.html"
    assert main(["view", str(run_dir), "-o", str(out), "--budget-mb", "0.002", "--quiet"]) == 0
    page = open_page(browser, out)
    meta = page.evaluate("window.viewer.meta")
    k = meta["stride"]
    assert k > 1 and len(meta["times"]) == len(range(0, len(tr["t"]), k))
    assert f"one step in {k} of the run's {len(tr['t'])}" in page.inner_text("#notes")
    page.locator("#slider").fill("2")
    drawn = page.evaluate("window.viewer.drawn")
    assert drawn["t"] == tr["t"][2 * k, 0]
    np.testing.assert_allclose(drawn["x"], tr["x"][2 * k], atol=1e-5)
    page.close()


def test_the_run_report_links_the_viewer(run_dir):
    assert main(["report", str(run_dir)]) == 0
    page = (run_dir / "report.html").read_text()
    assert '<a id="viewer-link" href="view.html">' in page
    assert (run_dir / "view.html").is_file()


def test_view_refuses_what_it_cannot_replay(tmp_path, run_dir, capsys):
    assert main(["view", str(tmp_path)]) == 2
    assert "not a run folder (no world.json)" in capsys.readouterr().err
    (tmp_path / "view.html").write_text("mine")
    (tmp_path / "world.json").write_text((run_dir / "world.json").read_text())
    assert main(["view", str(tmp_path)]) == 2
    assert "exists and apfcc2d did not write it" in capsys.readouterr().err
    assert main(["view", str(run_dir), "-o", str(tmp_path / "v.txt")]) == 2
    assert "name it *.html" in capsys.readouterr().err
    (tmp_path / "view.html").unlink()
    assert main(["view", str(tmp_path)]) == 2
    assert "no trajectory" in capsys.readouterr().err


def test_the_benchmark_page_says_what_bench_viewer_last_recorded():
    """docs/benchmarks.md's viewer section is tools/bench_viewer.py's last record, which
    names the commit it measured (the measurement itself is costly: a 1000-agent run)."""
    import importlib.util

    from tests.conftest import ROOT

    spec = importlib.util.spec_from_file_location("bench_viewer",
                                                  ROOT / "tools" / "bench_viewer.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rec = json.loads(bench.RECORD.read_text())
    assert len(rec["commit"]) >= 7 and rec["commit"] != "unknown"
    page = bench.PAGE.read_text()
    assert bench.section(rec) in page
    assert rec["agents"] == 1000 and len(rec["open_ms"]) >= 3


def test_a_sensing_run_draws_its_fields_of_view_perceived_bodies_and_lidar(tmp_path, browser):
    doc = {**WORLD, "name": "view_sensing", "duration": 2.0, "seed": 3,
           "sensing": {"position_noise": 0.05, "fov": 240}, "lidar": {"beams": 8}}
    (tmp_path / "w.json").write_text(json.dumps(doc))
    run_dir = tmp_path / "run"
    assert main(["run", str(tmp_path / "w.json"), "--no-video", "-o", str(run_dir),
                 "--quiet"]) == 0
    assert main(["view", str(run_dir), "--quiet"]) == 0
    page = open_page(browser, run_dir / "view.html")
    assert page.evaluate("window.viewer.meta.recorded") == {"heading": True, "perceived": True,
                                                           "lidar": True}
    page.locator("#t-sensing").check()
    page.locator("#t-lidar").check()
    page.locator("#slider").fill("10")
    drawn = page.evaluate("window.viewer.drawn")
    np.testing.assert_allclose(drawn["x"], recorded(run_dir)["x"][10], atol=1e-5)
    assert "Sensing: not recorded" not in page.inner_text("#notes")
    assert not page.js_errors, page.js_errors
    page.close()
