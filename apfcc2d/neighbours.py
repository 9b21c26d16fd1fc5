"""Neighbour search: which bodies each agent can see, from k-d trees rebuilt every step."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def neighbour_pairs(
    agent_pos: np.ndarray, body_pos: np.ndarray, reach: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (agent i, body j, centre distance) with distance <= reach, i != j.

    Agents are bodies 0..n-1, so an agent's own body is dropped. Pairs come sorted by
    (i, j): sums over pairs then add up in the same order on every run.
    """
    if agent_pos.shape[0] == 0 or body_pos.shape[0] < 2:
        e = np.zeros(0, np.intp)
        return e, e, np.zeros(0)
    sdm = cKDTree(agent_pos).sparse_distance_matrix(
        cKDTree(body_pos), reach, output_type="ndarray"
    )
    i = sdm["i"].astype(np.intp)
    j = sdm["j"].astype(np.intp)
    keep = i != j
    order = np.argsort(i[keep] * body_pos.shape[0] + j[keep], kind="stable")
    return i[keep][order], j[keep][order], sdm["v"][keep][order]
