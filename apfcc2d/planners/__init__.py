"""Planners: pure functions of arrays. Importing this package registers the built-ins."""

from . import apfcc as _builtin  # noqa: F401  (registers "apf" and "apfcc")
from . import orca as _orca  # noqa: F401  (registers "orca"; needs pyrvo only when used)
from .base import (
    DEFAULT_SENSING,
    Param,
    PlannerInfo,
    PlannerInput,
    PlannerOutput,
    clip_norm,
    get_planner,
    planner_names,
    register_planner,
    sensing_range,
)
from .check import PlannerCheckError, check_planner

__all__ = [
    "DEFAULT_SENSING",
    "Param",
    "PlannerCheckError",
    "check_planner",
    "sensing_range",
    "PlannerInfo",
    "PlannerInput",
    "PlannerOutput",
    "clip_norm",
    "get_planner",
    "planner_names",
    "register_planner",
]
