"""The names the command line offers before it loads anything heavy: the kinematic models
with their parameters' defaults, and the sensing presets. ``world/robot.py`` builds the schemas
and conversions from them; ``apfcc2d --help`` reads them here, outside the ``world``
package, whose import loads the schema, numpy and the pedestrian models.
"""

from __future__ import annotations

from typing import Any

#: each model's parameters and their defaults (None: derived from the agent, see robot.py)
KINEMATICS: dict[str, dict[str, Any]] = {
    "holonomic": {},
    "unicycle": {"max_angular_speed": 2.0, "turn_gain": 4.0, "tracking_margin": 0.1,
                 "reverse": False},
    "diff_drive": {"wheel_base": None, "max_wheel_speed": None, "turn_gain": 4.0,
                   "tracking_margin": 0.1, "reverse": False},
    "bicycle": {"wheel_base": None, "max_steering_angle": 0.6, "turn_gain": 4.0,
                "tracking_margin": 0.1},
}
#: ``--sensing`` presets
SENSING_PRESETS = {
    "exact": None,
    "noisy": {"position_noise": 0.05, "velocity": "estimated", "latency": 0.1, "fov": 240.0},
}
