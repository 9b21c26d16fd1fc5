"""The step guard for steered robots, on the command they will really drive.

The union escape scores candidate velocities as a holonomic agent would drive them, and its
step guard keeps each candidate off standing bodies for one step. A unicycle does not drive
the velocity it is given: it turns toward it at its turn limit and meanwhile drives the part
of it along its heading (``sim.kinematics.drive``). A robot facing a wall that is told to
go along it therefore curves into the wall while it turns, and it cannot stop at once
either: it brakes at ``max_acceleration``. In a 2 m hallway, pressed toward the wall by a
person passing, a unicycle under noisy sensing touched the wall that way (``--kinematics
unicycle --sensing noisy``: 4 of 30 runs of ``social_narrow_hallway``, ``social_blind_corner``).

So, for each steered agent, the command's first step is driven as ``drive`` drives it
(heading error e, speed |u| cos e within the acceleration limit, turn within the turn limit,
the chord of the step), and the robot must be able to stop short of every standing body it
sees (walls, pillars, people standing) and of the world's bounds after that step: its
approach toward the body over one step plus its braking distance s^2 / (2 a) stays within
the gap to the body's disc (radius sum: the planning radius, the tracking margin included)
or to the bounds' side (a robot parked in a corner turns and dodges by two of them:
``corner_goals``, where steered robots touched them while they turned). Where it cannot, the
command keeps its direction (the robot still turns toward it) and asks only for the fastest
speed from which it can; at a wall it faces, none: it turns on the spot (what a robot's
local controller does at a wall). Moving bodies are the cones' work.

Not for bicycles: one cannot turn standing, nor back away, so a bicycle held short of a wall
within its turning circle would stand there for good (social worlds, 5 seeds: arrivals 127
-> 114 of 130 with the guard, as the contacts fell 11 -> 0); they keep the holonomic guard.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.planners.contract import (
    BICYCLE_CREEP,
    TURN_ONLY,
    PlannerInput,
    Steering,
    turn_way,
)
from apfcc2d.planners.escape.bounds import toward_walls, wall_gaps

_STILL = 1e-9


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def first_step(st: Steering, u: np.ndarray, dt: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k, 2) the velocity of the first step of commands u (k, 2) as ``drive`` maps them
    (the engine moves the body along the chord, heading + omega dt / 2; a diff drive's
    wheel limit included), (k,) its forward speed, and (k,) the speed ``drive`` aims at
    before the acceleration limit. A limit on the turn rate's change
    (``max_angular_acceleration``, none by default) is not in ``Steering``: with one, the
    first step turns less than this says."""
    sp = np.hypot(u[:, 0], u[:, 1])
    moving = sp > _STILL
    e = np.where(moving, _wrap(np.arctan2(u[:, 1], u[:, 0]) - st.heading), 0.0)
    back = st.reverse & (np.abs(e) > 0.5 * np.pi)
    e = turn_way(np.where(back, _wrap(e - np.pi), e), st.omega, st.speed)
    ae = np.abs(e)
    omega = np.sign(e) * np.minimum(np.minimum(st.gain * ae, st.omega_max), ae / dt)
    bike = st.steer_max > 0
    along = np.where(back, -sp, sp) * np.where(bike, np.maximum(np.cos(e), BICYCLE_CREEP),
                                              np.cos(e))
    s_star = np.clip(along, np.where(st.reverse, -st.v_max, 0.0), st.v_max)
    dd = np.isfinite(st.wheel_max)  # a diff drive: its wheels share one speed limit
    if dd.any():
        half = 0.5 * st.wheel_base
        cap = np.maximum(st.wheel_max - np.abs(omega) * half, 0.0)
        s_star = np.where(dd, np.clip(s_star, -cap, cap), s_star)
    s = np.clip(s_star, st.speed - st.a_max * dt, st.speed + st.a_max * dt)
    s = np.where(st.reverse, s, np.maximum(s, 0.0))
    if dd.any():
        room = np.maximum(st.wheel_max - np.abs(s), 0.0) / np.where(dd, half, 1.0)
        omega = np.where(dd, np.clip(omega, -room, room), omega)
    turn = np.where(bike, np.abs(s) * np.tan(st.steer_max) / st.wheel_base, np.inf)
    omega = np.clip(omega, -turn, turn)
    mid = st.heading + 0.5 * omega * dt
    return s[:, None] * np.stack([np.cos(mid), np.sin(mid)], axis=1), s, s_star


def safe_speed(closing: np.ndarray, gap: np.ndarray, dt: float, a_max: np.ndarray
               ) -> np.ndarray:
    """The largest speed x whose approach over one step and its braking distance,
    c x (dt + x / 2a), stays within ``gap`` (c: the approach per unit speed, > 0)."""
    g = np.maximum(gap, 0.0)
    root = np.sqrt(dt * dt + 2.0 * g / (closing * a_max))
    return 2.0 * g / (closing * (dt + root))


def _body_rows(inp: PlannerInput, near: np.ndarray, at: np.ndarray, i: np.ndarray,
               j: np.ndarray, d: np.ndarray, w: np.ndarray, s: np.ndarray
               ) -> tuple[np.ndarray, ...]:
    """Per (agent, standing body) pair ``near``: the row of its agent's first step (``at``
    maps an agent to it; w, s the steps' velocities and speeds), approach per m/s of that
    step and surface gap."""
    r = at[i[near]]
    dd = d[near]
    D = np.maximum(np.hypot(dd[:, 0], dd[:, 1]), 1e-12)
    c = np.einsum("pc,pc->p", w[r], dd) / (D * np.maximum(np.abs(s[r]), 1e-300))  # per m/s
    return r, c, D - inp.radius[i[near]] - inp.body_r[j[near]]


def _wall_rows(inp: PlannerInput, who: np.ndarray, w: np.ndarray, s: np.ndarray,
               gaps: np.ndarray | None) -> tuple[np.ndarray, ...]:
    """The same per (agent, side of the world's bounds): the bounds stand for good, and a
    robot parked by them turns and dodges there (``corner_goals``, seeds 0-3, steered: of
    its 23 contacts at least 18 were with a wall)."""
    g = (wall_gaps(inp)[0] if gaps is None else gaps)[who]
    c = toward_walls(w) / np.maximum(np.abs(s), 1e-300)[:, None]  # per m/s, (r, 4)
    return np.repeat(np.arange(len(who)), 4), c.ravel(), g.ravel()


def brake_to_turn(inp: PlannerInput, command: np.ndarray, i: np.ndarray, j: np.ndarray,
                  d: np.ndarray, p: Mapping[str, Any], gaps: np.ndarray | None = None
                  ) -> np.ndarray:
    """``command`` (n, 2 velocities) with each steered agent that could not stop short of
    a standing body or the world's bounds (``gaps``: its ``bounds.wall_gaps``, if measured)
    after its command's first step slowed to the fastest speed that can (at least
    ``TURN_ONLY``, so that it still turns toward it); a copy if any changes. Each agent's
    first step is driven once, for its bodies and the bounds alike."""
    st = inp.steer
    if st is None or inp.dt <= 0:
        return command
    turns = st.steered & (st.steer_max <= 0)  # not a bicycle: see the module
    bv = inp.body_v[j]
    near = turns[i] & (np.hypot(bv[:, 0], bv[:, 1]) <= float(p["standing_speed"]))
    walls = inp.bounds is not None
    if not (walls or near.any()):
        return command
    who = np.nonzero(turns)[0]
    if not len(who):
        return command
    w, s, s_star = first_step(st.rows(who), command[who], inp.dt)
    at = np.zeros(len(turns), np.intp)
    at[who] = np.arange(len(who))
    parts = [_body_rows(inp, near, at, i, j, d, w, s)]
    if walls:
        parts.append(_wall_rows(inp, who, w, s, gaps))
    r, c, gap = (np.concatenate(x) for x in zip(*parts, strict=True))
    a, sr = who[r], s[r]
    a_max = st.a_max[a]
    bad = (c > 0) & (c * np.abs(sr) * (inp.dt + 0.5 * np.abs(sr) / a_max) > gap)
    if not bad.any():
        return command
    fast = safe_speed(c[bad], gap[bad], inp.dt, a_max[bad])
    rows = np.unique(a[bad])
    order = np.argsort(a[bad], kind="stable")
    limit = np.minimum.reduceat(fast[order], np.searchsorted(a[bad][order], rows))
    aim = np.abs(s_star[r[bad]][order][np.searchsorted(a[bad][order], rows)])
    u = command[rows]
    sp = np.hypot(u[:, 0], u[:, 1])
    scale = np.where(aim > limit, limit / np.maximum(aim, 1e-300), 1.0)
    new = np.maximum(sp * scale, TURN_ONLY) / np.maximum(sp, 1e-300)
    out = command.copy()
    out[rows] = np.where((sp > _STILL)[:, None], u * new[:, None], u)
    return out
