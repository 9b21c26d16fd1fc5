"""What a robot remembers of the bodies it has seen: one track per (agent, body), each a
constant-velocity Kalman filter (pure numpy, vectorised over tracks).

The model is the discrete white-noise-acceleration one of tracking texts (Bar-Shalom, Li
and Kirubarajan, *Estimation with Applications to Tracking and Navigation*, ch. 6): state
(position, velocity) per axis, the velocity changing by an unknown acceleration of spread
``ACCEL`` m/s^2, positions measured with the agent's Gaussian noise sigma. Both axes share
one covariance (the noise is isotropic), so a track stores (P_xx, P_xv, P_vv).

Why a Kalman filter rather than fixed alpha-beta gains: the gains follow the noise, dt and
the track's age (a new track trusts its few sightings little, an old one a lot), and the
covariance says how far off the estimate may be, which the planners get as growth
(``Perception.uncertainty``). With sigma = 0 the update is the two-point difference, exact
for a body at constant velocity.

    >>> import numpy as np
    >>> t = Tracks(dt=0.1)
    >>> for k in range(3):
    ...     _ = t.update(np.array([7]), np.array([[0.5 * k, 0.0]]), np.zeros(1), k)
    >>> t.v.round(6).tolist()
    [[5.0, 0.0]]
"""

from __future__ import annotations

import numpy as np

ACCEL = 1.0  # m/s^2: how fast a tracked body may change its velocity (pedestrian-like)
MANEUVER_NIS = 9.21  # chi^2(2) at 99%: a sighting further off than this is a manoeuvre
PRIOR_SPEED = 2.0  # m/s: the spread of a new track's velocity (its mean is 0)


class Tracks:
    """Kalman tracks keyed by int64 (agent * m + body), kept sorted by key; sightings come
    at whole steps of ``dt``."""

    def __init__(self, dt: float, walls: Bounce | None = None) -> None:
        self.dt = dt
        self.walls = walls  # the bounds bodies bounce off (None: none)
        self.keys = np.zeros(0, np.int64)
        self.x = np.zeros((0, 2))
        self.v = np.zeros((0, 2))
        self.P = np.zeros((0, 3))  # P_xx, P_xv, P_vv
        self.last = np.zeros(0, np.int64)  # step of the last sighting

    def find(self, key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each key's index among the tracks, and whether it has one."""
        if not len(self.keys):
            return np.zeros(len(key), np.intp), np.zeros(len(key), bool)
        at = np.minimum(np.searchsorted(self.keys, key), len(self.keys) - 1)
        return at, self.keys[at] == key

    def predicted(self, at: np.ndarray, gap: np.ndarray) -> tuple[np.ndarray, ...]:
        """Tracks ``at`` carried ``gap`` seconds on: (x, v, P)."""
        g = gap[:, None]
        x, v = self.x[at] + self.v[at] * g, self.v[at].copy()
        if self.walls is not None and len(at):
            x, v = self.walls.fold(x, v, self.keys[at])
        return x, v, predict_cov(self.P[at], gap, self.dt)

    def update(self, key: np.ndarray, z: np.ndarray, sigma: np.ndarray, k: int,
               memory_steps: int | None = None, v_true: np.ndarray | None = None,
               told: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fold the sightings z (one per distinct key) taken at step k into their tracks
        (new keys start one); drop tracks unseen for more than ``memory_steps``. Rows
        ``told`` (bool) are told their velocity ``v_true`` instead of estimating it: the
        track keeps z and v_true. Returns the updated (x, v, P) in the order of ``key``."""
        order = np.argsort(key, kind="stable")
        ks, zs, r = key[order], z[order], np.square(sigma[order])
        at, found = self.find(ks)
        gap = (k - _last(self, at)) * self.dt
        x, v, P = _prior(self, at, found, zs, r, gap)
        x, v, P = _correct(x, v, _maneuver(x, P, zs, r, found), zs, r, gap, found)
        if told is not None:
            t = told[order][:, None]
            x, v = np.where(t, zs, x), np.where(t, v_true[order], v)
            P = np.where(t, np.stack([r, 0 * r, 0 * r], axis=1), P)
        keep = np.ones(len(self.keys), bool)
        keep[at[found]] = False  # replaced by the updated ones
        if memory_steps is not None:
            keep &= k - self.last <= memory_steps
        srt = np.argsort(np.concatenate([self.keys[keep], ks]), kind="stable")
        self.keys = np.concatenate([self.keys[keep], ks])[srt]
        self.x = np.concatenate([self.x[keep], x])[srt]
        self.v = np.concatenate([self.v[keep], v])[srt]
        self.P = np.concatenate([self.P[keep], P])[srt]
        self.last = np.concatenate([self.last[keep], np.full(len(ks), k)])[srt]
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        return x[inv], v[inv], P[inv]


class Bounce:
    """The bounds as a tracker knows them: a body cannot go on through a wall. A track
    carried on (to a sighting, over a gap unseen, over the latency) past where its disc
    meets a bound is reflected there, its velocity across the wall reversed, as a body
    that bounces does; the constant-velocity prediction would put it beyond the wall,
    moving on away from the agents in front of it, and the filter took several sightings
    to turn (the obstacles bouncing in ``corner_goals`` came back onto robots parked at
    the walls while still perceived as moving away). The reflection keeps the covariance
    (x -> 2 b - x, v -> -v flips both signs). Periodic axes have no walls (inf)."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, body_r: np.ndarray) -> None:
        self.lo, self.hi, self.body_r = lo, hi, body_r

    def fold(self, x: np.ndarray, v: np.ndarray, key: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        """(x, v) reflected off the bounds where x lies beyond them moving on into them
        (once per axis; key: the tracks' keys, agent * m + body, for the body's radius)."""
        r = self.body_r[key % len(self.body_r)][:, None]
        lo, hi = self.lo + r, self.hi - r
        low, high = (x < lo) & (v < 0), (x > hi) & (v > 0)
        out = low | high
        if not np.count_nonzero(out):
            return x, v
        x = np.where(low, 2 * lo - x, np.where(high, 2 * hi - x, x))
        return x, np.where(out, -v, v)


def predict_cov(P: np.ndarray, gap: np.ndarray, dt: float) -> np.ndarray:
    """The covariance ``gap`` seconds (k = gap / dt steps) on: the state moved by F^k, plus
    the acceleration noise of each of the k steps carried to the end (the sum of F^i Q F^i'
    in closed form), so a body predicted over a gap it was not seen in grows as it would
    have step by step, not as if one acceleration had lasted the whole gap."""
    q = ACCEL**2
    k = np.round(gap / dt)
    pxx, pxv, pvv = P[:, 0], P[:, 1], P[:, 2]
    q11 = q * dt**4 * (k / 4 + k * (k - 1) / 2 + (k - 1) * k * (2 * k - 1) / 6)
    return np.stack([pxx + 2 * gap * pxv + gap**2 * pvv + q11,
                     pxv + gap * pvv + q * dt**3 * k**2 / 2, pvv + q * dt**2 * k], axis=1)


def _last(t: Tracks, at: np.ndarray) -> np.ndarray:
    return t.last[at] if len(t.last) else np.zeros(len(at), np.int64)


def _prior(t: Tracks, at, found, z, r, gap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Found tracks predicted to the sighting; new ones: at z, velocity 0 +- PRIOR_SPEED."""
    new_P = np.stack([r, np.zeros_like(r), np.full_like(r, PRIOR_SPEED**2)], axis=1)
    if not len(t.keys):
        return z.copy(), np.zeros_like(z), new_P
    x, v, P = t.predicted(at, np.where(found, gap, 0.0))
    f = found[:, None]
    return np.where(f, x, z), np.where(f, v, 0.0), np.where(f, P, new_P)


def _maneuver(x: np.ndarray, P: np.ndarray, z: np.ndarray, r: np.ndarray, found: np.ndarray
              ) -> np.ndarray:
    """The prior covariance, inflated where the sighting is too far off it to be noise:
    when the normalised innovation |z - x|^2 / S (chi^2 with 2 degrees of freedom for a
    steady body) exceeds MANEUVER_NIS, the body has changed its velocity faster than ACCEL
    allows, and the prior is scaled by NIS / 2 (its expected value), so the gains rise
    and the track follows the manoeuvre within a few sightings instead of lagging it
    (covariance matching; Bar-Shalom et al., ch. 11)."""
    e = z - x
    nis = np.einsum("ij,ij->i", e, e) / np.maximum(P[:, 0] + r, 1e-300)
    scale = np.where(found & (r > 0) & (nis > MANEUVER_NIS), nis / 2.0, 1.0)
    return P * scale[:, None]


def _correct(x, v, P, z, r, gap, found) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Kalman update of found tracks (with sigma = 0: z, and the two-point velocity)."""
    s = P[:, 0] + r
    exact = r <= 0
    k1 = np.where(exact, 1.0, P[:, 0] / np.where(exact, 1.0, s))
    k2 = np.where(exact, 1.0 / np.maximum(gap, 1e-12), P[:, 1] / np.where(exact, 1.0, s))
    k2 = np.where(found, k2, 0.0)
    k1 = np.where(found, k1, 0.0)  # a new track is its sighting already
    e = z - x
    P_new = np.stack([(1 - k1) * P[:, 0], (1 - k1) * P[:, 1], P[:, 2] - k2 * P[:, 1]], axis=1)
    P_new = np.where((exact & found)[:, None], [0.0, 0.0, 0.0], P_new)
    return x + k1[:, None] * e, v + k2[:, None] * e, P_new
