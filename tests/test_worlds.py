"""Every shipped world runs through the engine and meets its own ``expect`` block, and the
README's pedestrian-wall table (tools/pedestrian_walls.py's output) is what these runs
give."""

import re

import pytest

from apfcc2d.recording.runner import run
from apfcc2d.world import load
from tests.conftest import ROOT, WORLDS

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
    gap = m.get("pedestrian_wall_gap")
    if gap is not None or path.stem in PEDESTRIAN_WALLS:  # the README's row is this run's
        peds = sum(o.behavior is not None for o in world.obstacles)
        assert PEDESTRIAN_WALLS.get(path.stem) == (peds, f"{gap:.2f}"), path.stem
