"""Reactive obstacles (pedestrians): a registry of behaviours and the built-ins, ``orca``
(pyrvo, the ``orca`` extra) and ``social_force`` (numpy)."""

from apfcc2d.behaviors import orca_pedestrians as _orca  # noqa: F401  (registers "orca"; needs pyrvo only when used)
from apfcc2d.behaviors import social_force as _sf  # noqa: F401  (registers "social_force")
from apfcc2d.behaviors.crowd import (
    BehaviorInfo,
    Crowd,
    Walls,
    behavior_names,
    behavior_schema,
    get_behavior,
    goal_list,
    preferred_velocity,
    register_behavior,
    with_defaults,
)

__all__ = ["BehaviorInfo", "Crowd", "Walls", "behavior_names", "behavior_schema", "get_behavior",
           "goal_list", "preferred_velocity", "register_behavior", "with_defaults"]
