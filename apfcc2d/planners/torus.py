"""Periodic worlds (a torus in x, y or both): the minimum-image arithmetic every layer
shares, as navground's lattice does it (``World::get_lattice_grid``, neighbours translated
by a lattice shift). A ``Torus`` holds ``lo`` and ``period`` per axis, 0 where an axis is
not periodic; planners never see it: the simulation hands them positions unwrapped
around each agent.

>>> t = Torus.of({"x": (0.0, 10.0)})
>>> t.image(np.array([[9.0, 1.0]])).tolist(), t.wrap(np.array([[10.5, 3.0]])).tolist()
([[-1.0, 1.0]], [[0.5, 3.0]])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Torus:
    lo: np.ndarray  # (2,) where each periodic interval starts
    period: np.ndarray  # (2,) its length; 0: the axis is not periodic

    @classmethod
    def of(cls, periodic: dict[str, tuple[float, float]] | None) -> Torus | None:
        """The torus of a world's ``periodic`` block (None: no seam)."""
        if not periodic:
            return None
        lo, period = np.zeros(2), np.zeros(2)
        for axis, (a, b) in periodic.items():
            d = "xy".index(axis)
            lo[d], period[d] = a, b - a
        return cls(lo, period)

    @property
    def axes(self) -> np.ndarray:
        """(2,) bool: the periodic axes."""
        return self.period > 0

    def image(self, d: np.ndarray) -> np.ndarray:
        """Differences (..., 2) to their shortest image (each periodic component within
        half a period)."""
        p = np.where(self.axes, self.period, 1.0)
        return np.where(self.axes, d - p * np.round(d / p), d)

    def wrap(self, q: np.ndarray) -> np.ndarray:
        """Positions (..., 2) into [lo, lo + period) on the periodic axes."""
        p = np.where(self.axes, self.period, 1.0)
        return np.where(self.axes, self.lo + np.mod(q - self.lo, p), q)

    def shifts(self) -> np.ndarray:
        """(g, 2) the lattice shifts of the images next to the world's own (1 or 3)."""
        grid = [np.array([sx, sy]) * self.period for sx in (0, 1) for sy in (0, 1)
                if (sx or sy) and (self.axes[0] or not sx) and (self.axes[1] or not sy)]
        return np.array(grid, float)

    def ghost_sign(self, q: np.ndarray) -> np.ndarray:
        """(m, 2) per axis, the way to shift a body for the one image of it that can meet
        bodies across the seam: +1 in the lower half of the interval, -1 in the upper half,
        0 on an open axis."""
        mid = self.lo + 0.5 * self.period
        return np.where(self.axes, np.where(q < mid, 1.0, -1.0), 0.0)
