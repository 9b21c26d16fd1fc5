"""Robots that steer like robots: the planner's command mapped to each kinematic model's
inputs, vectorised over agents (no pymunk here; ``engine`` applies the result).

Models (``agents[].kinematics.type``):

- ``holonomic``: today's agent, any velocity up to max_speed (this module leaves it alone);
- ``unicycle``: forward speed s in [0, max_speed], turn rate |omega| <= max_angular_speed,
  |ds/dt| <= max_acceleration (the agent's; 3 m/s^2 when it gives none), and
  |d omega/dt| <= the agent's max_angular_acceleration;
- ``diff_drive``: wheels at s -/+ omega b/2 (b = wheel_base), each |.| <= max_wheel_speed W:
  derived limits s <= min(max_speed, W), |omega| <= 2 W / b;
- ``bicycle``: rear-axle model, omega = s tan(delta) / b with |delta| <= max_steering_angle.

The one mapping (``drive``). The planner's command is first a desired velocity u: under
velocity control the command itself; under force control the velocity at which the world's
drag balances the force, u = clip(F, max_force) / (m drag) (the holonomic body's terminal
velocity under that force; with drag 0, the velocity one step of it gives, v + dt F / m)
(``force_to_velocity``); either way clipped to max_speed. (The one-step velocity would
steer a moving robot only as fast as the force bends a sliding body's path, which sends a
unicycle that first turned on the spot wide of its goal.) Then, with heading theta and
heading error e = wrap(angle(u) - theta) (e = 0 when |u| = 0):

1. turn toward u: omega = sign(e) min(gain |e|, omega_max, |e| / dt) (proportional with
   gain ``turn_gain``, saturating at the turn limit, never past u's direction in one step;
   a robot turning on the spot keeps the way it turns for a u within ``TURN_KEEP`` of its
   back, ``contract.turn_way``);
2. drive with the part of u along the heading: s* = clip(|u| cos e, 0, v_max), never
   backwards (a goal behind is reached by turning on the spot; a bicycle, which cannot
   turn standing, drives at least |u| BICYCLE_CREEP while it turns); a robot that may
   ``reverse`` follows a u behind it (cos e < 0) backwards: e is measured from its back
   (wrap(e - pi)) and s* = clip(|u| cos e, -v_max, v_max);
3. acceleration: s = clip(s*, s_prev - a dt, s_prev + a dt), and s >= 0 (unless it may
   reverse); angular
   acceleration: omega = clip(omega, omega_prev - alpha dt, omega_prev + alpha dt)
   (navground's ``Twist2::interpolate``, common.cpp), before the couplings below, which a
   diff drive's wheels or a slowing bicycle's steering may still tighten;
4. diff drive saturation preserving the turn: s* is first lowered to W - |omega| b / 2, so
   the wheels fit with the full turn; only if the acceleration limit keeps s above that is
   omega lowered to 2 (W - s) / b;
5. bicycle: |omega| <= s tan(max_steering_angle) / b.

The engine integrates theta += omega dt and moves the body at s along theta + omega dt / 2
(the chord of the arc) for the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.contract import BICYCLE_CREEP, Steering, turn_way
from apfcc2d.world.robot import STEERED_ACCELERATION

HOLONOMIC, UNICYCLE, DIFF_DRIVE, BICYCLE = 0, 1, 2, 3
MODELS = {"holonomic": HOLONOMIC, "unicycle": UNICYCLE, "diff_drive": DIFF_DRIVE,
          "bicycle": BICYCLE}
_STILL = 1e-9


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Limits:
    """Per-agent model and limits (n,), read off the world's kinematics blocks."""

    model: np.ndarray  # int codes
    v_max: np.ndarray  # forward speed limit (m/s)
    omega_max: np.ndarray  # turn-rate limit (rad/s); inf for holonomic and bicycle
    a_max: np.ndarray  # forward acceleration limit (m/s^2)
    alpha_max: np.ndarray  # turn-rate change limit (rad/s^2); inf: none
    gain: np.ndarray  # turn gain (1/s)
    wheel_base: np.ndarray  # m (diff drive, bicycle)
    wheel_max: np.ndarray  # m/s (diff drive); inf otherwise
    steer_max: np.ndarray  # rad (bicycle); 0 otherwise
    margin: np.ndarray  # m: the planner's extra room for tracking error; 0 for holonomic
    reverse: np.ndarray  # bool: may drive backwards (``kinematics.reverse``)

    @classmethod
    def of(cls, world, max_speed: np.ndarray, radius: np.ndarray) -> Limits:
        n = len(world.agents)
        cols = {k: np.zeros(n) for k in ("v_max", "omega_max", "a_max", "alpha_max", "gain",
                                          "wheel_base", "wheel_max", "steer_max", "margin")}
        model = np.zeros(n, np.intp)
        reverse = np.zeros(n, bool)
        for i, a in enumerate(world.agents):  # set-up only
            b = a.kinematics or {"type": "holonomic"}
            model[i] = MODELS[b["type"]]
            base = b.get("wheel_base") or 2.0 * float(radius[i])
            wmax = b.get("max_wheel_speed") or float(max_speed[i])
            cols["v_max"][i] = min(float(max_speed[i]), wmax) if model[i] == DIFF_DRIVE \
                else float(max_speed[i])
            cols["omega_max"][i] = {UNICYCLE: b.get("max_angular_speed", np.inf),
                                    DIFF_DRIVE: 2.0 * wmax / base}.get(model[i], np.inf)
            cols["a_max"][i] = (STEERED_ACCELERATION if a.max_acceleration is None
                                else a.max_acceleration)
            cols["alpha_max"][i] = (np.inf if a.max_angular_acceleration is None
                                    else a.max_angular_acceleration)
            cols["gain"][i] = b.get("turn_gain", 0.0)
            cols["wheel_base"][i] = base
            cols["wheel_max"][i] = wmax if model[i] == DIFF_DRIVE else np.inf
            cols["steer_max"][i] = b.get("max_steering_angle", 0.0)
            cols["margin"][i] = b.get("tracking_margin", 0.0)
            reverse[i] = bool(b.get("reverse", False))
        return cls(model, **cols, reverse=reverse)

    @property
    def steered(self) -> np.ndarray:
        """Agents that have a heading of their own (not holonomic)."""
        return self.model != HOLONOMIC

    def steering(self, heading: np.ndarray, speed: np.ndarray, omega: np.ndarray
                 ) -> Steering:
        """What the planners see of these limits and of the drive's state now."""
        return Steering(self.steered, heading, speed, omega, self.v_max, self.reverse,
                        self.omega_max, self.a_max, self.gain, self.wheel_base,
                        self.steer_max, self.wheel_max)


def force_to_velocity(force: np.ndarray, v: np.ndarray, mass: np.ndarray,
                      max_force: np.ndarray, drag: float, dt: float) -> np.ndarray:
    """Under force control, the desired velocity of a force: where drag balances it,
    clip(F, max_force) / (m drag); with no drag, v + dt clip(F, max_force) / m."""
    mag = np.hypot(force[:, 0], force[:, 1])
    f = force * np.minimum(1.0, max_force / np.maximum(mag, 1e-300))[:, None]
    if drag > 0:
        return f / (mass * drag)[:, None]
    return v + dt * f / mass[:, None]


def drive(u: np.ndarray, heading: np.ndarray, s_prev: np.ndarray, dt: float,
          lim: Limits, omega_prev: np.ndarray | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """Forward speed s and turn rate omega (both (n,)) for desired velocities u (n, 2),
    by the module's mapping. Rows of holonomic agents are meaningless (the engine skips
    them)."""
    speed = np.hypot(u[:, 0], u[:, 1])
    moving = speed > _STILL
    e = npf.where(moving, wrap(np.arctan2(u[:, 1], u[:, 0]) - heading), 0.0)
    back = lim.reverse & (np.abs(e) > 0.5 * np.pi)  # followed backwards: turn the back to u
    if back.any():
        e = npf.where(back, wrap(e - np.pi), e)
    if omega_prev is not None:
        e = turn_way(e, omega_prev, s_prev)
    ae = np.abs(e)
    omega = np.sign(e) * np.minimum(np.minimum(lim.gain * ae, lim.omega_max), ae / dt)
    if omega_prev is not None and np.isfinite(lim.alpha_max).any():
        turn_step = lim.alpha_max * dt
        omega = np.clip(omega, omega_prev - turn_step, omega_prev + turn_step)
    along = npf.where(back, -speed, speed) * np.cos(e)
    bike = lim.model == BICYCLE
    along = npf.where(bike, speed * np.maximum(np.cos(e), BICYCLE_CREEP), along)
    s_star = np.clip(along, npf.where(lim.reverse, -lim.v_max, 0.0), lim.v_max)
    half = 0.5 * lim.wheel_base
    dd = lim.model == DIFF_DRIVE
    cap = np.maximum(lim.wheel_max - np.abs(omega) * half, 0.0)
    s_star = npf.where(dd, np.clip(s_star, -cap, cap), s_star)
    step = lim.a_max * dt
    s = np.clip(s_star, s_prev - step, s_prev + step)
    s = npf.where(lim.reverse, s, np.maximum(s, 0.0))
    room = np.maximum(lim.wheel_max - np.abs(s), 0.0) / npf.where(dd, half, 1.0)
    omega = npf.where(dd, np.clip(omega, -room, room), omega)
    turn = s * np.tan(lim.steer_max) / npf.where(bike, lim.wheel_base, 1.0)
    omega = npf.where(bike, np.clip(omega, -turn, turn), omega)
    return s, omega


def wheel_speeds(s: np.ndarray, omega: np.ndarray, wheel_base: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Left and right wheel rim speeds of a diff drive at (s, omega)."""
    return s - 0.5 * omega * wheel_base, s + 0.5 * omega * wheel_base


def steering_angle(s: np.ndarray, omega: np.ndarray, wheel_base: np.ndarray) -> np.ndarray:
    """A bicycle's front-wheel angle at (s, omega) (0 standing)."""
    return np.arctan2(omega * wheel_base, np.maximum(s, 1e-300))


def chord_velocity(s: np.ndarray, heading: np.ndarray, omega: np.ndarray,
                   dt: float) -> np.ndarray:
    """The body velocity for one step of (s, omega) from ``heading``: s along the chord
    direction theta + omega dt / 2."""
    mid = heading + 0.5 * omega * dt
    return np.stack([s * np.cos(mid), s * np.sin(mid)], axis=1)


def initial_heading(world, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Each agent's heading at t = 0: its ``heading``, else facing its goal (0 if the goal
    is its start)."""
    d = goal - start
    face = npf.where(np.hypot(d[:, 0], d[:, 1]) > _STILL, np.arctan2(d[:, 1], d[:, 0]), 0.0)
    given = np.array([np.nan if a.heading is None else a.heading for a in world.agents], float)
    return npf.where(np.isnan(given), face, given)


class HeadingTrack:
    """Every body's heading and turn rate as recorded: steered agents' from the engine,
    others' the direction of their velocity (kept while they stand)."""

    def __init__(self, heading0: np.ndarray, dt: float) -> None:
        self.heading = heading0.astype(float).copy()
        self.omega = np.zeros_like(self.heading)
        self.dt = dt
        self.k = 0
        self._vel_key: bytes | None = None  # the last step's velocities (``update``)

    def update(self, vel: np.ndarray, steered: np.ndarray | None = None,
               engine_heading: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Take one step's velocities (m, 2); ``steered`` (m,) bool rows take
        ``engine_heading`` (m,) instead. Returns copies of (heading, turn rate). The
        same velocities as a step before, bit for bit, and none steered: the same
        heading, and a turn rate of wrap(+0.0) / dt = +0.0 (a robot standing still)."""
        key = vel.tobytes() if steered is None else None
        if key is not None and key == self._vel_key and self.k > 0:
            self.omega = np.zeros_like(self.heading)
            self.k += 1
            return self.heading.copy(), self.omega.copy()
        self._vel_key = key
        moving = np.hypot(vel[:, 0], vel[:, 1]) > 1e-6
        new = npf.where(moving, np.arctan2(vel[:, 1], vel[:, 0]), self.heading)
        if steered is not None:
            new = npf.where(steered, engine_heading, new)
        if self.k > 0:
            self.omega = wrap(new - self.heading) / self.dt
        self.heading = new
        self.k += 1
        return self.heading.copy(), self.omega.copy()
