"""Samplers in world files: a value written ``{"uniform": [a, b]}``, ``{"choice": [...]}`` or
``{"normal": [mu, sigma]}`` is drawn from the world's seed when the file is loaded, before
the schema checks the drawn value (as navground's YAML samplers, drawn once per run).

The draws come from their own stream (the seed and 7), in document order, so a file
without samplers is untouched and a generator's draws do not move when a sampler is added.
The built world holds the drawn values, so a run folder's world.json re-runs the same.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from apfcc2d.world.errors import WorldError, path_text

KINDS = ("uniform", "choice", "normal")
#: keys whose values are never drawn: what names the world and seeds the draws
FIXED = ("name", "seed")


def is_sampler(node: Any) -> bool:
    """An object one of whose keys names a sampler."""
    return isinstance(node, dict) and any(k in node for k in KINDS)


def has_samplers(node: Any) -> bool:
    if is_sampler(node):
        return True
    items = node.values() if isinstance(node, dict) else node if isinstance(node, list) else ()
    return any(has_samplers(v) for v in items)


def _problem(node: dict[str, Any]) -> str | None:
    """What is wrong with a sampler object, in words (None: it can be drawn)."""
    if len(node) != 1:
        return f"a sampler holds one key ({', '.join(KINDS)}), not {len(node)}"
    kind, v = next(iter(node.items()))
    if kind == "choice":
        return None if isinstance(v, list) and v else "choice: must be a non-empty list"
    pair = (isinstance(v, list) and len(v) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v))
    if not pair:
        return f"{kind}: must be a list of 2 numbers"
    if kind == "uniform" and v[0] > v[1]:
        return "uniform: [low, high] needs low <= high"
    if kind == "normal" and v[1] < 0:
        return "normal: [mu, sigma] needs sigma >= 0"
    return None


def _draw(node: dict[str, Any], rng: np.random.Generator) -> Any:
    kind, v = next(iter(node.items()))
    if kind == "uniform":
        return float(rng.uniform(v[0], v[1]))
    if kind == "normal":
        return float(rng.normal(v[0], v[1]))
    return v[int(rng.integers(len(v)))]


def _walk(node: Any, path: list, rng: np.random.Generator, drawn: list[str]) -> Any:
    if is_sampler(node):
        problem = _problem(node)
        if problem:
            raise WorldError(f"{path_text(path)}: {problem}")
        value = _walk(_draw(node, rng), path, rng, drawn)  # a choice may hold samplers
        drawn.append(f"{path_text(path)} = {value!r} (drawn from {next(iter(node))})")
        return value
    if isinstance(node, dict):
        return {k: _walk(v, [*path, k], rng, drawn) for k, v in node.items()}
    if isinstance(node, list):
        return [_walk(v, [*path, k], rng, drawn) for k, v in enumerate(node)]
    return node


def draw(doc: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """The document with every sampler drawn from its seed, and one note per draw; a
    document without samplers comes back as it is."""
    if not has_samplers(doc):
        return doc, []
    for k in FIXED:
        if is_sampler(doc.get(k)):
            raise WorldError(f"{k}: cannot be drawn by a sampler (the draws depend on it)")
    seed = doc.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        return doc, []  # the schema refuses the seed itself
    rng = np.random.default_rng([seed, 7])
    drawn: list[str] = []
    out = _walk(doc, [], rng, drawn)
    return out, drawn
