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
sees (walls, pillars, people standing) after that step: its approach toward the body over
one step plus its braking distance s^2 / (2 a) stays within the gap to the body's disc
(radius sum: the planning radius, the tracking margin included). Where it cannot, the
command keeps its direction but asks for no speed: the robot brakes and turns toward it in
place (what a robot's local controller does at a wall). Moving bodies are the cones' work.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d.planners.contract import PlannerInput, Steering

#: the speed (m/s) of a command that only turns the robot: ``drive`` reads its direction
#: (a command of speed 0 turns nowhere) and drives |u| cos e, which rounds to a stop
TURN_ONLY = 1e-6
_STILL = 1e-9


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def first_step(st: Steering, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(k, 2) the velocity of the first step of commands u (k, 2) as ``drive`` maps them
    (the engine moves the body along the chord, heading + omega dt / 2), and (k,) its
    forward speed."""
    sp = np.hypot(u[:, 0], u[:, 1])
    moving = sp > _STILL
    e = np.where(moving, _wrap(np.arctan2(u[:, 1], u[:, 0]) - st.heading), 0.0)
    back = st.reverse & (np.abs(e) > 0.5 * np.pi)
    e = np.where(back, _wrap(e - np.pi), e)
    ae = np.abs(e)
    omega = np.sign(e) * np.minimum(np.minimum(st.gain * ae, st.omega_max), ae / dt)
    along = np.where(back, -sp, sp) * np.cos(e)
    s_star = np.clip(along, np.where(st.reverse, -st.v_max, 0.0), st.v_max)
    s = np.clip(s_star, st.speed - st.a_max * dt, st.speed + st.a_max * dt)
    s = np.where(st.reverse, s, np.maximum(s, 0.0))
    mid = st.heading + 0.5 * omega * dt
    return s[:, None] * np.stack([np.cos(mid), np.sin(mid)], axis=1), s


def brake_to_turn(inp: PlannerInput, command: np.ndarray, i: np.ndarray, j: np.ndarray,
                  d: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """``command`` (n, 2 velocities) with the steered agents that could not stop short of a
    standing body after their command's first step turned to ``TURN_ONLY`` (a copy if any
    changes)."""
    st = inp.steer
    if st is None or inp.dt <= 0 or not len(i):
        return command
    bv = inp.body_v[j]
    near = st.steered[i] & (np.hypot(bv[:, 0], bv[:, 1]) <= float(p["standing_speed"]))
    if not near.any():
        return command
    a = i[near]
    w, s = first_step(st.rows(a), command[a], inp.dt)
    dd = d[near]
    D = np.maximum(np.hypot(dd[:, 0], dd[:, 1]), 1e-12)
    closing = np.einsum("pc,pc->p", w, dd) / D
    stop_time = inp.dt + 0.5 * np.abs(s) / np.maximum(st.a_max[a], 1e-12)
    gap = D - inp.radius[a] - inp.body_r[j[near]]
    bad = (closing > 0) & (closing * stop_time > gap)
    if not bad.any():
        return command
    rows = np.unique(a[bad])
    u = command[rows]
    sp = np.hypot(u[:, 0], u[:, 1])
    out = command.copy()
    out[rows] = np.where((sp > _STILL)[:, None], u * (TURN_ONLY / np.maximum(sp, 1e-300))[:, None],
                         u)
    return out
