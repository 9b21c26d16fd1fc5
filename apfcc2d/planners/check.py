"""``check_planner``: the contract every registered planner must keep, checked on random
steps (as Gymnasium's ``check_env`` holds environments to theirs).

>>> check_planner("apfcc")  # raises PlannerCheckError naming the broken rule, if any
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.planners.contract import PlannerInput, PlannerOutput, get_planner


class PlannerCheckError(AssertionError):
    """A planner broke its contract; the message says which rule."""


def random_input(rng: np.random.Generator, n: int = 6, k: int = 4,
                 bounds: bool = True) -> PlannerInput:
    """A random but valid step: n agents and k obstacles in a 20 x 20 box, all pairs seen."""
    m = n + k
    body_q = rng.uniform(-8, 8, (m, 2))
    body_v = rng.uniform(-1, 1, (m, 2))
    body_r = rng.uniform(0.2, 0.8, m)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    keep = i != j
    return PlannerInput(q=body_q[:n], v=body_v[:n], goal=rng.uniform(-8, 8, (n, 2)),
                        radius=body_r[:n], max_speed=rng.uniform(0.5, 2.0, n), body_q=body_q,
                        body_v=body_v, body_r=body_r, pair_i=i[keep].ravel(),
                        pair_j=j[keep].ravel(), self_body=np.arange(n),
                        bounds=np.array([[-10.0, -10.0], [10.0, 10.0]]) if bounds else None,
                        dt=0.1)


def _require(ok: bool, name: str, rule: str) -> None:
    if not ok:
        raise PlannerCheckError(f"planner {name!r}: {rule}")


def _check_output(name: str, out: Any, n: int) -> None:
    _require(isinstance(out, PlannerOutput), name, "must return a PlannerOutput")
    for field in ("command", "f_att", "f_rep", "f_cc"):
        a = np.asarray(getattr(out, field))
        _require(a.shape == (n, 2), name, f"{field} must have shape ({n}, 2), not {a.shape}")
        _require(np.issubdtype(a.dtype, np.floating), name, f"{field} must be floating point")
        _require(bool(np.isfinite(a).all()), name, f"{field} must be finite")
    for field in ("n_cones", "n_inside"):
        a = np.asarray(getattr(out, field))
        _require(a.shape == (n,) and np.issubdtype(a.dtype, np.integer), name,
                 f"{field} must be {n} integers")
    c = np.asarray(out.cone_i)
    _require(c.ndim == 1 and np.asarray(out.cone_a).shape == (len(c), 2)
             and np.asarray(out.cone_b).shape == (len(c), 2), name,
             "cone_i, cone_a and cone_b must describe the same cones")
    _require(bool(((c >= 0) & (c < n)).all()), name, "cone_i must index this call's agents")


def _same(a: PlannerOutput, b: PlannerOutput) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f))
               for f in ("command", "f_att", "f_rep", "f_cc", "n_cones", "n_inside"))


def check_planner(name: str, params: Mapping[str, Any] | None = None, seed: int = 0,
                  trials: int = 5) -> None:
    """Shapes, dtypes, finiteness and determinism of ``name``'s output on random steps,
    with its defaults (updated by ``params``), with and without bounds, and with no pairs."""
    info = get_planner(name)
    p = {k: v.default for k, v in info.params.items()} | dict(params or {})
    rng = np.random.default_rng(seed)
    for t in range(trials):
        inp = random_input(rng, bounds=t % 2 == 0)
        if t == trials - 1:  # an agent that sees nobody
            inp.pair_i, inp.pair_j = inp.pair_i[:0], inp.pair_j[:0]
        first = info.make(p)(inp, p)
        _check_output(name, first, inp.n)
        again = info.make(p)(inp, p)
        _require(_same(first, again), name, "the same input must give the same output")
