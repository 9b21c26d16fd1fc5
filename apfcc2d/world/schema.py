"""The JSON Schema of the world format, read off the declarations in ``spec`` and the
planner registry (so a registered planner's parameters are part of the format)."""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
from pathlib import Path
from typing import Any

from apfcc2d import plugins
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
    skips jsonschema (its import and the walk); a problem is always found afresh. The
    document is checked first against what is registered (the built-ins: no plugin loaded,
    no installed package read), then, if that fails, with every plugin's names."""
    with plugins.registered_only():
        now = schema()
    if _kept_valid(now, doc):
        return
    full = schema()
    tops = [now] if full == now else [now, full]
    if len(tops) > 1 and _kept_valid(full, doc):
        return
    import jsonschema  # loads when a document is checked (start-up)

    for top in tops:
        errors = list(jsonschema.Draft202012Validator(top).iter_errors(doc))
        if not errors:
            mark = _valid_mark(top, doc)
            if mark is not None:
                kept.add_line(*mark)
            return
    raise WorldError(first_error(errors))


def _kept_valid(top: dict[str, Any], doc: Any) -> bool:
    """Whether ``doc`` was found valid against ``top`` before (``kept``)."""
    mark = _valid_mark(top, doc)
    return mark is not None and kept.has_line(*mark)


def _valid_mark(top: dict[str, Any], doc: Any) -> tuple[str, bytes] | None:
    """(file, line) a valid ``doc`` is remembered by, or None when it holds anything but
    JSON's own values (a tuple or a number type of its own could check otherwise than its
    JSON text)."""
    if kept.cache_dir() is None or not _plain(doc):
        return None
    version = _version("jsonschema")
    if version is None:
        return None
    file = kept.name("valid", version.encode(), json.dumps(top, sort_keys=True).encode())
    line = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest().encode()
    return file, line


@functools.cache
def _version(package: str) -> str | None:
    """The installed version of ``package``: the name of its ``.dist-info`` folder beside
    it, as pip leaves it (no import of it, nor of ``importlib.metadata``, which costs a run
    about 30 ms), else ``importlib.metadata``'s answer; None if it is not installed."""
    spec = importlib.util.find_spec(package)
    if spec is None or spec.origin is None:
        return None
    site = Path(spec.origin).parent.parent
    head = f"{package}-"
    try:
        found = [e.name for e in os.scandir(site)
                 if e.name.startswith(head) and e.name.endswith(".dist-info")]
    except OSError:
        found = []
    if len(found) == 1:
        return found[0][len(head): -len(".dist-info")]
    import importlib.metadata as metadata

    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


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
