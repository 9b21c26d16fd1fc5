"""An apfcc2d plugin from another package: a planner (``straight``) and a pedestrian
behaviour (``standing``), found by apfcc2d through this package's entry points."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d import Param, PlannerInput, PlannerOutput


def straight(inp: PlannerInput, params: Mapping[str, Any]) -> PlannerOutput:
    """Straight at the goal, blind to every body: the baseline every planner must beat."""
    e = inp.goal - inp.q
    dist = np.hypot(e[:, 0], e[:, 1])
    speed = inp.max_speed * np.minimum(1.0, dist / float(params["slow_within"]))
    v = e * (speed / np.maximum(dist, 1e-12))[:, None]
    zero = np.zeros_like(v)
    none = np.zeros(inp.n, np.int64)
    return PlannerOutput(v, v.copy(), zero, zero.copy(), none, none.copy())


straight.params = {"slow_within": Param(1.0, {"type": "number", "exclusiveMinimum": 0},
                                        "slow down within this many metres of the goal")}
straight.output = "velocity"


def standing(params: list[Mapping[str, Any]], members: np.ndarray, radius: np.ndarray):
    """Pedestrians that stand where they are."""

    def step(crowd) -> np.ndarray:
        return np.zeros((len(crowd.members), 2))

    return step


standing.params = {}
