"""The JSON Schema of the world format, read off the declarations in ``spec`` and the
planner registry (so a registered planner's parameters are part of the format)."""

from __future__ import annotations

from typing import Any

import jsonschema

from .. import generate
from ..planners import get_planner, planner_names
from .errors import WorldError, first_error
from .spec import World


def planner_schema() -> dict[str, Any]:
    """``planner`` blocks: ``type`` names a registered planner, its parameters sit beside it."""
    branches = []
    union: dict[str, Any] = {}
    for name in planner_names():
        info = get_planner(name)
        props = {"type": {"const": name}}
        props.update({k: dict(p.schema, description=p.doc) for k, p in info.params.items()})
        union.update({k: v for k, v in props.items() if k != "type"})
        branches.append(
            {
                "if": {"required": ["type"], "properties": {"type": {"const": name}}},
                "then": {"properties": props, "additionalProperties": False},
            }
        )
    # No type: the planner is inherited (an agent's block); its keys are checked against
    # that planner once it is known.
    branches.append({"if": {"not": {"required": ["type"]}},
                     "then": {"properties": union, "additionalProperties": False}})
    return {
        "type": "object",
        "properties": {"type": {"enum": planner_names()}},
        "allOf": branches,
        "description": "planner.type names a registered planner; its parameters sit beside it",
    }


def schema() -> dict[str, Any]:
    """The JSON Schema of the world format (built from the declarations and the registry)."""
    top = World.object_schema({"generate": generate.schema()})
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "apfcc2d world", **top}


def check_schema(doc: dict[str, Any]) -> None:
    """Raise WorldError with the most specific problem, if the document breaks the schema."""
    errors = list(jsonschema.Draft202012Validator(schema()).iter_errors(doc))
    if errors:
        raise WorldError(first_error(errors))
