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


def _same(a: Any, b: Any) -> bool:
    """Whether two planner inputs (or their parts) are equal bit for bit (dataclasses by
    their attributes; anything of another kind is never taken for equal)."""
    if type(a) is not type(b):
        return False
    if type(a) is np.ndarray:
        return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if a is None or isinstance(a, (bool, int, float, str)):
        return a == b
    if not dataclasses.is_dataclass(a):
        return False
    da, db = a.__dict__, b.__dict__
    if da.keys() != db.keys():
        return False
    for k, v in da.items():  # the arrays here, the rest (few) through _same
        w = db[k]
        if type(v) is np.ndarray and type(w) is np.ndarray:
            if v.shape != w.shape or v.dtype != w.dtype or v.tobytes() != w.tobytes():
                return False
        elif not _same(v, w):
            return False
    return True


def _kept(a: Any) -> Any:
    """A copy of an input that later changes to the arrays it shares cannot reach."""
    if isinstance(a, np.ndarray):
        return a.copy()
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return dataclasses.replace(a, **{f.name: _kept(getattr(a, f.name))
                                         for f in dataclasses.fields(a) if f.init})
    return a


def _fresh(out: PlannerOutput) -> PlannerOutput:
    """The output with its own arrays (its readers may keep or change them)."""
    new = object.__new__(type(out))
    new.__dict__.update({k: v.copy() if isinstance(v, np.ndarray) else v
                         for k, v in out.__dict__.items()})
    return new


class PlanMemo:
    """Per planner group, the last input and output while the world stands still."""

    def __init__(self) -> None:
        self._last: dict[int, tuple[Any, PlannerOutput]] = {}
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
        last = self._last.get(key)
        if last is not None and _same(last[0], inp):
            return _fresh(last[1])
        out = fn(inp, params)
        self._last[key] = (_kept(inp), _fresh(out))
        return out
