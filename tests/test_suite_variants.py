"""tools/suite_variants.py: what a unicycle run must do to pass."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from suite_variants import unicycle_pass  # noqa: E402

ARRIVES = {"success": True, "contacts": 0, "expect": True, "time": 10.0}
LOOPS = {"success": False, "contacts": 0, "expect": True, "time": None}


def test_a_world_that_arrives_asks_for_arrival_within_half_as_long_again():
    assert unicycle_pass(ARRIVES, {**ARRIVES, "time": 15.0}, 1.5)
    assert not unicycle_pass(ARRIVES, {**ARRIVES, "time": 16.0}, 1.6)
    assert not unicycle_pass(ARRIVES, {**LOOPS, "expect": False}, None)


def test_a_world_made_not_to_arrive_is_judged_on_its_expect_block_and_contacts():
    assert unicycle_pass(LOOPS, LOOPS, None)  # navground's Cross: legs, no arrival
    assert not unicycle_pass(LOOPS, {**LOOPS, "expect": False}, None)  # too few legs
    assert not unicycle_pass(LOOPS, {**LOOPS, "contacts": 2}, None)
    assert not unicycle_pass(LOOPS, {"refused": "no"}, None)
