"""``neighbours.neighbour_pairs`` on a uniform grid in numba: the same pairs, in the same
order, with the same distances, bit for bit (tests/test_neighbours.py checks it).

Bodies are binned into square cells of side at least ``reach`` (a counting sort); an
agent's pairs lie in the 3 x 3 cells around its own. Distances are sqrt(dx^2 + dy^2) and
the cut-off dx^2 + dy^2 <= reach^2, as cKDTree's. One pass fills an output sized by
the bodies of each agent's 3 x 3 cells (a bound, counted from the bins), then cut to the
pairs found. Measured on the states of a 1000-agent Circle run, about half the time of
building two k-d trees and sorting their sparse matrix (0.24 against 0.44 ms in free
flow, 0.89 against 1.71 ms in the central jam).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _cell(x: float, y: float, lo: np.ndarray, size: float, nx: int, ny: int) -> tuple[int, int]:
    return min(int((x - lo[0]) / size), nx - 1), min(int((y - lo[1]) / size), ny - 1)


@nb.njit(cache=True)
def _bin(body: np.ndarray, lo: np.ndarray, size: float, nx: int, ny: int
         ) -> tuple[np.ndarray, np.ndarray]:
    """Counting sort of the bodies by cell: cell c holds members[start[c]:start[c + 1]],
    in body order."""
    cell = np.empty(len(body), np.int64)
    start = np.zeros(nx * ny + 1, np.int64)
    for k in range(len(body)):
        cx, cy = _cell(body[k, 0], body[k, 1], lo, size, nx, ny)
        cell[k] = cx * ny + cy
        start[cell[k] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(len(body), np.int64)
    for k in range(len(body)):
        members[fill[cell[k]]] = k
        fill[cell[k]] += 1
    return start, members


@nb.njit(cache=True)
def _scan(a, body, start, members, lo, size, nx, ny, reach, i, out_j, out_d, at):
    """Agent i's bodies within reach (not its own), written from ``at`` sorted by body
    index; returns the new end."""
    r2 = reach * reach
    cx, cy = _cell(a[i, 0], a[i, 1], lo, size, nx, ny)
    first = at
    for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
        for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
            c = gx * ny + gy
            for s in range(start[c], start[c + 1]):
                j = members[s]
                dx, dy = a[i, 0] - body[j, 0], a[i, 1] - body[j, 1]
                q = dx * dx + dy * dy
                if j == i or q > r2:
                    continue
                k = at  # insertion by body index: a few dozen per agent
                while k > first and out_j[k - 1] > j:
                    out_j[k], out_d[k] = out_j[k - 1], out_d[k - 1]
                    k -= 1
                out_j[k], out_d[k] = j, np.sqrt(q)
                at += 1
    return at


@nb.njit(cache=True)
def _pairs(a: np.ndarray, body: np.ndarray, reach: float):
    lo, hi = np.empty(2), np.empty(2)
    for d in range(2):
        lo[d] = min(body[:, d].min(), a[:, d].min())
        hi[d] = max(body[:, d].max(), a[:, d].max())
    # cells no smaller than reach (the 3 x 3 around an agent then hold its pairs), and no
    # more than about 16 per body (a sparse, wide world)
    size = max(reach, np.sqrt((hi[0] - lo[0]) * (hi[1] - lo[1]) / (16.0 * len(body))))
    nx = int((hi[0] - lo[0]) / size) + 1
    ny = int((hi[1] - lo[1]) / size) + 1
    start, members = _bin(body, lo, size, nx, ny)
    cap = 0  # at most the members of each agent's 3 x 3 cells: one scan fills exactly
    for i in range(len(a)):
        cap += _around(a, i, start, lo, size, nx, ny)
    out_j, out_d = np.empty(cap, np.int64), np.empty(cap)
    count = np.zeros(len(a) + 1, np.int64)
    for i in range(len(a)):
        count[i + 1] = _scan(a, body, start, members, lo, size, nx, ny, reach, i, out_j,
                             out_d, count[i])
    out_i = np.empty(count[-1], np.int64)
    for i in range(len(a)):
        out_i[count[i]:count[i + 1]] = i
    return out_i, out_j[: count[-1]].copy(), out_d[: count[-1]].copy()


@nb.njit(cache=True)
def _around(a, i, start, lo, size, nx, ny) -> int:
    """How many bodies the 3 x 3 cells around agent i hold (its own included)."""
    cx, cy = _cell(a[i, 0], a[i, 1], lo, size, nx, ny)
    m = 0
    for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
        m += start[gx * ny + min(cy + 2, ny)] - start[gx * ny + max(cy - 1, 0)]
    return m


def grid_pairs(agent_pos: np.ndarray, body_pos: np.ndarray, reach: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(agent i, body j, centre distance) with distance <= reach, i != j, sorted by (i, j).

    The distances come back viewed with numpy's own float64 dtype: an array made by a
    kernel loaded from numba's cache carries an unpickled copy of it, for which
    ``np.minimum.at`` (the simulation's clearance per agent, on these distances) takes a
    path 15 times slower (0.09 s CPU of a Circle-250 run); the same bytes."""
    i, j, d = _pairs(np.ascontiguousarray(agent_pos, float),
                     np.ascontiguousarray(body_pos, float), float(reach))
    return i.astype(np.intp), j.astype(np.intp), d.view(np.float64)
