"""The JSON Schema of the world format, read off the declarations in ``spec`` and the
planner registry (so a registered planner's parameters are part of the format)."""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
from typing import Any

from apfcc2d.world import generate, kept
from apfcc2d.world.errors import WorldError, every_error, first_error
from apfcc2d.world.spec import World


def schema() -> dict[str, Any]:
    """The JSON Schema of the world format (built from the declarations and the registry)."""
    top = World.object_schema({"generate": generate.schema()})
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "apfcc2d world", **top}


def check_schema(doc: dict[str, Any]) -> None:
    """Raise WorldError with the most specific problem, if the document breaks the schema.
    A document of plain JSON values found valid is remembered (``kept``: a line, its text's
    digest, in a file named by the schema and jsonschema's version), so loading it again
    skips jsonschema (its import and the walk); a problem is always found afresh."""
    top = schema()
    mark = _valid_mark(top, doc)
    if mark is not None and kept.has_line(*mark):
        return
    import jsonschema  # loads when a document is checked (start-up)

    errors = list(jsonschema.Draft202012Validator(top).iter_errors(doc))
    if errors:
        raise WorldError(first_error(errors))
    if mark is not None:
        kept.add_line(*mark)


def _valid_mark(top: dict[str, Any], doc: Any) -> tuple[str, bytes] | None:
    """(file, line) a valid ``doc`` is remembered by, or None when it holds anything but
    JSON's own values (a tuple or a number type of its own could check otherwise than its
    JSON text)."""
    if kept.cache_dir() is None or not _plain(doc):
        return None
    try:
        version = importlib.metadata.version("jsonschema")
    except importlib.metadata.PackageNotFoundError:
        return None
    file = kept.name("valid", version.encode(), json.dumps(top, sort_keys=True).encode())
    line = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest().encode()
    return file, line


def _plain(doc: Any) -> bool:
    """Whether ``doc`` is made of dicts with str keys, lists, str, int, float, bool and None
    only (their exact types), walked without recursion (a deep document is fine)."""
    todo = [doc]
    while todo:
        x = todo.pop()
        t = type(x)
        if t is dict:
            if not all(type(k) is str for k in x):
                return False
            todo.extend(x.values())
        elif t is list:
            todo.extend(x)
        elif t not in _SCALARS:
            return False
    return True


_SCALARS = (str, int, float, bool, type(None))


def schema_problems(doc: dict[str, Any]) -> list[str]:
    """Every way the document breaks the schema, one line each (``validate`` shows them
    all; a run stops at the first)."""
    import jsonschema

    return every_error(list(jsonschema.Draft202012Validator(schema()).iter_errors(doc)))
