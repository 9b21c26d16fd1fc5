"""Every shipped world runs through the engine and meets its own ``expect`` block; the
README's APF-CC column of the world table (tools/gen_readme_tables.py's) and its
pedestrian-wall table (tools/pedestrian_walls.py's) are what these same runs give."""

import importlib.util
import re

import pytest

from apfcc2d.apps.compare import row
from apfcc2d.recording.runner import run
from apfcc2d.world import load, with_planner
from tests.conftest import ROOT, WORLDS

_spec = importlib.util.spec_from_file_location("gen_readme_tables",
                                               ROOT / "tools" / "gen_readme_tables.py")
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)
README_CELLS = gen.readme_cells((ROOT / "README.md").read_text())

FILES = sorted(WORLDS.glob("*.json"))
PEDESTRIAN_WALLS = {name: (int(peds), gap) for name, peds, gap in re.findall(
    r"^\| `(\w+)` \| (\d+) \| (-?[0-9.]+) \|$", (ROOT / "README.md").read_text(), re.M)}


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_world_meets_its_expectations(path):
    world = load(path)
    m = run(world, out_dir=None).metrics
    failed = [c for c in m["expect"]["checks"] if not c["ok"]]
    assert not failed, failed
    assert world.expect, "every shipped world says what it must show"
    if world.expect.get("collision_free", True):
        assert m["summary"]["contacts"] == 0
        assert m["summary"]["min_clearance"] is None or m["summary"]["min_clearance"] > 0
    if world.expect.get("reach_goal"):
        assert all(a["status"] == "arrived" for a in m["summary"]["agents"])
    if with_planner(world, "apfcc") == world:  # the run compare makes for the table
        assert gen.cell(row(world, "apfcc", m)) == README_CELLS[path.stem][0], path.stem
    gap = m.get("pedestrian_wall_gap")
    if gap is not None or path.stem in PEDESTRIAN_WALLS:  # the README's row is this run's
        peds = sum(o.behavior is not None for o in world.obstacles)
        assert PEDESTRIAN_WALLS.get(path.stem) == (peds, f"{gap:.2f}"), path.stem
