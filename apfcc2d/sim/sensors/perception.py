"""Robots that see like robots: what each agent perceives, between the engine's state and
the planners (pure numpy; no pymunk).

Per agent (its ``sensing`` block over the world's, see ``world.robot``), per pair (agent i,
body j) that the neighbour search found:

- latency: the picture is the state of ``latency / dt`` steps ago, from a ring buffer of
  past states (pose of the agent and of the bodies at capture time; before enough history
  exists, the state at t = 0);
- range: the surface gap at capture time is at most ``range``;
- fov: the bearing of j's centre is within fov / 2 of where i's sensor points (steered
  agents: their heading; holonomic agents: their direction of motion,
  ``kinematics.HeadingTrack``; a holonomic agent that stands sweeps its view round at
  ``scan_rate``: its heading says nothing then, and a robot parked facing a corner would
  otherwise be blind to the room; one that moves glances back at a walker it remembers
  but no longer sees, ``_glance``);
- occlusion: j is hidden when one nearer disc k (centre nearer than j's) covers j's whole
  angular interval, |bearing_j - bearing_k| + asin(r_j / D_j) <= asin(r_k / D_k), tested
  over all pairs of pairs of each agent at once (several discs that together cover j, each
  only in part, do not hide it); and when the line between the centres passes through a
  wall or shape (a capsule near the agent, ``walled``);
- position noise: Gaussian, sigma ``position_noise``, drawn per pair from the run's
  generator, ``numpy.random.default_rng([seed, 14])``;
- tracks: every (agent, body) sighting updates a constant-velocity Kalman track
  (``tracks``); ``estimated`` agents perceive its filtered position and velocity, the
  others the sighting and the true velocity (of capture time);
- memory: a body out of sight (behind the agent, hidden, beyond range) whose track is at
  most TRACK_MEMORY old is still perceived, coasted on at its last velocity, its spread
  growing as the filter predicts: a robot that turns away from a body still avoids it. A
  walking body that does not plan (a person, an obstacle: faster than SEE_SPEED and than
  two sigma of its velocity) is kept BODY_MEMORY: it keeps its course, and a person
  following a robot whose field of view leaves its back blind ran into it when the robot
  braked or turned once the track was gone (CrowdNav's 10 humans under ``--sensing
  noisy``: 10 of 100 cases touched, 6 with it). Another agent changes course as it avoids
  (kept longer, its stale track cost ``circle_32`` clean runs) and a standing body may
  turn any way, so theirs is TRACK_MEMORY;
- latency compensation: the picture is carried forward by the latency along each body's
  perceived velocity, as a robot's tracker does before it plans.

The planners see each perceived body grown by ``uncertainty`` (2 sigma of its track's
position, plus its travel during the latency). Under a limited field of view an agent that
a moving body cannot see (it is behind the body, outside the agent's own fov about the
body's direction of motion) does not count on that body to share the avoidance
(``seen_by_them``): the overtaker keeps clear.

Each agent sees body j at its own noisy position, so the result is per pair. The planners
get it as a *virtual body table*: the m true rows (an agent knows its own state exactly)
followed by one row per seen pair, and ``pair_j`` pointing at those rows, so planners that
read bodies only through pairs (APF, APF-CC) run unchanged. (Their tie-break of exactly
coincident centres, by body order, then always pushes the same way.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apfcc2d.planners.capsules import segment_distance
from apfcc2d.planners.torus import Torus
from apfcc2d.sim.kinematics import wrap
from apfcc2d.sim.sensors.lidar import Walls
from apfcc2d.sim.sensors.tracks import Bounce, Tracks
from apfcc2d.world.robot import effective_sensing

TRACK_MEMORY = 2.0  # s: how long a track out of sight is kept
BODY_MEMORY = 4.0  # s: the same for a walking body that does not plan
NOISE_STREAM = 14
GLANCE_RANGE = 3.0  # m: remembered walkers farther than this are not looked back at
GLANCE_EDGE = np.radians(10.0)  # how far inside the view's edge a glance brings a walker
SCAN_SPEED = 0.05  # m/s: a holonomic agent slower than this stands, and scans
SEE_SPEED = 0.2  # m/s: a body slower than this may be looking any way


@dataclass
class Perceived:
    """What the agents perceive this step, per pair of the neighbour search."""

    seen: np.ndarray  # (p,) bool: the pair is perceived (seen now, or remembered)
    q: np.ndarray  # (s, 2) perceived positions of the perceived pairs' bodies
    v: np.ndarray  # (s, 2) perceived velocities
    spread: np.ndarray  # (s,) 1-sigma uncertainty of each position (m)
    age: np.ndarray  # (s,) seconds since the body was last seen (0: seen now)
    #: (s,) 1-sigma uncertainty of each velocity (m/s; 0 for a velocity told, not estimated)
    vspread: np.ndarray | None = None


class Perception:
    """One run's sensors: per-agent settings, the ring buffer of past states, the tracks."""

    def __init__(self, cfg: list[dict | None], dt: float, seed: int, body_r: np.ndarray,
                 ring_size: int | None = None, steered: np.ndarray | None = None,
                 bounds: np.ndarray | None = None) -> None:
        n = len(cfg)
        exact = {"range": None, "fov": 360.0, "occlusion": False, "position_noise": 0.0,
                 "velocity": "true", "latency": 0.0, "scan_rate": 0.0}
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
        #: (2, 2) the walls, min and max rows (inf: none); tracks bounce off them
        self.walls = None if bounds is None else Bounce(bounds[0], bounds[1], body_r)
        self.tracks = Tracks(dt, self.walls)
        self.scan = np.zeros(n)
        #: rad: how far a moving holonomic agent may turn its view off its course to look
        #: back at a remembered walker (``_glance``): half its blind sector, at most a
        #: quarter turn, so that ahead stays in view
        self.glance_max = np.minimum(np.pi - self.half_fov, np.pi / 2)
        self.scan_rate = np.array([b.get("scan_rate", 0.0) for b in c], float)
        self.view = np.zeros(n)  # where each agent's sensor points this step
        self.steered = np.zeros(n, bool) if steered is None else steered
        self.memory = int(round(TRACK_MEMORY / dt))
        self.body_memory = int(round(BODY_MEMORY / dt))
        self.torus = None  # periodic worlds: ``planners.torus.Torus``, positions unrolled

    def _look(self, heading: np.ndarray, vel: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Where each sensor points (``view``): the heading, but a holonomic agent that
        stands (its heading then says nothing) sweeps its view round at ``scan_rate``, and
        one that moves glances back at a remembered walker now in its blind sector
        (``_glance``)."""
        n = self.n
        still = ~self.steered & (np.hypot(vel[:n, 0], vel[:n, 1]) <= SCAN_SPEED)
        self.scan = np.where(still, self.scan + self.scan_rate * self.dt, 0.0)
        out = heading.copy()
        out[:n] = wrap(out[:n] + self.scan + np.where(still, 0.0, self._glance(heading, pos)))
        self.view = out[:n].copy()
        return out

    def _glance(self, heading: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """(n,) how far each holonomic agent turns its view toward the nearest walker
        within GLANCE_RANGE that it remembers but no longer sees, once that walker's
        predicted bearing lies in its blind sector: just enough to bring it to the edge of
        the view, at most ``glance_max`` (a holonomic robot's sensor need not face its
        course). A person following a robot whose back is blind otherwise stays unseen
        until its track is dropped, and the robot then brakes in front of it."""
        out = np.zeros(self.n)
        t = self.tracks
        if not len(t.keys) or not (self.scan_rate > 0).any():
            return out
        m = pos.shape[0]
        agent, body = t.keys // m, t.keys % m
        gap = (self.k - t.last) * self.dt
        pick = np.flatnonzero((gap > 0) & (body >= self.n) & _moving(t.v, t.P))
        pick = pick[~self.steered[agent[pick]] & (self.scan_rate[agent[pick]] > 0)]
        if not len(pick):
            return out
        x, _, _ = t.predicted(pick, gap[pick])
        a = agent[pick]
        d = x - pos[a]
        dist = np.hypot(d[:, 0], d[:, 1])
        off = wrap(np.arctan2(d[:, 1], d[:, 0]) - heading[a])
        hidden = (np.abs(off) > self.half_fov[a]) & (dist <= GLANCE_RANGE)
        if not hidden.any():
            return out
        a, off, dist = a[hidden], off[hidden], dist[hidden]
        first = np.lexsort((dist, a))  # per agent, its nearest first
        a, off = a[first], off[first]
        lead = np.r_[True, a[1:] != a[:-1]]
        turn = np.minimum(np.abs(off[lead]) - self.half_fov[a[lead]] + GLANCE_EDGE,
                          self.glance_max[a[lead]])
        out[a[lead]] = np.sign(off[lead]) * turn
        return out

    def uncertainty(self, agent: np.ndarray, v: np.ndarray, spread: np.ndarray | None = None
                    ) -> np.ndarray:
        """How much a perceived body is grown for the planner of ``agent`` (per perceived
        pair): two standard deviations of its position (``spread``, the track's; by default
        the sensor's noise), plus how far the body moves during the latency. A planner then
        keeps clear of where the body may be, not only of where it was seen. Zero under
        exact perception."""
        lag = self.lag[agent] * self.dt * np.hypot(v[:, 0], v[:, 1])
        return 2.0 * (self.sigma[agent] if spread is None else spread) + lag

    def seen_by_them(self, pi: np.ndarray, q_self: np.ndarray, q: np.ndarray,
                     v: np.ndarray) -> np.ndarray:
        """Per perceived pair: may the body (at q, moving at v, as perceived) see agent i
        (at q_self)? Judged with i's own field of view about the body's direction of
        motion; a standing body may look anywhere. An agent behind a moving one cannot
        count on it to share the avoidance (the overtaker keeps clear, as at sea), so the
        planners treat such a partner as one that does not plan."""
        sp = np.hypot(v[:, 0], v[:, 1])
        d = q_self - q
        off = np.abs(wrap(np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(v[:, 1], v[:, 0])))
        return self.full_fov[pi] | (sp <= SEE_SPEED) | (off <= self.half_fov[pi])

    @classmethod
    def of(cls, world, body_r: np.ndarray, steered: np.ndarray | None = None
           ) -> Perception | None:
        """The world's perception, or None when no agent senses (exact, as before);
        ``steered`` (n,) marks the agents with a heading of their own (they do not scan)."""
        cfg = [effective_sensing(world.sensing, a.sensing) for a in world.agents]
        if all(b is None for b in cfg):
            return None
        return cls(cfg, world.dt, world.seed, body_r, steered=steered,
                   bounds=walls_of(world.bounds, Torus.of(world.periodic)))

    def _remember(self, pos: np.ndarray, vel: np.ndarray, heading: np.ndarray) -> None:
        if self._ring is None:
            self._ring = (np.repeat(pos[None], self.size, 0), np.repeat(vel[None], self.size, 0),
                          np.repeat(heading[None], self.size, 0))
        rp, rv, rh = self._ring
        s = self.k % self.size
        rp[s], rv[s], rh[s] = pos, vel, heading

    def perceive(self, pos: np.ndarray, vel: np.ndarray, heading: np.ndarray, pi: np.ndarray,
                 pj: np.ndarray, walls: Walls | None = None) -> Perceived:
        """This step's perception of the pairs (pi, pj), from the true state of every body
        (pos, vel (m, 2), heading (m,)); call once per step, in order."""
        self._remember(pos, vel, self._look(heading, vel, pos))
        rp, rv, rh = self._ring
        slot = (np.maximum(self.k - self.lag, 0) % self.size)[pi]
        me, it = rp[slot, pi], rp[slot, pj]
        if self.torus is not None:  # unrolled positions: each body's image nearest the agent
            it = me + self.torus.image(it - me)
        d = it - me
        D = np.hypot(d[:, 0], d[:, 1])
        r_i, r_j = self.body_r[pi], self.body_r[pj]
        seen = D - r_i - r_j <= self.range[pi]
        bearing = np.arctan2(d[:, 1], d[:, 0])
        off = np.abs(wrap(bearing - rh[slot, pi]))
        seen &= self.full_fov[pi] | (off <= self.half_fov[pi])
        if self.occlusion.any():
            seen &= ~self._occluded(pi, bearing, D, r_j, self.occlusion[pi] & (D > 0))
            if walls is not None:
                seen &= ~walled(pi, me, it, walls, self.occlusion[pi])
        si, sj = pi[seen], pj[seen]
        z = it[seen]
        if (self.sigma[si] > 0).any():
            z = z + self.sigma[si][:, None] * self.rng.standard_normal(z.shape)
        m = pos.shape[0]
        x, v, P = self.tracks.update(si.astype(np.int64) * m + sj, z, self.sigma[si],
                                     self.k, self._memory(m), rv[slot[seen], sj],
                                     ~self.estimated[si])
        known, q, vq, spread, age, vspread = self._coast(pi, pj, seen, x, v, P, m)
        q = q + vq * (self.lag[pi[known]] * self.dt)[:, None]  # latency compensation
        if self.walls is not None and len(q):  # not on through a wall meanwhile
            q, vq = self.walls.fold(q, vq, pi[known].astype(np.int64) * m + pj[known])
        self.k += 1
        # the velocity's spread is what an estimate leaves in doubt: an agent told the
        # velocities has none (a track it coasts keeps the velocity it was told), so
        # ``spread_growth`` and ``partner_side_keep`` see exact velocities there
        vspread = np.where(self.estimated[pi[known]], vspread, 0.0)
        return Perceived(known, q, vq, spread, age, vspread)

    def _memory(self, m: int) -> np.ndarray:
        """Per kept track, the steps it is kept unseen: ``TRACK_MEMORY``'s for an agent,
        ``BODY_MEMORY``'s for a body that does not plan (keys agent * m + body)."""
        t = self.tracks
        return np.where((t.keys % m >= self.n) & _moving(t.v, t.P), self.body_memory,
                        self.memory)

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

    def _coast(self, pi: np.ndarray, pj: np.ndarray, seen: np.ndarray, x: np.ndarray,
               v: np.ndarray, P: np.ndarray, m: int) -> tuple[np.ndarray, ...]:
        """The pairs perceived this step: the seen ones, and those out of sight (behind
        the agent, hidden, out of range) whose track is at most TRACK_MEMORY old, coasting
        on at their last velocity, as a tracker keeps a target it loses for a moment. An
        agent that sidesteps or backs off then still knows who stood there a moment ago.
        Returns (mask over the pairs, positions, velocities, position spreads (1 sigma),
        ages in s, velocity spreads (1 sigma))."""
        at, found = self.tracks.find(pi.astype(np.int64) * m + pj)
        age = np.where(found, (self.k - self.tracks.last[at]) * self.dt if found.any() else 0.0,
                       0.0)
        t = self.tracks
        mover = (pj >= self.n) & found & (_moving(t.v[at], t.P[at]) if len(t.keys) else False)
        coast = ~seen & found & (age <= np.where(mover, BODY_MEMORY, TRACK_MEMORY))
        q, vq = np.zeros((len(pi), 2)), np.zeros((len(pi), 2))
        pxx, pvv = np.zeros(len(pi)), np.zeros(len(pi))
        q[seen], vq[seen], pxx[seen], pvv[seen] = x, v, P[:, 0], P[:, 2]
        if coast.any():
            q[coast], vq[coast], Pc = self.tracks.predicted(at[coast], age[coast])
            pxx[coast], pvv[coast] = Pc[:, 0], Pc[:, 2]
        known = seen | coast
        return (known, q[known], vq[known], np.sqrt(pxx[known]), np.where(seen, 0.0, age)[known],
                np.sqrt(pvv[known]))


def _moving(v: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Per track: whether it walks (faster than ``SEE_SPEED`` and than two standard
    deviations of its velocity, ``P[:, 2]`` its variance): a standing body's noisy
    sightings give it a small velocity that is not one."""
    speed = np.hypot(v[:, 0], v[:, 1])
    return (speed > SEE_SPEED) & (speed * speed > 4.0 * P[:, 2])


def walls_of(bounds, torus: Torus | None) -> np.ndarray | None:
    """(2, 2) the world's bounds as walls (rows min, max), inf on a periodic axis (no wall
    across a seam); None without bounds."""
    if bounds is None:
        return None
    b = np.array(bounds, float)
    if torus is not None:
        b = np.where(torus.axes, np.array([[-np.inf], [np.inf]]), b)
    return b


def walled(pi: np.ndarray, me: np.ndarray, it: np.ndarray, w: Walls, active: np.ndarray
           ) -> np.ndarray:
    """Per pair: the sight line from the agent's centre (me) to the body's (it) passes
    within a wall capsule near the agent (its core nearer than the capsule's radius)."""
    out = np.zeros(len(pi), bool)
    if not len(pi) or not len(w.ci):
        return out
    order = np.argsort(w.ci, kind="stable")
    gi = w.ci[order]
    start = np.searchsorted(gi, pi, side="left")
    count = np.searchsorted(gi, pi, side="right") - start
    count = np.where(active, count, 0)
    p = np.repeat(np.arange(len(pi)), count)  # every (sight line, capsule near its agent)
    c = w.cc[order[start[p] + (np.arange(len(p)) - np.repeat(np.cumsum(count) - count, count))]]
    hit = segment_distance(me[p], it[p], w.a[c], w.b[c]) < w.r[c]
    np.logical_or.at(out, p[hit], True)
    return out
