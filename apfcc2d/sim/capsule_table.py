"""The per-shape table: every polygon and polyline of a world as capsules (segments with a
radius), built once per run, placed in world coordinates each step, and searched for the
(agent, capsule) pairs within reach.

A polygon is its edges with radius 0 (its rounding, if given), a polyline its pieces with
radius = half its thickness. Capsule endpoints are stored relative to the owner body's
position at angle 0; the body's angle turns them. Each polygon vertex belongs to exactly
one capsule (as its ``a``), so a corner is never counted twice (``own_b`` is set only on a
polyline's last piece).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

from apfcc2d import npfast as npf
from apfcc2d.planners.capsules import TINY, closest_points
from apfcc2d.world import World
from apfcc2d.world.bodies import Bodies

#: agents x capsules up to which every pair is measured (cheaper than two k-d trees; the
#: trees' samples miss no pair within reach, so both give the same pairs)
DENSE_PAIRS = 4096


@dataclass(frozen=True)
class Shapes:
    body: np.ndarray  # (c,) owner body row of each capsule
    la: np.ndarray  # (c, 2) endpoint a relative to the body, at angle 0
    lb: np.ndarray  # (c, 2)
    radius: np.ndarray  # (c,)
    own_b: np.ndarray  # (c,) bool: b is not also the a of another capsule of the shape
    prev: np.ndarray  # (c,) the capsule whose b is this one's a (-1: none, a polyline start)
    static: np.ndarray  # (c,) bool: the owner never moves
    is_shape: np.ndarray  # (m,) bool: body rows that are polygons or polylines
    angle0: np.ndarray  # (m,) initial angle of every body
    omega: np.ndarray  # (m,) angular velocity of every body
    outlines: tuple  # per body row: () or (shape, local points (k, 2), radius)

    @property
    def c(self) -> int:
        return len(self.body)

    @classmethod
    def of(cls, world: World, bodies: Bodies | None = None) -> Shapes | None:
        """The world's capsules, or None for a world of circles only."""
        n = len(world.agents)
        m = n + len(world.obstacles)
        if all(o.shape == "circle" for o in world.obstacles):
            return None
        body, la, lb, rad, own_b, prev = [], [], [], [], [], []
        is_shape = np.zeros(m, bool)
        angle0, omega = np.zeros(m), np.zeros(m)
        outlines: list = [()] * m
        for k, o in enumerate(world.obstacles):  # set-up only
            row = n + k
            angle0[row], omega[row] = o.angle, o.angular_velocity
            if o.shape == "circle":
                continue
            is_shape[row] = True
            pts = _dedupe(np.asarray(o.outline, float))
            r = float(o.radius or 0.0)
            outlines[row] = (o.shape, pts, r)
            first = len(body)
            if o.shape == "polygon":
                if len(pts) > 1 and np.all(pts[0] == pts[-1]):
                    pts = pts[:-1]  # a closed ring written out
                a, b = pts, np.roll(pts, -1, axis=0)
                own = np.zeros(len(pts), bool)
                pv = first + np.roll(np.arange(len(pts)), 1)
            else:
                a, b = pts[:-1], pts[1:]
                own = np.zeros(len(a), bool)
                own[-1] = True
                pv = first + np.arange(len(a)) - 1
                pv[0] = -1
                if len(a) > 2 and np.all(pts[0] == pts[-1]):  # closed: a ring of pieces
                    pv[0], own[-1] = first + len(a) - 1, False
                if len(pts) == 1:  # every point equal: refused at load, kept safe here
                    a, b, own, pv = pts, pts, np.ones(1, bool), np.array([-1])
            prev.append(pv)
            body += [row] * len(a)
            la.append(a)
            lb.append(b)
            rad += [r] * len(a)
            own_b.append(own)
        moving = np.zeros(m, bool)
        moving[n:] = [o.moves for o in world.obstacles]
        body_a = np.array(body, np.intp)
        return cls(body_a, np.concatenate(la), np.concatenate(lb), np.array(rad, float),
                   np.concatenate(own_b), np.concatenate(prev).astype(np.intp),
                   ~moving[body_a], is_shape, angle0, omega, tuple(outlines))

    def place(self, pos: np.ndarray, vel: np.ndarray, angle: np.ndarray):
        """Capsules in world coordinates: (a, b, va, vb), each (c, 2), for body positions,
        velocities and angles (m rows). A point's velocity is v + omega x r."""
        j = self.body
        c, s = np.cos(angle[j]), np.sin(angle[j])
        out = []
        for L in (self.la, self.lb):
            r = np.stack([c * L[:, 0] - s * L[:, 1], s * L[:, 0] + c * L[:, 1]], axis=1)
            out.append((pos[j] + r, vel[j] + self.omega[j][:, None] * np.stack(
                [-r[:, 1], r[:, 0]], axis=1)))
        (a, va), (b, vb) = out
        return a, b, va, vb


def _dedupe(pts: np.ndarray) -> np.ndarray:
    """Consecutive equal points dropped (a zero-length piece has no direction)."""
    keep = np.ones(len(pts), bool)
    keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
    return pts[keep]


class CapsuleSearch:
    """(agent, capsule) pairs with a surface gap below ``reach`` (from the agent's centre,
    minus the capsule's radius), long walls included: each capsule is sampled every
    ``spacing`` along its length, a k-d tree finds the samples within reach + spacing/2 of
    an agent (so no point of the segment within reach is missed), and the exact
    closest-point distance filters the candidates. The static capsules' tree is built
    once; the moving ones' every step."""

    def __init__(self, shapes: Shapes, reach: float, spacing: float | None = None) -> None:
        self.shapes = shapes
        self.reach = float(reach)
        self.spacing = float(spacing if spacing is not None else max(reach / 2, 1e-3))
        length = np.hypot(*(shapes.lb - shapes.la).T)
        count = np.maximum(1, np.ceil(length / self.spacing).astype(np.intp))  # pieces
        self.cap = np.repeat(np.arange(shapes.c), count + 1)
        first = np.repeat(np.cumsum(count + 1) - (count + 1), count + 1)
        self.frac = (np.arange(len(self.cap)) - first) / np.repeat(count, count + 1)
        self.static_rows = shapes.static[self.cap]
        self._static_tree: cKDTree | None = None
        self.max_r = float(shapes.radius.max())
        #: agents -> every pair's rows and segments, with the capsules' key (``_dense_within``)
        self._dense: dict[int, tuple] = {}

    def _samples(self, a: np.ndarray, b: np.ndarray, rows: np.ndarray) -> np.ndarray:
        cap, f = self.cap[rows], self.frac[rows][:, None]
        return a[cap] + f * (b[cap] - a[cap])

    def pairs(self, q: np.ndarray, a: np.ndarray, b: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """(agent, capsule) candidates, sorted by (agent, capsule), unique."""
        return self.pairs_dist(q, a, b)[:2]

    def pairs_dist(self, q: np.ndarray, a: np.ndarray, b: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``pairs`` and each pair's distance from the agent's centre to the capsule's
        segment (``closest_points``'), which the caller need not measure again."""
        i, c, near = self.pairs_near(q, a, b)
        return i, c, near[2]

    def pairs_near(self, q: np.ndarray, a: np.ndarray, b: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        """``pairs`` and each pair's ``closest_points`` (point, parameter, distance), which
        the caller need not measure again (``Capsules.near``)."""
        c = self.shapes.c
        if len(q) * c <= DENSE_PAIRS:  # every pair measured: the trees' answer, row by row
            return self._dense_within(q, a, b)
        from scipy.spatial import cKDTree  # scipy loads when first needed (start-up)

        ask = self.reach + self.max_r + 0.5 * self.spacing
        found = []
        srows = np.flatnonzero(self.static_rows)
        drows = np.flatnonzero(~self.static_rows)
        if len(srows):
            if self._static_tree is None:
                self._static_tree = cKDTree(self._samples(a, b, srows))
            found.append(_tree_pairs(q, self._static_tree, ask, self.cap[srows]))
        if len(drows):
            tree = cKDTree(self._samples(a, b, drows))
            found.append(_tree_pairs(q, tree, ask, self.cap[drows]))
        i = np.concatenate([f[0] for f in found])
        c = np.concatenate([f[1] for f in found])
        key = np.unique(i * self.shapes.c + c)
        return self._within(q, a, b, key // self.shapes.c, key % self.shapes.c)

    def _dense_within(self, q: np.ndarray, a: np.ndarray, b: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        """``_within`` of every (agent, capsule) pair. The pairs' segments, their
        directions and squared lengths are kept while the capsules stand where they stood
        bit for bit (walls: the whole run), so a step measures only the agents' side
        (``closest_points``' operations, in its order)."""
        key = (len(q), a.tobytes(), b.tobytes())
        seg = self._dense.get(len(q))
        if seg is None or seg[0] != key:
            c = self.shapes.c
            i, k = np.repeat(np.arange(len(q)), c), np.tile(np.arange(c), len(q))
            sa, sb = a[k], b[k]
            ab = sb - sa
            L2 = np.einsum("ij,ij->i", ab, ab)
            seg = self._dense[len(q)] = (key, i, k, sa, ab, np.maximum(L2, TINY), L2 > 0,
                                         self.shapes.radius[k])
        _, i, k, sa, ab, L2, long, rad = seg
        p = q[i]
        t = np.clip(np.einsum("ij,ij->i", p - sa, ab) / L2, 0.0, 1.0)
        t = npf.where(long, t, 0.0)
        pt = sa + t[:, None] * ab
        e = p - pt
        dist = np.hypot(e[:, 0], e[:, 1])
        keep = dist - rad < self.reach
        return i[keep], k[keep], (pt[keep], t[keep], dist[keep])

    def _within(self, q: np.ndarray, a: np.ndarray, b: np.ndarray, i: np.ndarray,
                c: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        """The candidate pairs (i, c) whose surface gap is below ``reach``, with their
        closest points, parameters and centre-to-segment distances."""
        pt, t, dist = closest_points(q[i], a[c], b[c])
        keep = dist - self.shapes.radius[c] < self.reach
        return (i[keep].astype(np.intp), c[keep].astype(np.intp),
                (pt[keep], t[keep], dist[keep]))


def _tree_pairs(q: np.ndarray, tree: cKDTree, r: float, cap: np.ndarray):
    from scipy.spatial import cKDTree  # scipy loads when first needed (start-up)

    sdm = cKDTree(q).sparse_distance_matrix(tree, r, output_type="ndarray")
    return sdm["i"].astype(np.intp), cap[sdm["j"]]
