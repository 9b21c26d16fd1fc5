"""World files: the format (``spec``), its JSON Schema (``schema``), error wording
(``errors``), building (``build``) and the checks a schema cannot make (``checks``).

A refused file raises ``WorldError`` whose text is one line, ``field.path: problem``.
"""

from apfcc2d.world.build import build, document, load, planner_spec, with_params, with_planner
from apfcc2d.world.checks import MAX_BODIES, MAX_STEPS, TRAIL_BUDGET
from apfcc2d.world.errors import WorldError, parse
from apfcc2d.world.schema import schema
from apfcc2d.world.spec import LIMIT, AgentSpec, ObstacleSpec, PlannerSpec, RenderSpec, World

AGENT_DEFAULTS = AgentSpec.defaults()

__all__ = [
    "AGENT_DEFAULTS", "LIMIT", "MAX_BODIES", "MAX_STEPS", "TRAIL_BUDGET", "AgentSpec",
    "ObstacleSpec", "PlannerSpec", "RenderSpec", "World", "WorldError", "build", "load",
    "document", "parse", "planner_spec", "schema", "with_params", "with_planner",
]
