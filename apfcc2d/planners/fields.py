"""The potential-field force laws (paper eq. 3-5), vectorised.

Attraction uses the corrected far branch: the paper's eq. (5) drops the minus sign, which
would push the robot away from its goal. Here F_att = -k (q - q_g) within d_att and
-d_att k (q - q_g)/|q - q_g| beyond it, continuous at d_att.
"""

from __future__ import annotations

import numpy as np

from apfcc2d import npfast as npf


def attraction(q: np.ndarray, goal: np.ndarray, k: float, d_att: float) -> np.ndarray:
    e = q - goal
    dist = np.hypot(e[:, 0], e[:, 1])
    far = dist > d_att
    if not npf.count_nonzero(far):  # every scale 1.0: x * 1.0 is x, bit for bit
        return -k * e
    scale = npf.where(far, d_att / npf.where(far, dist, 1.0), 1.0)
    return -k * e * scale[:, None]


def repulsion_magnitude(rho: np.ndarray, eta: float, d_rep: float, eps: float) -> np.ndarray:
    """eta (1/rho - 1/d_rep) / rho^2 for rho < d_rep, else 0; rho floored at eps (nothing
    within d_rep, the usual step: the zeros np.where gives, without the arithmetic)."""
    near = rho < d_rep
    if not npf.count_nonzero(near):
        return np.zeros(np.shape(rho))
    r = np.maximum(rho, eps)
    return npf.where(near, eta * (1.0 / r - 1.0 / d_rep) / (r * r), 0.0)


def pair_distance(D: np.ndarray, r_agent: np.ndarray, r_body: np.ndarray, mode: str) -> np.ndarray:
    """rho of eq. (4): from the obstacle centre ('center', the paper's literal reading) or
    from the gap between the two surfaces ('surface')."""
    if mode == "center":
        return D
    if mode == "surface":
        return D - r_agent - r_body
    raise ValueError(f"repulsion must be 'center' or 'surface', not {mode!r}")


def sum_by_agent(n: int, i: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Sum pair vectors into their agents (the vectorised sum of eq. 7)."""
    out = np.empty((n, 2))
    out[:, 0] = np.bincount(i, weights=vec[:, 0], minlength=n)
    out[:, 1] = np.bincount(i, weights=vec[:, 1], minlength=n)
    return out
