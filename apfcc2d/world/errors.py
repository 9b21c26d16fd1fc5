"""Error wording: every refusal is one line, ``field.path: problem``.

The CLI prints it with the file name and exits 2. This module turns JSON Schema errors and
JSON syntax errors into that line.
"""

from __future__ import annotations

import difflib
import json
import math
from typing import Any

import jsonschema


class WorldError(ValueError):
    """A world file that cannot be run; the message names the field and the problem."""


def safe_text(s: str, limit: int = 80) -> str:
    """Text from a file, fit for one terminal line: control characters, ANSI escapes and
    lone surrogates escaped, long text cut."""
    out = "".join(c if c.isprintable() and not 0xD800 <= ord(c) <= 0xDFFF
                  else c.encode("unicode_escape", "backslashreplace").decode("ascii")
                  for c in str(s))
    return out if len(out) <= limit else out[: limit - 3] + "..."


def path_text(parts) -> str:
    """``['agents', 2, 'radius']`` as ``agents[2].radius``."""
    out = ""
    for p in parts:
        p = p if isinstance(p, int) else safe_text(p)
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


_TYPE_NAMES = {"number": "a number", "integer": "an integer", "string": "a string",
               "boolean": "true or false", "object": "an object", "array": "a list",
               "null": "null"}


def _unknown_key(err: jsonschema.ValidationError, k: str | None = None) -> str:
    allowed = list(err.schema.get("properties", {}))
    extra = [k for k in err.instance if k not in allowed]
    k = k if k is not None else (extra[0] if extra else "?")
    close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"unknown key '{safe_text(k)}'{hint}"


def describe(err: jsonschema.ValidationError) -> str:
    """The problem part of the line, in words a user reads once."""
    v, kw, inst = err.validator_value, err.validator, err.instance
    if kw == "additionalProperties":
        return _unknown_key(err)
    if kw == "required":
        return f"missing required key '{[k for k in v if k not in inst][0]}'"
    bounds = {"exclusiveMinimum": ">", "minimum": ">=", "maximum": "<="}
    if kw in bounds:
        return f"must be {bounds[kw]} {v:g}"
    if kw in ("enum", "const"):
        return "must be one of " + ", ".join(json.dumps(c) for c in (v if kw == "enum" else [v]))
    if kw == "type":
        return "must be " + " or ".join(_TYPE_NAMES.get(t, t) for t in
                                        (v if isinstance(v, list) else [v]))
    if kw in ("minItems", "maxItems") and err.schema.get("minItems") == err.schema.get("maxItems"):
        return f"must be a list of {err.schema['minItems']} numbers"
    if kw == "minItems":
        return f"needs at least {v} item{'s' if v != 1 else ''}"
    if kw == "minProperties":
        return "must name at least one of " + ", ".join(err.schema.get("properties", {}))
    if kw == "minLength":
        return "must not be empty"
    if kw == "pattern":
        return err.schema.get("x-pattern-text") or f"must match {v}"
    return err.message


def first_error(errors: list[jsonschema.ValidationError]) -> str:
    """The one line to show for a list of schema errors: the most specific problem."""
    def leaves(e: jsonschema.ValidationError):
        # anyOf (a generator block or a list of them): report inside the matching branch
        if not e.context:
            yield e
        for c in e.context:
            yield from leaves(c)

    flat = [leaf for e in errors for leaf in leaves(e)]

    def rank(e: jsonschema.ValidationError):
        # deepest first, then document order; an unknown key (likely a typo) before the
        # missing key it was meant to be
        return (-len(e.absolute_path), [str(p) for p in e.absolute_path],
                e.validator != "additionalProperties")

    err = sorted(flat, key=rank)[0]
    return f"{path_text(err.absolute_path)}: {describe(err)}"


def _surrogate(s: str) -> bool:
    return any(0xD800 <= ord(c) <= 0xDFFF for c in s)


def _path_order(line_path: tuple) -> list[tuple[int, Any]]:
    """Document order of a field path (list indices as numbers, so [2] before [10])."""
    return [(0, p) if isinstance(p, int) else (1, str(p)) for p in line_path]


def every_error(errors: list[jsonschema.ValidationError]) -> list[str]:
    """One line per problem of a document, in document order, so that a file with two typos
    is mended in one round: each unknown key its own line, each other error its most
    specific part; a missing key that an unknown key's suggestion names is left out (one
    typo, one line)."""
    found: list[tuple[tuple, str]] = []
    suggested: set[tuple[tuple, str]] = set()
    for e in errors:
        where = tuple(e.absolute_path)
        if e.validator == "additionalProperties" and isinstance(e.instance, dict):
            allowed = e.schema.get("properties", {})
            for k in [k for k in e.instance if k not in allowed]:
                found.append((where, f"{path_text(where)}: {_unknown_key(e, k)}"))
                close = difflib.get_close_matches(k, list(allowed), n=1, cutoff=0.6)
                suggested.update((where, c) for c in close)
            continue
        if e.validator == "required" and isinstance(e.instance, dict):
            for k in [k for k in e.validator_value if k not in e.instance]:
                found.append((where, f"{path_text(where)}: missing required key '{k}'"))
            continue
        found.append((where, first_error([e])))
    lines: list[tuple[tuple, str]] = []
    for where, line in found:
        missing = line.rsplit("missing required key '", 1)
        if len(missing) == 2 and (where, missing[1][:-1]) in suggested:
            continue
        if (where, line) not in lines:
            lines.append((where, line))
    return [line for _, line in sorted(lines, key=lambda x: _path_order(x[0]))]


def nonfinite(node: Any, path: list) -> str | None:
    """Path of the first NaN or infinity in a parsed document (JSON itself has neither),
    or of the first text holding a lone surrogate (no file or terminal can take it)."""
    if isinstance(node, float) and not math.isfinite(node):
        return f"{path_text(path)}: must be a finite number, not {node}"
    if isinstance(node, str) and _surrogate(node):
        return f"{path_text(path)}: holds a lone surrogate (not valid Unicode text)"
    if isinstance(node, dict) and any(_surrogate(k) for k in node):
        k = next(k for k in node if _surrogate(k))
        return f"{path_text([*path, k])}: a key holding a lone surrogate"
    items = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for k, v in items:
        found = nonfinite(v, [*path, k])
        if found:
            return found
    return None


class DuplicateKey(ValueError):
    pass


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object whose keys are unique (a second "agents" would silently win)."""
    doc: dict[str, Any] = {}
    for k, v in pairs:
        if k in doc:
            raise DuplicateKey(k)
        doc[k] = v
    return doc


def parse(text: str) -> dict[str, Any]:
    """JSON text to a dict, or a WorldError that says where the syntax broke."""
    if not text.strip():
        raise WorldError("(top level): the file is empty")
    if "\x00" in text:
        raise WorldError("(top level): not a text file")
    try:
        doc = json.loads(text, object_pairs_hook=_no_duplicates)
    except DuplicateKey as e:
        raise WorldError(f"{safe_text(e.args[0])}: the key is given twice in one object") from None
    except json.JSONDecodeError as e:
        raise WorldError(f"line {e.lineno} column {e.colno}: invalid JSON: {e.msg}") from None
    except RecursionError:
        raise WorldError("(top level): nested too deeply") from None
    if not isinstance(doc, dict):
        raise WorldError("(top level): must be an object")
    bad = nonfinite(doc, [])
    if bad:
        raise WorldError(bad)
    return doc
