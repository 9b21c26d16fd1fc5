"""A 2D lidar on every agent: ``beams`` rays over ``fov`` centred on the heading, cast
against every other disc and the world's walls by a vectorised numpy ray-circle test
(the discs within range come from a k-d tree; measured against pymunk's segment queries by
``tools/bench_lidar.py``). A ray that hits nothing reads ``range``. Gaussian ``noise`` is
added to each reading (from ``numpy.random.default_rng([seed, 15])``) and the result is
clipped to [0, range].
"""

from __future__ import annotations

import numpy as np

from .neighbours import neighbour_pairs

NOISE_STREAM = 15


class Lidar:
    def __init__(self, cfg: dict, body_r: np.ndarray, n: int, bounds, seed: int) -> None:
        self.beams, self.range, self.noise = int(cfg["beams"]), float(cfg["range"]), \
            float(cfg["noise"])
        fov = np.radians(float(cfg["fov"]))
        if cfg["fov"] >= 360.0:
            self.offsets = -np.pi + fov * np.arange(self.beams) / self.beams
        elif self.beams == 1:
            self.offsets = np.zeros(1)
        else:
            self.offsets = np.linspace(-fov / 2, fov / 2, self.beams)
        self.body_r, self.n = body_r, n
        self.bounds = None if bounds is None else np.asarray(bounds, float)
        self.rng = np.random.default_rng([seed, NOISE_STREAM])

    def angles(self, heading: np.ndarray) -> np.ndarray:
        """(n, beams) world angle of every ray."""
        return heading[:, None] + self.offsets[None, :]

    def scan(self, pos: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """(n, beams) ranges from each agent's centre (its own disc excluded)."""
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
