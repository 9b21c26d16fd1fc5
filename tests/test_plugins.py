"""Planners and behaviours of another installed package, through entry points: the example
plugin (examples/plugin) put on the path as an installed distribution (its dist-info),
then used by name from run, sweep, compare and validate; a broken one named in one line."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

from tests.conftest import ROOT

PLUGIN = ROOT / "examples" / "plugin"


def _dist(site: Path, name: str, groups: dict[str, dict[str, str]]) -> None:
    """A distribution's dist-info, as pip leaves it: METADATA and entry_points.txt."""
    info = site / f"{name.replace('-', '_')}-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1.0\n")
    lines = []
    for group, eps in groups.items():
        lines += [f"[{group}]", *(f"{k} = {v}" for k, v in eps.items()), ""]
    (info / "entry_points.txt").write_text("\n".join(lines))


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A folder holding the example plugin installed, and a broken plugin beside it."""
    site = tmp_path_factory.mktemp("site")
    shutil.copy(PLUGIN / "apfcc2d_straight.py", site)
    project = tomllib.loads((PLUGIN / "pyproject.toml").read_text())["project"]
    _dist(site, project["name"], project["entry-points"])
    _dist(site, "apfcc2d-broken", {"apfcc2d.planners": {"broken": "apfcc2d_straight:nope"}})
    return site


def cli(site: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": f"{site}{os.pathsep}{ROOT}"}
    return subprocess.run([sys.executable, "-m", "apfcc2d", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def broken_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "plugin 'broken'" in line]


def test_a_plugin_planner_runs_by_name_and_a_broken_one_is_one_line(site, tmp_path):
    r = cli(site, "run", "worlds/head_on.json", "--planner", "straight", "-o",
            str(tmp_path / "run"), "--no-video", "--trajectory", "none", "--quiet")
    assert r.returncode in (0, 1), r.stderr
    assert "Traceback" not in r.stderr
    assert broken_lines(r.stderr) == [
        "apfcc2d: plugin 'broken' (apfcc2d.planners = apfcc2d_straight:nope) not loaded: "
        "AttributeError: module 'apfcc2d_straight' has no attribute 'nope'"]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert [g["type"] for g in metrics["planners"]] == ["straight"]
    assert metrics["planners"][0]["params"] == {"slow_within": 1.0}
    # straight is blind: head-on, the two robots meet
    assert metrics["summary"]["contacts"] > 0


def test_a_broken_plugin_is_refused_by_name_and_the_builtins_still_run(site, tmp_path):
    r = cli(site, "run", "worlds/head_on.json", "--planner", "broken", "-o",
            str(tmp_path / "b"), "--no-video")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "its plugin failed to load" in r.stderr.splitlines()[-1]
    assert not (tmp_path / "b").exists()
    ok = cli(site, "run", "worlds/head_on.json", "-o", str(tmp_path / "a"), "--no-video",
             "--trajectory", "none", "--quiet")
    assert ok.returncode == 0, ok.stderr


def test_sweep_and_compare_set_a_plugin_beside_the_builtins(site, tmp_path):
    r = cli(site, "sweep", "worlds/head_on.json", "--planners", "straight,apfcc", "--seeds",
            "0", "-j", "1", "-o", str(tmp_path / "s"), "--quiet")
    assert r.returncode in (0, 1), r.stderr
    rows = list(csv.DictReader((tmp_path / "s" / "results.csv").open()))
    assert sorted(row["planner"] for row in rows) == ["apfcc", "straight"]
    assert all(not row["error"] for row in rows)
    c = cli(site, "compare", "worlds/head_on.json", "--planners", "straight,apfcc", "-o",
            str(tmp_path / "c"), "--quiet")
    assert c.returncode in (0, 1), c.stderr
    assert "straight" in (tmp_path / "c" / "compare.csv").read_text()


def test_plugins_keep_the_planner_contract_and_behaviours_load_too(site, tmp_path):
    code = ("from apfcc2d import check_planner, behavior_names\n"
            "check_planner('straight')\nprint(behavior_names())")
    env = {**os.environ, "PYTHONPATH": f"{site}{os.pathsep}{ROOT}"}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "'standing'" in r.stdout
    world = {"name": "w", "duration": 2, "agents": [{"id": "r", "start": [0, 0],
                                                     "goal": [3, 0]}],
             "obstacles": [{"id": "p", "position": [0, 3], "radius": 0.3,
                            "behavior": {"type": "standing", "goal": [1, 3]}}]}
    path = tmp_path / "w.json"
    path.write_text(json.dumps(world))
    v = cli(site, "validate", str(path))
    assert v.returncode == 0, v.stderr


def test_a_world_file_naming_a_plugin_is_checked_with_the_plugins_names(site, tmp_path,
                                                                         monkeypatch):
    """The check against the built-ins alone refuses ``straight``; the plugins' schema then
    accepts it and its parameter, twice (the second time remembered), and names a
    parameter the plugin does not have."""
    doc = json.loads((ROOT / "worlds" / "head_on.json").read_text())
    doc["planner"] = {"type": "straight", "slow_within": 0.5}
    world = tmp_path / "w.json"
    world.write_text(json.dumps(doc))
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(tmp_path / "cache"))
    for k in range(2):
        r = cli(site, "run", str(world), "-o", str(tmp_path / f"r{k}"), "--no-video",
                "--trajectory", "none", "--quiet")
        assert r.returncode in (0, 1) and "Traceback" not in r.stderr, r.stderr
        metrics = json.loads((tmp_path / f"r{k}" / "metrics.json").read_text())
        assert metrics["planners"][0]["params"] == {"slow_within": 0.5}
    doc["planner"]["slow_inside"] = 1.0
    world.write_text(json.dumps(doc))
    bad = cli(site, "run", str(world), "-o", str(tmp_path / "bad"), "--no-video")
    assert bad.returncode == 2 and "slow_inside" in bad.stderr.splitlines()[-1], bad.stderr
    assert not (tmp_path / "bad").exists()
