"""The observation of a driven agent: a flat float64 vector, its layout, and its inverse
(the PlannerInput it was made from, for ``PlannerPolicy``).

Layout (``OWN`` fields, then ``k`` slots of ``SLOT`` fields, nearest body first):

    own:  goal_dx, goal_dy        goal - position
          vx, vy                  own velocity (world frame)
          radius, max_speed, max_force, goal_tolerance
          force_control           1 under force control (the action is a force), else 0
          world_velocities        1 if the slots' velocities are world-frame (layout
                                  "bodies"), 0 if relative (layout "nearest")
          bounded                 1 if the world has walls, else 0 (and the gaps are 0)
          wall_xmin, wall_xmax, wall_ymin, wall_ymax
                                  centre distance to each wall: x - xmin, xmax - x, ...
    slot: present                 1 for a body, 0 for padding (then every field is 0)
          dx, dy                  body position - own position
          dvx, dvy                body velocity - own velocity (layout "bodies": the
                                  body's velocity)
          radius                  the body's radius
          gap                     surface gap: centre distance - both radii
          is_agent, is_obstacle   kind, one-hot

Slots hold the k bodies with the smallest surface gap (ties by body order), sorted by
gap (layout "nearest", the default). Layout "bodies" keeps the same k bodies in body order
with world-frame velocities: the planner's own order of summation and its own numbers, so
``PlannerPolicy`` reproduces a run bit for bit (with "nearest" it agrees to rounding,
~1e-14, because sums over bodies run in another order and v + (v_j - v) != v_j).

Built with numpy for a whole set of agents at once (argpartition on the gaps of an (a, m)
matrix); no Python loop over bodies.
"""

from __future__ import annotations

import numpy as np

from apfcc2d.planners import PlannerInput

OWN = ("goal_dx", "goal_dy", "vx", "vy", "radius", "max_speed", "max_force",
       "goal_tolerance", "force_control", "world_velocities",
       "bounded", "wall_xmin", "wall_xmax", "wall_ymin", "wall_ymax")
SLOT = ("present", "dx", "dy", "dvx", "dvy", "radius", "gap", "is_agent", "is_obstacle")
N_OWN, N_SLOT = len(OWN), len(SLOT)
_O = {name: n for n, name in enumerate(OWN)}
_S = {name: n for n, name in enumerate(SLOT)}
BOUNDED = _O["bounded"]
WALLS = slice(_O["wall_xmin"], _O["wall_ymax"] + 1)


def obs_size(k: int) -> int:
    return N_OWN + N_SLOT * k


def slots_of(obs_len: int) -> int:
    """k from the length of an observation."""
    k, rest = divmod(obs_len - N_OWN, N_SLOT)
    if rest or k < 0:
        raise ValueError(f"an observation of {obs_len} values fits no layout "
                         f"({N_OWN} + {N_SLOT} k)")
    return k


def field_names(k: int) -> list[str]:
    """Names of the observation's entries, e.g. ``slot3.dx``."""
    return list(OWN) + [f"slot{s}.{f}" for s in range(k) for f in SLOT]


def bounds_arrays(k: int) -> tuple[np.ndarray, np.ndarray]:
    """low and high of the observation Box: flags in [0, 1], the rest unbounded."""
    lo = np.full(obs_size(k), -np.inf)
    hi = np.full(obs_size(k), np.inf)
    for name in ("radius", "max_speed", "max_force", "goal_tolerance"):
        lo[_O[name]] = 0.0
    for name in ("force_control", "world_velocities", "bounded"):
        lo[_O[name]], hi[_O[name]] = 0.0, 1.0
    for s in range(k):
        base = N_OWN + N_SLOT * s
        for name in ("present", "is_agent", "is_obstacle"):
            lo[base + _S[name]], hi[base + _S[name]] = 0.0, 1.0
        lo[base + _S["radius"]] = 0.0
    return lo, hi


class ObservationBuilder:
    """Observations of any set of agents of one simulation (bodies agents first)."""

    def __init__(self, sim, k: int = 8, sense_range: float | None = None,
                 layout: str = "nearest") -> None:
        if layout not in ("nearest", "bodies"):
            raise ValueError("layout must be 'nearest' or 'bodies'")
        self.by_body = layout == "bodies"
        b = sim.bodies
        self.k, self.n, self.m = int(k), b.n, b.m
        self.sense_range = sense_range
        self.r = b.radius
        self.goal = b.goal
        force = float(sim.world.control == "force")
        self.own_const = np.stack([b.radius[: b.n], b.max_speed, b.max_force,
                                   b.goal_tolerance, np.full(b.n, force),
                                   np.full(b.n, float(self.by_body))], axis=1)
        self.is_agent = (np.arange(b.m) < b.n).astype(float)
        self.bounds = sim.bounds

    def build(self, idx: np.ndarray, pos: np.ndarray, vel: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """Observations (a, size) of agents ``idx``, and each one's smallest surface gap
        to any other body (inf when alone)."""
        idx = np.asarray(idx, np.intp)
        a, k, m = len(idx), self.k, self.m
        out = np.zeros((a, obs_size(k)))
        q, v = pos[idx], vel[idx]
        out[:, 0:2] = self.goal[idx] - q
        out[:, 2:4] = v
        out[:, 4:10] = self.own_const[idx]
        if self.bounds is not None:
            lo, hi = self.bounds
            out[:, BOUNDED] = 1.0
            out[:, WALLS] = np.stack([q[:, 0] - lo[0], hi[0] - q[:, 0], q[:, 1] - lo[1],
                                      hi[1] - q[:, 1]], axis=1)
        d = pos[None, :, :] - q[:, None, :]  # (a, m, 2)
        gap = np.hypot(d[..., 0], d[..., 1]) - self.r[idx][:, None] - self.r[None, :]
        gap[np.arange(a), idx] = np.inf  # never its own body
        nearest = gap.min(axis=1) if m > 1 else np.full(a, np.inf)
        if self.sense_range is not None:
            gap = np.where(gap <= self.sense_range, gap, np.inf)
        kk = min(k, m - 1)
        if kk <= 0:
            return out, nearest
        if kk < m:
            cand = np.argpartition(gap, kk - 1, axis=1)[:, :kk]
        else:
            cand = np.broadcast_to(np.arange(m), (a, m))
        cg = np.take_along_axis(gap, cand, axis=1)
        if self.by_body:  # the k nearest, in body order
            order = np.argsort(np.where(np.isfinite(cg), cand, m + cand), axis=1)
        else:  # by gap, then by body index
            order = np.lexsort((cand, cg), axis=1)
        j = np.take_along_axis(cand, order, axis=1)  # (a, kk)
        g = np.take_along_axis(cg, order, axis=1)
        present = np.isfinite(g)
        rows = np.arange(a)[:, None]
        slots = np.zeros((a, kk, N_SLOT))
        slots[..., 0] = 1.0
        slots[..., 1:3] = d[rows, j]
        slots[..., 3:5] = vel[j] if self.by_body else vel[j] - v[:, None, :]
        slots[..., 5] = self.r[j]
        slots[..., 6] = g
        slots[..., 7] = self.is_agent[j]
        slots[..., 8] = 1.0 - self.is_agent[j]
        slots[~present] = 0.0
        out[:, N_OWN : N_OWN + N_SLOT * kk] = slots.reshape(a, -1)
        return out, nearest


def planner_input(obs: np.ndarray, dt: float = 0.0):
    """The PlannerInput of the agents these observations (a, size) describe, each in its
    own frame (own position at the origin): agent t is body t, its slots follow.

    APF and APF-CC are translation invariant, so this gives the planner's own command as
    long as the slots hold every body the planner would see (k at least the bodies within
    its sensing range) and bodies never coincide (the tie-break of coincident centres
    uses body order, which the observation drops)."""
    obs = np.atleast_2d(np.asarray(obs, float))
    a = obs.shape[0]
    k = slots_of(obs.shape[1])
    own = obs[:, :N_OWN]
    slots = obs[:, N_OWN:].reshape(a, k, N_SLOT)
    present = slots[..., 0] > 0.5
    ti, si = np.nonzero(present)  # pairs in (agent, slot) order
    p = len(ti)
    v = own[:, 2:4]
    body_q = np.concatenate([np.zeros((a, 2)), slots[ti, si, 1:3]])
    world_v = own[ti, OWN.index("world_velocities")] > 0.5
    sv = slots[ti, si, 3:5]
    body_v = np.concatenate([v, np.where(world_v[:, None], sv, sv + v[ti])])
    body_r = np.concatenate([own[:, 4], slots[ti, si, 5]])
    bounds = None
    if a == 1 and own[0, BOUNDED] > 0.5:  # walls: the bounds in the agent's frame
        x0, x1, y0, y1 = own[0, WALLS]
        bounds = np.array([[-x0, -y0], [x1, y1]])
    elif a > 1 and (own[:, BOUNDED] > 0.5).any():
        raise ValueError("with walls, rebuild one agent at a time (bounds are per frame)")
    plans = np.concatenate([np.ones(a, bool), slots[ti, si, SLOT.index("is_agent")] > 0.5])
    return PlannerInput(q=np.zeros((a, 2)), v=v.copy(), goal=own[:, 0:2].copy(),
                        radius=own[:, 4].copy(), max_speed=own[:, 5].copy(), body_q=body_q,
                        body_v=body_v, body_r=body_r, pair_i=ti.astype(np.intp),
                        pair_j=(a + np.arange(p)).astype(np.intp),
                        self_body=np.arange(a, dtype=np.intp), bounds=bounds, dt=dt,
                        body_agent=plans)
