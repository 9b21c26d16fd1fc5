"""apfcc2d: APF fused with collision cones, among moving obstacles, in a pymunk world.

The public API is the names below (``__all__``); docs/api.md shows them at work. Every
other module is internal: importable, but free to change. Names load on first use, so
``import apfcc2d`` (and ``apfcc2d --help``) stays cheap.

>>> import apfcc2d
>>> world = apfcc2d.build({"name": "one", "duration": 5.0,
...                        "agents": [{"id": "r", "start": [0, 0], "goal": [3, 0]}]})
>>> sim = apfcc2d.Simulation(world)
>>> first = sim.step()
>>> first.t, round(sim.t, 2), first.pos.shape
(0.0, 0.05, (1, 2))
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: public name -> the module that defines it
_WHERE = {
    # world files
    "load": "apfcc2d.world", "build": "apfcc2d.world", "World": "apfcc2d.world",
    "WorldError": "apfcc2d.world",
    # running
    "run": "apfcc2d.recording.runner", "RunResult": "apfcc2d.recording.runner",
    "Simulation": "apfcc2d.sim", "Step": "apfcc2d.sim",
    # planners and pedestrian behaviours
    "register_planner": "apfcc2d.planners", "get_planner": "apfcc2d.planners",
    "planner_names": "apfcc2d.planners", "check_planner": "apfcc2d.planners",
    "Param": "apfcc2d.planners", "PlannerInput": "apfcc2d.planners",
    "PlannerOutput": "apfcc2d.planners", "register_behavior": "apfcc2d.behaviors",
    "behavior_names": "apfcc2d.behaviors",
    # run folders
    "read_run": "apfcc2d.runfiles.reader", "RunFolder": "apfcc2d.runfiles.reader",
}

__all__ = ["__version__", *_WHERE]


def __getattr__(name: str) -> Any:
    """Load a public name from its module on first use (PEP 562)."""
    if name not in _WHERE:
        raise AttributeError(f"module 'apfcc2d' has no attribute {name!r}")
    value = getattr(importlib.import_module(_WHERE[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
