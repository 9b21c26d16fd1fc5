"""The ``apfcc`` parameters of steered robots' escape check (``escape.backup``), used with
``rollout_step``: kept apart from ``apfcc_params`` so that the holonomic union's
parameters and these change separately."""

from __future__ import annotations

from apfcc2d.planners.contract import Param

STEER_PARAMS: dict[str, Param] = {
    "backup": Param(
        None, {"type": ["number", "null"], "exclusiveMinimum": 0},
        "union, steered robots with ``rollout_step``: seconds a candidate trajectory is "
        "followed before an escape manoeuvre must still be open (full ahead, stop or full "
        "back at the acceleration limit, turning left, right or not at the turn limit, "
        "for ``backup_horizon`` seconds more); candidates with no free escape come after "
        "every safe one, the longest free first (an inevitable-collision-state check: a "
        "sluggish robot cannot leave a person's way in the last second). null (the "
        "default): off"),
    "backup_horizon": Param(4.0, {"type": "number", "exclusiveMinimum": 0},
                            "union, ``backup``: seconds each escape manoeuvre must stay free"),
    "backup_margin": Param(0.05, {"type": "number", "minimum": 0},
                           "union, ``backup``: metres added to the radius sum of the "
                           "escape check"),
    "backup_growth": Param(0.05, {"type": "number", "minimum": 0},
                           "union, ``backup``: m/s by which the escape check's discs grow "
                           "per second ahead (the people may change their velocity)"),
}
