"""Every shipped world runs through the engine and meets its own ``expect`` block."""

import pytest

from apfcc2d.recording.runner import run
from apfcc2d.world import load
from tests.conftest import WORLDS

FILES = sorted(WORLDS.glob("*.json"))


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
