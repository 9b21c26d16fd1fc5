"""The APF terms' pair passes (``apfcc.seen_pairs``, ``escape.union.closing_pairs`` and
``apfcc.pair_repulsion``) as numba
kernels, bit for bit: in a crowd of a thousand, numpy's dozen passes over the pairs, each
a gather or a temporary, cost more than the arithmetic. Every value repeats numpy's
operations in the same order, without fast-math, and the sums over each agent's pairs are
``np.bincount``'s, in pair order (tests/test_apf_kernel.py compares them). ``apfcc`` runs
them where ``fastpath`` says numba pays (site ``"apf"``); numba is optional.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def seen(pi: np.ndarray, pj: np.ndarray, q: np.ndarray, body_q: np.ndarray,
         radius: np.ndarray, body_r: np.ndarray, self_body: np.ndarray, rng: float,
         coincident: float):
    """``seen_pairs``: the pairs within the sensing range, as (i, j, d, u, fallback, D)."""
    P = len(pi)
    keep = np.empty(P, np.int64)
    dd = np.empty((P, 2))
    DD = np.empty(P)
    c = 0
    for k in range(P):
        i, j = pi[k], pj[k]
        a = body_q[j, 0] - q[i, 0]
        b = body_q[j, 1] - q[i, 1]
        D = np.hypot(a, b)
        if D - radius[i] - body_r[j] < rng:
            keep[c] = k
            dd[c, 0], dd[c, 1], DD[c] = a, b, D
            c += 1
    oi, oj = np.empty(c, pi.dtype), np.empty(c, pj.dtype)
    d, D = dd[:c].copy(), DD[:c].copy()
    u, fb = np.empty((c, 2)), np.zeros((c, 2))
    for k in range(c):
        i, j = pi[keep[k]], pj[keep[k]]
        oi[k], oj[k] = i, j
        fb[k, 0] = 1.0 if self_body[i] < j else -1.0
        if D[k] > coincident:
            u[k, 0], u[k, 1] = -d[k, 0] / D[k], -d[k, 1] / D[k]
        else:
            u[k, 0], u[k, 1] = fb[k, 0], fb[k, 1]
    return oi, oj, d, u, fb, D


@nb.njit(cache=True)
def _closing(v: np.ndarray, body_v: np.ndarray, plans: np.ndarray, i: int, j: int,
             d0: float, d1: float, D: float) -> float:
    """``escape.union.closing_pairs`` for one pair: einsum's sum starts at 0.0 (so its
    -0.0 is +0.0), np.maximum keeps its first argument when >= or NaN."""
    w0, w1 = v[i, 0] - body_v[j, 0], v[i, 1] - body_v[j, 1]
    num = (0.0 + w0 * d0) + w1 * d1
    if not plans[j]:
        return 1.0 if num > 0 else 0.0
    den = np.hypot(w0, w1) * D
    a = num if (num >= 0.0 or np.isnan(num)) else 0.0
    b = den if (den >= 1e-300 or np.isnan(den)) else 1e-300
    return a / b


@nb.njit(cache=True)
def repulsion(n: int, i: np.ndarray, j: np.ndarray, d: np.ndarray, D: np.ndarray,
              u: np.ndarray, radius: np.ndarray, body_r: np.ndarray, surface: bool,
              eta: float, d_rep: float, eps: float, closing: bool, v: np.ndarray,
              body_v: np.ndarray, plans: np.ndarray) -> np.ndarray:
    """``pair_repulsion``: eq. (4) per pair (weighted by ``closing_pairs``' weight if
    ``closing``), summed into each agent in pair order."""
    out = np.zeros((n, 2))
    inv_d_rep = 1.0 / d_rep
    for k in range(len(i)):
        a, b = i[k], j[k]
        rho = D[k] - radius[a] - body_r[b] if surface else D[k]
        r = np.maximum(rho, eps)  # numpy's NaN rule, as repulsion_magnitude
        mag = eta * (1.0 / r - inv_d_rep) / (r * r) if rho < d_rep else 0.0
        if closing:
            mag = mag * _closing(v, body_v, plans, a, b, d[k, 0], d[k, 1], D[k])
        out[a, 0] += u[k, 0] * mag
        out[a, 1] += u[k, 1] * mag
    return out
