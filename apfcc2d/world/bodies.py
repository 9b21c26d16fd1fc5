"""The per-body table: every body of a world as arrays, built once per run and handed to
the engine, the obstacle motion, the planners' input and the renderer.

Bodies are ordered agents first (0..n-1), then obstacles (n..m-1), everywhere.

>>> from apfcc2d.world import build
>>> w = build({"name": "t", "agents": [{"id": "a", "start": [0, 0], "goal": [1, 0]}],
...            "obstacles": [{"id": "o", "position": [3, 0], "radius": 1.0}]})
>>> b = Bodies.of(w)
>>> b.n, b.m, b.radius.tolist(), b.kinds
(1, 2, [0.5, 1.0], ('agent', 'obstacle'))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apfcc2d.world import World


@dataclass(frozen=True)
class Bodies:
    ids: tuple[str, ...]  # (m,)
    kinds: tuple[str, ...]  # (m,) "agent" or "obstacle"
    radius: np.ndarray  # (m,)
    start: np.ndarray  # (m, 2): agents' starts, obstacles' initial positions
    goal: np.ndarray  # (n, 2)
    mass: np.ndarray  # (n,)
    max_speed: np.ndarray  # (n,)
    max_force: np.ndarray  # (n,)
    goal_tolerance: np.ndarray  # (n,)
    moves: np.ndarray  # (m - n,) bool: obstacles that are not static
    shapes: tuple[str, ...] = ()  # (m,) "circle", "polygon" or "polyline"

    @property
    def n(self) -> int:
        """Agents."""
        return len(self.goal)

    @property
    def m(self) -> int:
        """All bodies."""
        return len(self.ids)

    @classmethod
    def of(cls, world: World) -> Bodies:
        ag, ob = world.agents, world.obstacles

        def col(name: str) -> np.ndarray:
            return np.array([getattr(a, name) for a in ag], float)

        return cls(
            ids=tuple(a.id for a in ag) + tuple(o.id for o in ob),
            kinds=("agent",) * len(ag) + ("obstacle",) * len(ob),
            radius=np.array([a.radius for a in ag] + [o.radius for o in ob], float),
            start=np.array([a.start for a in ag] + [o.position for o in ob],
                           float).reshape(-1, 2),
            goal=np.array([a.goal for a in ag], float).reshape(-1, 2),
            mass=col("mass"), max_speed=col("max_speed"), max_force=col("max_force"),
            goal_tolerance=col("goal_tolerance"),
            moves=np.array([o.moves for o in ob], bool),
            shapes=("circle",) * len(ag) + tuple(o.shape for o in ob),
        )

    @property
    def is_shape(self) -> np.ndarray:
        """(m,) bool: polygons and polylines (their ``radius`` is their thickness)."""
        return np.array(self.shapes) != "circle"
