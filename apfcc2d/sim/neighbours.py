"""Neighbour search: which bodies each agent can see. The path follows the work, and all
give the same pairs, order and distances bit for bit: a dense distance matrix in numpy
for small worlds (up to ``DENSE_CELLS`` agent-body cells, beyond ``CHEAPEST_CELLS`` only
until the grid pays), k-d trees rebuilt every step for larger ones, and with numba, once it
pays (``fastpath.pays``), a uniform grid (``neighbour_grid``) from ``GRID_BODIES`` bodies."""

from __future__ import annotations

from functools import cache

import numpy as np

from apfcc2d import fastpath
from apfcc2d import npfast as npf

# agents x bodies up to which the dense matrix is the cheapest; up to DENSE_CELLS (256 x
# 256: 0.35 against the trees' 0.2 ms) it spares scipy's import (0.34 s) until the numba
# grid pays
CHEAPEST_CELLS = 20_000
DENSE_CELLS = 65_536
GRID_BODIES = 128  # bodies from which the numba grid beats the k-d trees


@cache
def _grid():
    """``neighbour_grid.grid_pairs`` where ``fastpath`` allows it (the same pairs)."""
    return fastpath.kernel("apfcc2d.sim.neighbour_grid", "grid_pairs")


def dense_pairs(agent_pos: np.ndarray, body_pos: np.ndarray, reach: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``neighbour_pairs`` from the full agents x bodies matrix: distances are
    sqrt(dx^2 + dy^2), the cut-off dx^2 + dy^2 <= reach^2, as cKDTree's."""
    dx = agent_pos[:, None, 0] - body_pos[None, :, 0]
    dy = agent_pos[:, None, 1] - body_pos[None, :, 1]
    q = dx * dx + dy * dy
    keep = q <= reach * reach
    n, m = min(agent_pos.shape[0], body_pos.shape[0]), body_pos.shape[0]
    keep.reshape(-1)[: n * (m + 1) : m + 1] = False  # an agent's own body: (k, k), k < n
    i, j = np.nonzero(keep)  # row-major: sorted by (i, j)
    return i.astype(np.intp, copy=False), j.astype(np.intp, copy=False), np.sqrt(q[i, j])


def neighbour_pairs(
    agent_pos: np.ndarray, body_pos: np.ndarray, reach: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (agent i, body j, centre distance) with distance <= reach, i != j.

    Agents are bodies 0..n-1, so an agent's own body is dropped. Pairs come sorted by
    (i, j): sums over pairs then add up in the same order on every run.
    """
    n, m = agent_pos.shape[0], body_pos.shape[0]
    if n == 0 or m < 2:
        e = np.zeros(0, np.intp)
        return e, e, np.zeros(0)
    finite = (npf.count_nonzero(np.isfinite(agent_pos)) == agent_pos.size
              and npf.count_nonzero(np.isfinite(body_pos)) == body_pos.size)
    if finite and n * m <= CHEAPEST_CELLS:
        return dense_pairs(agent_pos, body_pos, reach)
    big = finite and m >= GRID_BODIES
    if big and fastpath.pays(m, GRID_BODIES, "grid") and (grid := _grid()) is not None:
        return grid(agent_pos, body_pos, reach)
    near = dense_pairs if finite and n * m <= DENSE_CELLS else _kd_pairs
    if big and fastpath.numba_allowed():  # numpy's time counts toward the grid paying
        return fastpath.timed(near, agent_pos, body_pos, reach, site="grid")
    return near(agent_pos, body_pos, reach)


def _kd_pairs(agent_pos: np.ndarray, body_pos: np.ndarray, reach: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``neighbour_pairs`` from two k-d trees."""
    from scipy.spatial import cKDTree  # scipy loads when first needed (start-up)

    sdm = cKDTree(agent_pos).sparse_distance_matrix(
        cKDTree(body_pos), reach, output_type="ndarray"
    )
    i = sdm["i"].astype(np.intp)
    j = sdm["j"].astype(np.intp)
    keep = i != j
    order = np.argsort(i[keep] * body_pos.shape[0] + j[keep], kind="stable")
    return i[keep][order], j[keep][order], sdm["v"][keep][order]


def nearest_pairs(
    agent_pos: np.ndarray, body_pos: np.ndarray, reach: float, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Like neighbour_pairs, but at most the k nearest bodies of each agent (as ORCA's
    max_neighbors): in a dense crowd the far ones push almost nothing and cost the most.
    Pairs come sorted by agent, then by distance."""
    from scipy.spatial import cKDTree  # scipy loads when first needed (start-up)

    n, m = agent_pos.shape[0], body_pos.shape[0]
    if n == 0 or m < 2:
        e = np.zeros(0, np.intp)
        return e, e, np.zeros(0)
    kk = min(k + 1, m)  # +1: the agent's own body is its nearest
    dist, j = cKDTree(body_pos).query(agent_pos, k=kk, distance_upper_bound=reach)
    dist, j = dist.reshape(n, kk), j.reshape(n, kk)
    i = np.repeat(np.arange(n), kk).reshape(n, kk)
    keep = np.isfinite(dist) & (j != i)
    # at most k others per agent (the own body may sit anywhere among coincident ones)
    keep &= np.cumsum(keep, axis=1) <= k
    return i[keep].astype(np.intp), j[keep].astype(np.intp), dist[keep]


def nearest_per_agent(i: np.ndarray, dist: np.ndarray, k: int) -> np.ndarray:
    """Mask of the pairs that are among each agent's k nearest (for a planner group whose
    own max_neighbors is below the one the shared search used)."""
    order = np.lexsort((dist, i))
    si = i[order]
    first = np.searchsorted(si, si, side="left")
    keep = np.zeros(len(i), bool)
    keep[order] = (np.arange(len(i)) - first) < k
    return keep


def periodic_pairs(
    agent_pos: np.ndarray, body_pos: np.ndarray, reach: float, torus, k: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``neighbour_pairs`` (``nearest_pairs`` with ``k``) on a torus: each body is also
    searched at its image across the nearer seam (``Torus.ghost_sign``; with both axes
    periodic, three images), and each (agent, body) pair keeps its nearest image, as
    navground's ``World::get_neighbors`` queries its lattice. Returns (i, j, distance,
    shift): the body is seen at ``body_pos[j] + shift``. Sorted by (i, j)."""
    m = body_pos.shape[0]
    shifts = torus.shifts()
    sign = torus.ghost_sign(body_pos)
    images = npf.concatenate([body_pos] + [body_pos + s * sign for s in shifts])
    i, row, dist = neighbour_pairs(agent_pos, images, reach)
    j = row % m
    keep = i != j
    i, j, row, dist = i[keep], j[keep], row[keep], dist[keep]
    order = np.lexsort((dist, j, i))  # per (i, j) the nearest image first
    i, j, row, dist = i[order], j[order], row[order], dist[order]
    first = np.ones(len(i), bool)
    first[1:] = (i[1:] != i[:-1]) | (j[1:] != j[:-1])
    i, j, row, dist = i[first], j[first], row[first], dist[first]
    shift = images[row] - body_pos[j]
    if k is not None:
        near = nearest_per_agent(i, dist, k)
        i, j, dist, shift = i[near], j[near], dist[near], shift[near]
    return i, j, dist, shift
