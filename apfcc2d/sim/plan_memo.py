"""A pure planner's last call, kept while the world stands still: a planner registered as a
function (not a ``factory``) is a function of its input alone, so an input equal to the last
one bit for bit gives the last output, and the call can be skipped. A stuck agent that
waits out a run's duration (``trap``, a baseline caught in a local minimum) repeats the
same step hundreds of times; this makes those steps cheap without touching any result.

The input is compared only once the bodies stand exactly where they stood a step before,
at the same velocities (two array comparisons a step otherwise), and byte for byte (so
that -0.0 and 0.0, which a planner may tell apart, are different inputs)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from apfcc2d.planners.contract import PlannerOutput

_SCALARS = (bool, int, float, str, type(None))


def _key(x: Any, out: list) -> list:
    """A planner input (or a part of it) as a flat list that equals another's exactly when
    the two are equal bit for bit: each array its shape, dtype and bytes (copies, which
    later changes to the array cannot reach), each scalar its type and value, a dataclass
    its type and attributes in order; anything of another kind is never taken for equal.
    One list comparison a still step, not a call per attribute."""
    t = type(x)
    if t is np.ndarray:
        out += (x.shape, x.dtype, x.tobytes())
    elif t in _SCALARS:
        out += (t, x)
    elif dataclasses.is_dataclass(x) and not isinstance(x, type):
        out.append(t)
        for k, v in x.__dict__.items():  # the arrays here, the rest (few) through _key
            tv = type(v)
            if tv is np.ndarray:
                out += (k, v.shape, v.dtype, v.tobytes())
            elif tv in _SCALARS:
                out += (k, tv, v)
            else:
                out.append(k)
                _key(v, out)
    else:
        out.append(object())  # equal to nothing but itself
    return out


def _fresh(out: PlannerOutput) -> PlannerOutput:
    """The output with its own arrays (its readers may keep or change them)."""
    new = object.__new__(type(out))
    new.__dict__.update({k: v.copy() if isinstance(v, np.ndarray) else v
                         for k, v in out.__dict__.items()})
    return new


class PlanMemo:
    """Per planner group, the last input and output while the world stands still."""

    def __init__(self) -> None:
        self._last: dict[int, tuple[list, PlannerOutput]] = {}
        self._state: tuple[np.ndarray, np.ndarray] | None = None
        self.still = False

    def sensed(self, pos: np.ndarray, vel: np.ndarray) -> None:
        """A step's body state: whether every body stands as it did a step before."""
        last, self._state = self._state, (pos, vel)
        # bytes, not np.array_equal (microseconds a step): the input is compared by its
        # bytes anyway, so -0.0 against 0.0 only costs a planner call
        self.still = (last is not None and last[0].shape == pos.shape
                      and last[0].tobytes() == pos.tobytes()
                      and last[1].tobytes() == vel.tobytes())
        if not self.still:
            self._last.clear()

    def call(self, key: int, fn: Callable[..., PlannerOutput], inp: Any, params: Any
             ) -> PlannerOutput:
        """``fn(inp, params)``, or the last output again for the same input of a still
        world (``fn`` pure)."""
        if not self.still:
            return fn(inp, params)
        last, now = self._last.get(key), _key(inp, [])
        if last is not None and last[0] == now:
            return _fresh(last[1])
        out = fn(inp, params)
        self._last[key] = (now, _fresh(out))
        return out
