"""Planners: pure functions of arrays. Importing this package registers the built-ins."""

from apfcc2d.planners import apfcc as _builtin  # noqa: F401  (registers "apf" and "apfcc")
from apfcc2d.planners import hrvo as _hrvo  # noqa: F401  (registers "hrvo")
from apfcc2d.planners import orca_baseline as _orca  # noqa: F401  (registers "orca"; needs pyrvo only when used)
from apfcc2d.planners import social_force_law as _sf  # noqa: F401  (registers "social_force")
from apfcc2d.planners.check import PlannerCheckError, check_planner
from apfcc2d.planners.contract import (
    DEFAULT_SENSING,
    Capsules,
    Param,
    PlannerInfo,
    PlannerInput,
    PlannerOutput,
    Steering,
    clip_norm,
    get_planner,
    planner_names,
    register_planner,
    sensing_range,
)

__all__ = [
    "Capsules",
    "DEFAULT_SENSING",
    "Param",
    "PlannerCheckError",
    "check_planner",
    "sensing_range",
    "PlannerInfo",
    "PlannerInput",
    "PlannerOutput",
    "Steering",
    "clip_norm",
    "get_planner",
    "planner_names",
    "register_planner",
]
