"""A 2D lidar on every agent: ``beams`` rays over ``fov`` centred on the heading, cast
against every other disc, the world's bounds and its walls and shapes (capsules: a segment
grown by a radius) by vectorised numpy ray tests (the discs and capsules within range come
from k-d trees; measured against pymunk's segment queries by ``tools/bench_lidar.py``). A
ray that hits nothing reads ``range``. Gaussian ``noise`` is
added to each reading (from ``numpy.random.default_rng([seed, 15])``) and the result is
clipped to [0, range].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from apfcc2d.planners.capsules import closest_points
from apfcc2d.sim.neighbours import neighbour_pairs
from apfcc2d.world.robot import lidar_offsets

NOISE_STREAM = 15


class Walls(NamedTuple):
    """Capsules near the agents this step: (agent, capsule) pairs ``ci``, ``cc`` and every
    capsule's ends and radius; ``is_shape`` marks the body rows the capsules stand for."""

    ci: np.ndarray
    cc: np.ndarray
    a: np.ndarray
    b: np.ndarray
    r: np.ndarray
    is_shape: np.ndarray


def ray_capsule(o: np.ndarray, u: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray
                ) -> np.ndarray:
    """Row by row: the distance along the unit ray o + t u (t >= 0) to the capsule of core
    a-b and radius r (inf: no hit; 0 from inside). The capsule is its two end discs and
    its two sides."""
    t = np.minimum(_ray_disc(o, u, a, r), _ray_disc(o, u, b, r))
    ab = b - a
    L = np.hypot(ab[:, 0], ab[:, 1])
    nrm = np.stack([-ab[:, 1], ab[:, 0]], axis=1) / np.maximum(L, 1e-300)[:, None]
    for side in (1.0, -1.0):
        off = side * r[:, None] * nrm
        t = np.minimum(t, _ray_segment(o, u, a + off, b + off))

    return np.where(closest_points(o, a, b)[2] < r, 0.0, t)  # inside: 0, as for discs


def _ray_disc(o, u, c, r) -> np.ndarray:
    d = c - o
    b = np.einsum("ij,ij->i", d, u)
    cc = np.einsum("ij,ij->i", d, d) - r * r
    disc = b * b - cc
    t = np.where(cc < 0, 0.0, b - np.sqrt(np.maximum(disc, 0.0)))
    return np.where((disc >= 0) & ((cc < 0) | (t >= 0)), t, np.inf)


def _ray_segment(o, u, p, q) -> np.ndarray:
    s = q - p
    den = u[:, 0] * s[:, 1] - u[:, 1] * s[:, 0]
    w = p - o
    ok = np.abs(den) > 1e-12
    den = np.where(ok, den, 1.0)
    t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / den
    f = (w[:, 0] * u[:, 1] - w[:, 1] * u[:, 0]) / den
    return np.where(ok & (t >= 0) & (f >= 0) & (f <= 1), t, np.inf)


def _capsule_ranges(pos: np.ndarray, ux: np.ndarray, uy: np.ndarray, w: Walls) -> np.ndarray:
    """(n, beams) nearest capsule along every ray of the agents' (agent, capsule) pairs."""
    n, B = ux.shape
    out = np.full(n * B, np.inf)
    if len(w.ci):
        rows = np.repeat(w.ci, B)
        beam = np.tile(np.arange(B), len(w.ci))
        cap = np.repeat(w.cc, B)
        u = np.stack([ux[rows, beam], uy[rows, beam]], axis=1)
        t = ray_capsule(pos[rows], u, w.a[cap], w.b[cap], w.r[cap])
        np.minimum.at(out, rows * B + beam, t)
    return out.reshape(n, B)


class Lidar:
    def __init__(self, cfg: dict, body_r: np.ndarray, n: int, bounds, seed: int) -> None:
        self.beams, self.range, self.noise = int(cfg["beams"]), float(cfg["range"]), \
            float(cfg["noise"])
        self.offsets = lidar_offsets(cfg)
        self.body_r, self.n = body_r, n
        self.bounds = None if bounds is None else np.asarray(bounds, float)
        self.rng = np.random.default_rng([seed, NOISE_STREAM])

    def angles(self, heading: np.ndarray) -> np.ndarray:
        """(n, beams) world angle of every ray."""
        return heading[:, None] + self.offsets[None, :]

    def scan(self, pos: np.ndarray, heading: np.ndarray, walls: Walls | None = None
             ) -> np.ndarray:
        """(n, beams) ranges from each agent's centre (its own disc excluded); ``walls``:
        the capsules near each agent, whose bodies are then not cast as discs."""
        n, B, R = self.n, self.beams, self.range
        ang = self.angles(heading[:n])
        ux, uy = np.cos(ang), np.sin(ang)
        out = np.full((n, B), R)
        if self.bounds is not None:
            (x0, y0), (x1, y1) = self.bounds
            ox, oy = pos[:n, 0:1], pos[:n, 1:2]
            with np.errstate(divide="ignore", invalid="ignore"):
                tx = np.where(ux > 0, (x1 - ox) / ux, np.where(ux < 0, (x0 - ox) / ux, np.inf))
                ty = np.where(uy > 0, (y1 - oy) / uy, np.where(uy < 0, (y0 - oy) / uy, np.inf))
            out = np.minimum(out, np.maximum(np.minimum(tx, ty), 0.0))
        pi, pj, _ = neighbour_pairs(pos[:n], pos, R + float(self.body_r.max()))
        if walls is not None:
            keep = ~walls.is_shape[pj]
            pi, pj = pi[keep], pj[keep]
            out = np.minimum(out, _capsule_ranges(pos[:n], ux, uy, walls))
        if len(pi):
            d = pos[pj] - pos[pi]  # (p, 2)
            r = self.body_r[pj]
            b = d[:, 0:1] * ux[pi] + d[:, 1:2] * uy[pi]  # (p, B) along-ray distance
            c = (d[:, 0] ** 2 + d[:, 1] ** 2 - r**2)[:, None]
            disc = b * b - c
            root = np.sqrt(np.maximum(disc, 0.0))
            t = np.where(c < 0, 0.0, b - root)  # inside a disc: it reads 0
            hit = (disc >= 0) & ((c < 0) | (t >= 0))
            t = np.where(hit, t, np.inf)
            flat = np.full(n * B, np.inf)
            np.minimum.at(flat, (pi[:, None] * B + np.arange(B)[None, :]).ravel(), t.ravel())
            out = np.minimum(out, flat.reshape(n, B))
        if self.noise > 0:
            out = out + self.noise * self.rng.standard_normal(out.shape)
        return np.clip(out, 0.0, R)
