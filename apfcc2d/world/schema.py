"""The JSON Schema of the world format, read off the declarations in ``spec`` and the
planner registry (so a registered planner's parameters are part of the format)."""

from __future__ import annotations

from typing import Any

from apfcc2d.world import generate
from apfcc2d.world.errors import WorldError, every_error, first_error
from apfcc2d.world.spec import World


def schema() -> dict[str, Any]:
    """The JSON Schema of the world format (built from the declarations and the registry)."""
    top = World.object_schema({"generate": generate.schema()})
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "apfcc2d world", **top}


def check_schema(doc: dict[str, Any]) -> None:
    """Raise WorldError with the most specific problem, if the document breaks the schema."""
    import jsonschema  # loads when a document is checked (start-up)

    errors = list(jsonschema.Draft202012Validator(schema()).iter_errors(doc))
    if errors:
        raise WorldError(first_error(errors))


def schema_problems(doc: dict[str, Any]) -> list[str]:
    """Every way the document breaks the schema, one line each (``validate`` shows them
    all; a run stops at the first)."""
    import jsonschema

    return every_error(list(jsonschema.Draft202012Validator(schema()).iter_errors(doc)))
