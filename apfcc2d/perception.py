"""Robots that see like robots: what each agent perceives, between the engine's state and
the planners (pure numpy; no pymunk).

Per agent (its ``sensing`` block over the world's, see ``world.robot``), per pair (agent i,
body j) that the neighbour search found:

- latency: the picture is the state of ``latency / dt`` steps ago, from a ring buffer of
  past states (pose of the agent and of the bodies at capture time; before enough history
  exists, the state at t = 0);
- range: the surface gap at capture time is at most ``range``;
- fov: the bearing of j's centre is within fov / 2 of i's heading (steered agents: their
  heading; holonomic agents: their direction of motion, ``kinematics.HeadingTrack``);
- occlusion: j is hidden when one nearer disc k (centre nearer than j's) covers j's whole
  angular interval, |bearing_j - bearing_k| + asin(r_j / D_j) <= asin(r_k / D_k), tested
  over all pairs of pairs of each agent at once (several discs that together cover j, each
  only in part, do not hide it); walls do not occlude;
- position noise: Gaussian, sigma ``position_noise``, drawn per pair from the run's
  generator, ``numpy.random.default_rng([seed, 14])``;
- velocity: the true one (of capture time), or ``estimated`` by an alpha-beta filter per
  (agent, body) track from the noisy positions: alpha = 0.5, beta = alpha^2 / (2 - alpha)
  (Benedict-Bordner), a track starts at the first sighting with zero velocity and takes
  the two-point difference at the second; a track unseen for TRACK_MEMORY seconds is
  dropped.

Each agent sees body j at its own noisy position, so the result is per pair. The planners
get it as a *virtual body table*: the m true rows (an agent knows its own state exactly)
followed by one row per seen pair, and ``pair_j`` pointing at those rows, so planners that
read bodies only through pairs (APF, APF-CC) run unchanged. (Their tie-break of exactly
coincident centres, by body order, then always pushes the same way.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import wrap

ALPHA = 0.5
BETA = ALPHA**2 / (2 - ALPHA)
TRACK_MEMORY = 1.0  # s
NOISE_STREAM = 14


@dataclass
class Perceived:
    """What the agents perceive this step, per pair of the neighbour search."""

    seen: np.ndarray  # (p,) bool: the pair is perceived
    q: np.ndarray  # (s, 2) perceived positions of the seen pairs' bodies
    v: np.ndarray  # (s, 2) perceived velocities


class Perception:
    """One run's sensors: per-agent settings, the ring buffer of past states, the tracks."""

    def __init__(self, cfg: list[dict | None], dt: float, seed: int, body_r: np.ndarray,
                 ring_size: int | None = None) -> None:
        n = len(cfg)
        exact = {"range": None, "fov": 360.0, "occlusion": False, "position_noise": 0.0,
                 "velocity": "true", "latency": 0.0}
        c = [exact if b is None else b for b in cfg]
        self.n, self.dt, self.body_r = n, dt, body_r
        self.range = np.array([np.inf if b["range"] is None else b["range"] for b in c], float)
        self.half_fov = np.radians([b["fov"] for b in c]) / 2
        self.full_fov = np.array([b["fov"] >= 360.0 for b in c])
        self.occlusion = np.array([bool(b["occlusion"]) for b in c])
        self.sigma = np.array([b["position_noise"] for b in c], float)
        self.estimated = np.array([b["velocity"] == "estimated" for b in c])
        self.lag = np.array([round(b["latency"] / dt) for b in c], np.intp)
        self.size = int(self.lag.max()) + 1 if ring_size is None else ring_size
        self.rng = np.random.default_rng([seed, NOISE_STREAM])
        self.k = 0
        self._ring: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.keys = np.zeros(0, np.int64)
        self.tx = np.zeros((0, 2))
        self.tv = np.zeros((0, 2))
        self.tlast = np.zeros(0, np.int64)
        self.tcount = np.zeros(0, np.int64)

    def uncertainty(self, agent: np.ndarray, v: np.ndarray) -> np.ndarray:
        """How much a perceived body is grown for the planner of ``agent`` (per seen pair):
        two standard deviations of position noise, plus how far the body moves during the
        latency. A planner then keeps clear of where the body may be, not only of where it
        was seen. Zero under exact perception."""
        lag = self.lag[agent] * self.dt * np.hypot(v[:, 0], v[:, 1])
        return 2.0 * self.sigma[agent] + lag

    @classmethod
    def of(cls, world, body_r: np.ndarray) -> Perception | None:
        """The world's perception, or None when no agent senses (exact, as before)."""
        from .world.robot import effective_sensing

        cfg = [effective_sensing(world.sensing, a.sensing) for a in world.agents]
        if all(b is None for b in cfg):
            return None
        return cls(cfg, world.dt, world.seed, body_r)

    def _remember(self, pos: np.ndarray, vel: np.ndarray, heading: np.ndarray) -> None:
        if self._ring is None:
            self._ring = (np.repeat(pos[None], self.size, 0), np.repeat(vel[None], self.size, 0),
                          np.repeat(heading[None], self.size, 0))
        rp, rv, rh = self._ring
        s = self.k % self.size
        rp[s], rv[s], rh[s] = pos, vel, heading

    def perceive(self, pos: np.ndarray, vel: np.ndarray, heading: np.ndarray, pi: np.ndarray,
                 pj: np.ndarray) -> Perceived:
        """This step's perception of the pairs (pi, pj), from the true state of every body
        (pos, vel (m, 2), heading (m,)); call once per step, in order."""
        self._remember(pos, vel, heading)
        rp, rv, rh = self._ring
        slot = (np.maximum(self.k - self.lag, 0) % self.size)[pi]
        me, it = rp[slot, pi], rp[slot, pj]
        d = it - me
        D = np.hypot(d[:, 0], d[:, 1])
        r_i, r_j = self.body_r[pi], self.body_r[pj]
        seen = D - r_i - r_j <= self.range[pi]
        bearing = np.arctan2(d[:, 1], d[:, 0])
        off = np.abs(wrap(bearing - rh[slot, pi]))
        seen &= self.full_fov[pi] | (off <= self.half_fov[pi])
        if self.occlusion.any():
            seen &= ~self._occluded(pi, bearing, D, r_j, self.occlusion[pi] & (D > 0))
        si, sj = pi[seen], pj[seen]
        z = it[seen]
        if (self.sigma[si] > 0).any():
            z = z + self.sigma[si][:, None] * self.rng.standard_normal(z.shape)
        v = rv[slot[seen], sj]
        if self.estimated.any():
            est = self._track(si, sj, z, pos.shape[0])
            v = np.where(self.estimated[si][:, None], est, v)
        self.k += 1
        return Perceived(seen, z, v)

    @staticmethod
    def _occluded(pi: np.ndarray, bearing: np.ndarray, D: np.ndarray, r: np.ndarray,
                  active: np.ndarray) -> np.ndarray:
        """Per pair: a nearer disc of the same agent covers its whole angular interval."""
        p = len(pi)
        out = np.zeros(p, bool)
        if p == 0:
            return out
        order = np.argsort(pi, kind="stable")
        gi = pi[order]
        start = np.searchsorted(gi, gi, side="left")
        count = np.searchsorted(gi, gi, side="right") - start
        a = np.repeat(np.arange(p), count)  # every (pair, partner) of one agent
        b = start[a] + (np.arange(len(a)) - np.repeat(np.cumsum(count) - count, count))
        a, b = order[a], order[b]
        half = np.arcsin(np.clip(r / np.maximum(D, 1e-300), 0.0, 1.0))
        cover = ((a != b) & (D[b] < D[a]) & active[a]
                 & (np.abs(wrap(bearing[a] - bearing[b])) + half[a] <= half[b]))
        np.logical_or.at(out, a[cover], True)
        return out

    def _track(self, si: np.ndarray, sj: np.ndarray, z: np.ndarray, m: int) -> np.ndarray:
        """Alpha-beta velocity estimates of the seen pairs (one track per agent and body)."""
        key = si.astype(np.int64) * m + sj
        order = np.argsort(key, kind="stable")
        key_s, z_s = key[order], z[order]
        if len(self.keys):
            at = np.minimum(np.searchsorted(self.keys, key_s), len(self.keys) - 1)
            found = self.keys[at] == key_s
            tx, tv, tc, tl = self.tx[at], self.tv[at], self.tcount[at], self.tlast[at]
        else:
            at = np.zeros(len(key_s), np.intp)
            found = np.zeros(len(key_s), bool)
            tx, tv, tc, tl = z_s, np.zeros_like(z_s), np.zeros(len(key_s), np.int64), at
        x = np.where(found[:, None], tx, z_s)
        v = np.where(found[:, None], tv, 0.0)
        cnt = np.where(found, tc, 0)
        gap = np.where(found, (self.k - tl) * self.dt, self.dt)[:, None]
        pred = x + v * gap
        resid = z_s - pred
        x_new = np.where((cnt >= 2)[:, None], pred + ALPHA * resid, z_s)
        v_new = np.where((cnt >= 2)[:, None], v + (BETA / gap) * resid,
                         np.where((cnt == 1)[:, None], (z_s - x) / gap, 0.0))
        keep = np.ones(len(self.keys), bool)
        keep[at[found]] = False  # replaced by the updated ones
        keep &= (self.k - self.tlast) * self.dt <= TRACK_MEMORY
        keys = np.concatenate([self.keys[keep], key_s])
        srt = np.argsort(keys, kind="stable")
        self.keys = keys[srt]
        self.tx = np.concatenate([self.tx[keep], x_new])[srt]
        self.tv = np.concatenate([self.tv[keep], v_new])[srt]
        self.tlast = np.concatenate([self.tlast[keep], np.full(len(key_s), self.k)])[srt]
        self.tcount = np.concatenate([self.tcount[keep], cnt + 1])[srt]
        out = np.empty_like(v_new)
        out[order] = v_new
        return out
