"""Planners: pure functions of arrays. Importing this package registers the built-ins."""

from . import apfcc as _builtin  # noqa: F401  (registers "apf" and "apfcc")
from . import orca as _orca  # noqa: F401  (registers "orca"; needs pyrvo only when used)
from .base import (
    Param,
    PlannerInfo,
    PlannerInput,
    PlannerOutput,
    clip_norm,
    get_planner,
    planner_names,
    register_planner,
)

__all__ = [
    "Param",
    "PlannerInfo",
    "PlannerInput",
    "PlannerOutput",
    "clip_norm",
    "get_planner",
    "planner_names",
    "register_planner",
]
