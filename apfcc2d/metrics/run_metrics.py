"""Numbers from a run, accumulated step by step so that nothing grows with its duration.

The accumulated force E (paper eq. 8-9) has one definition, here: from sampled positions,
with speed s_k = |p_k - p_(k-1)| / dt and heading theta_k of that displacement,

    E = sum_k  m |s_k - s_(k-1)|  +  m (s_k + s_(k-1))/2 |theta_k - theta_(k-1)|

i.e. the integral of m|a| + m R omega^2 = m|a| + m|v||omega| over time. The agent starts at
rest (s_0 = 0, so its first move adds m|v_1|); the turn term needs both speeds non-zero.
Path length and E count the path up to the agent's first arrival at its goal.

Steering measures (``update_turns``), up to arrival as well:

- ``max_turn_rate``: the largest |omega| (rad/s) of the agent's recorded heading (a steered
  robot's own heading; a holonomic agent's direction of motion);
- ``curvature``: mean |d theta / ds| along the path (1/m): the total absolute turn of the
  direction of the sampled displacements divided by the path length;
- ``jerk_rms``: the RMS over steps of |p_k - 3 p_(k-1) + 3 p_(k-2) - p_(k-3)| / dt^3
  (m/s^3), the agent at rest before t = 0.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.metrics.social import SocialMetrics, run_totals

_STILL = 1e-9  # speed below which a heading is undefined
DISCOMFORT = 0.2  # m: a surface gap under this is a "discomfort" step (CrowdNav's number)


def swept_gap(prev_d: np.ndarray, d: np.ndarray, touch: np.ndarray) -> np.ndarray:
    """CrowdNav's collision rule, per pair: the smallest surface gap along the step's
    relative motion (the segment from ``prev_d`` to ``d``, both body minus agent), so a
    pass-through between two samples still counts. Negative: a collision."""
    seg = d - prev_d
    L2 = np.einsum("ij,ij->i", seg, seg)
    t = np.clip(-np.einsum("ij,ij->i", prev_d, seg) / np.maximum(L2, 1e-300), 0.0, 1.0)
    closest = prev_d + t[:, None] * seg
    return np.hypot(closest[:, 0], closest[:, 1]) - touch


def force_terms(prev_pos: np.ndarray, pos: np.ndarray, prev_speed: np.ndarray,
                prev_heading: np.ndarray, has_heading: np.ndarray, dt: float,
                mass: np.ndarray):
    """One sample of E for every agent: (m|a| dt, m|v||omega| dt, step length, speed,
    heading, heading defined). The only place the terms of E are computed."""
    ds = pos - prev_pos
    step = np.hypot(ds[:, 0], ds[:, 1])
    speed = step / dt
    heading = np.arctan2(ds[:, 1], ds[:, 0])
    turn = np.abs((heading - prev_heading + math.pi) % (2 * math.pi) - math.pi)
    turning = has_heading & (speed > _STILL)
    e_acc = mass * np.abs(speed - prev_speed)
    e_turn = npf.where(turning, mass * 0.5 * (speed + prev_speed) * turn, 0.0)
    return e_acc, e_turn, step, speed, heading, speed > _STILL


class RunMetrics:
    """Per-agent accumulators for one run (n agents)."""

    def __init__(self, n: int, dt: float, mass: np.ndarray, stuck_window: float = 10.0,
                 stuck_progress: float = 0.1) -> None:
        self.n, self.dt = n, dt
        self.mass = np.asarray(mass, float)
        self.stuck_window, self.stuck_progress = stuck_window, stuck_progress
        self.prev_pos: np.ndarray | None = None
        self.prev_speed = np.zeros(n)
        self.prev_heading = np.zeros(n)
        self.has_heading = np.zeros(n, bool)
        self.E = np.zeros(n)
        self.E_acc = np.zeros(n)
        self.E_turn = np.zeros(n)
        self.length = np.zeros(n)
        self.arrived = np.zeros(n, bool)
        self.arrival_time = np.full(n, np.nan)
        self.min_clearance = np.full(n, np.inf)
        self.best_dist = np.full(n, np.inf)
        self.last_progress = np.zeros(n)
        self.cone_steps = np.zeros(n, np.int64)
        self.inside_events = np.zeros(n, np.int64)
        self.t = 0.0
        self.goal_dist = np.full(n, np.nan)
        self.steps = np.zeros(n, np.int64)  # steps counted before arrival
        self.discomfort_steps = np.zeros(n, np.int64)
        self.swept_collisions = np.zeros(n, np.int64)  # steps that collide by CrowdNav's rule
        self.max_turn_rate = np.zeros(n)
        self.turn_total = np.zeros(n)
        self.jerk_sq = np.zeros(n)
        self.jerk_steps = np.zeros(n, np.int64)
        self._hist: np.ndarray | None = None  # (3, n, 2): the last three positions
        self._dir: np.ndarray | None = None
        self._flat: tuple[bytes, np.ndarray] | None = None  # ``_jerk_sq``'s kept one
        #: social-navigation measures (``social``), set by the simulation; None: not kept
        self.social: SocialMetrics | None = None
        # navground's per-step records (``update_records``), accumulated up to arrival
        self.efficacy_sum = np.zeros(n)
        self.violation_steps = np.zeros(n, np.int64)
        self.max_violation = np.zeros(n)
        #: this step's ``going`` and ``stuck`` as ``update`` left them (None: not yet)
        self._now: tuple[np.ndarray, np.ndarray] | None = None
        #: every agent arrived before this step (``update``): nothing masked by ``going``
        #: counts from here on, for good (arrivals latch), so those sums are skipped
        self.over = False

    def update_turns(self, pos: np.ndarray, omega: np.ndarray, kernel=None) -> None:
        """Take the agents' positions and turn rates (after ``update`` of the same step);
        ``kernel``: ``records_kernel.turn_terms`` (the same bits), once a direction is
        known."""
        if self.over:  # every sum below is masked by going: none changes any more
            return
        going = self.going
        if kernel is not None and self._dir is not None:
            self._turns_by(kernel, pos, omega, going)
            return
        if npf.count_nonzero(omega):  # else |omega| = +0.0 raises no maximum (all >= +0.0)
            # in place where going (np.where's values, one pass): the others keep theirs
            np.maximum(self.max_turn_rate, np.abs(omega), out=self.max_turn_rate,
                       where=going)
        if self._hist is None:
            self._hist = np.repeat(pos[None], 3, 0)
            return
        h = self._hist
        key = pos.tobytes()
        rest = self._dir is not None and key == h[2].tobytes()  # nobody moved this step
        flat = rest and h.tobytes() == key * 3  # nor in the three steps before
        np.add(self.jerk_sq, self._jerk_sq(pos, h, key if flat else None), out=self.jerk_sq,
               where=going)  # += 0.0 else
        self.jerk_steps += going
        if rest:  # no turn, no new direction; the history only moves on
            if not flat:
                self._hist = npf.concatenate([h[1:], pos[None]])
            return
        ds = pos - h[2]
        moving = np.hypot(ds[:, 0], ds[:, 1]) > _STILL
        d = np.arctan2(ds[:, 1], ds[:, 0])
        if self._dir is not None:
            turn = np.abs((d - self._dir + math.pi) % (2 * math.pi) - math.pi)
            np.add(self.turn_total, turn, out=self.turn_total,
                   where=going & moving & ~np.isnan(self._dir))
        self._dir = npf.where(moving, d, np.nan if self._dir is None else self._dir)
        self._hist = npf.concatenate([h[1:], pos[None]])

    def _jerk_sq(self, pos: np.ndarray, h: np.ndarray, flat: bytes | None) -> np.ndarray:
        """Each agent's squared jerk of this step; ``flat``: the positions' bytes when the
        history holds them three times over (nobody has moved for three steps), whose
        jerk is the last such step's, kept (the same operations on the same values)."""
        if flat is not None and self._flat is not None and self._flat[0] == flat:
            return self._flat[1]
        jerk = (pos - 3 * h[2] + 3 * h[1] - h[0]) / self.dt**3
        sq = (jerk**2).sum(1)
        self._flat = None if flat is None else (flat, sq)
        return sq

    def update(self, t: float, pos: np.ndarray, goal_dist: np.ndarray, arrived: np.ndarray,
               clearance: np.ndarray | None = None, n_cones: np.ndarray | None = None,
               n_inside: np.ndarray | None = None, motion=None, progress=None) -> None:
        """Take the agents' state at time t (positions after the previous step);
        ``motion``, ``progress``: ``records_kernel.motion_terms`` and ``progress_terms``
        for the step of E and the rest (the same bits)."""
        self.t = t
        self.goal_dist = np.array(goal_dist, float)  # a copy
        if self.over:  # all arrived before: only the minima and counts not masked move
            self._unmasked(clearance, n_cones, n_inside)
            self._now = (np.zeros(self.n, bool), np.zeros(self.n, bool))  # none goes or waits
            return
        moving = ~self.arrived  # counts the step in which an agent arrives, not after
        if self.prev_pos is not None and motion is not None:
            self._motion_by(motion, pos, moving)
        elif self.prev_pos is not None and not self._resting(pos):
            e_acc, e_turn, step, speed, heading, has = force_terms(
                self.prev_pos, pos, self.prev_speed, self.prev_heading, self.has_heading,
                self.dt, self.mass)
            # where moving (the others' sums + 0.0 are those sums: all >= +0.0)
            np.add(self.E_acc, e_acc, out=self.E_acc, where=moving)
            np.add(self.E_turn, e_turn, out=self.E_turn, where=moving)
            np.add(self.length, step, out=self.length, where=moving)
            self.prev_speed = speed
            self.prev_heading = npf.where(has, heading, self.prev_heading)
            self.has_heading = has
            self.E = self.E_acc + self.E_turn
        else:
            self.E = self.E_acc + self.E_turn
        self.prev_pos = pos.copy()
        if progress is not None and clearance is not None and n_cones is not None \
                and n_inside is not None:
            self._progress_by(progress, t, arrived, clearance, n_cones, n_inside)
            return
        newly = arrived & ~self.arrived
        self.arrival_time[newly] = t
        self.arrived |= arrived
        improved = goal_dist < self.best_dist - self.stuck_progress
        self.best_dist = npf.where(improved, goal_dist, self.best_dist)
        self.last_progress = npf.where(improved, t, self.last_progress)
        self._unmasked(clearance, n_cones, n_inside)
        self._now = None
        self._now = (self.going, self.stuck)
        self.over = not npf.count_nonzero(self._now[0])

    def _resting(self, pos: np.ndarray) -> bool:
        """Every agent stood still before and stands where it stood, bit for bit: then
        ``force_terms`` is all zeros (speed +0.0 against +0.0, no heading, no turn) and
        the step changes no sum, speed or heading (each sum + 0.0 is itself, all >= +0.0).
        A stuck run waits out its duration this way (``trap``)."""
        return (not npf.count_nonzero(self.prev_speed) and not npf.count_nonzero(
            self.has_heading) and pos.tobytes() == self.prev_pos.tobytes())

    def _turns_by(self, kernel, pos: np.ndarray, omega: np.ndarray, going: np.ndarray) -> None:
        """``update_turns`` through ``kernel`` (``records_kernel.turn_terms``): numpy's
        arctan2 of the displacement, the rest in one pass, in place."""
        c, f = np.ascontiguousarray, float
        pos = c(pos, f)
        ds = pos - self._hist[2]
        d = np.arctan2(ds[:, 1], ds[:, 0])
        for name in ("max_turn_rate", "_dir", "_hist"):  # np.where's arrays before
            setattr(self, name, c(getattr(self, name), f))
        kernel(pos, c(omega, f), c(going, bool), self._hist, self._dir, d,
               float(self.dt**3), self.max_turn_rate, self.jerk_sq, self.jerk_steps,
               self.turn_total)

    def _motion_by(self, kernel, pos: np.ndarray, moving: np.ndarray) -> None:
        """``force_terms`` and its sums through ``kernel`` (``records_kernel.motion_terms``):
        numpy's arctan2 of the displacement (its own loop, which numba's would not match
        bit for bit), the rest in one pass; E, its terms, the length and the previous
        speed and heading updated in place."""
        c, f = np.ascontiguousarray, float
        pos = c(pos, f)
        ds = pos - self.prev_pos
        heading = np.arctan2(ds[:, 1], ds[:, 0])
        self.prev_speed = c(self.prev_speed, f)
        self.prev_heading = c(self.prev_heading, f)
        self.has_heading = c(self.has_heading, bool)
        kernel(c(self.prev_pos, f), pos, heading, float(self.dt), self.mass, c(moving, bool),
               self.prev_speed, self.prev_heading, self.has_heading, self.E_acc,
               self.E_turn, self.length, self.E)

    def _progress_by(self, kernel, t: float, arrived: np.ndarray, clearance: np.ndarray,
                     n_cones: np.ndarray, n_inside: np.ndarray) -> None:
        """``update``'s arrivals, progress, unmasked sums, ``going`` and ``stuck``
        through ``kernel`` (``records_kernel.progress_terms``), in place."""
        c = np.ascontiguousarray
        going, stuck = np.empty(self.n, bool), np.empty(self.n, bool)
        for name in ("best_dist", "last_progress"):  # np.where's arrays before: float64
            setattr(self, name, c(getattr(self, name), float))
        count = kernel(float(t), self.goal_dist, c(arrived, bool), self.arrived,
                       self.arrival_time, self.best_dist, self.last_progress,
                       float(self.stuck_progress), float(self.stuck_window),
                       c(clearance, float), self.min_clearance, c(n_cones, np.int64),
                       self.cone_steps, c(n_inside, np.int64), self.inside_events, going,
                       stuck)
        self._now = (going, stuck)
        self.over = not count

    def _unmasked(self, clearance: np.ndarray | None, n_cones: np.ndarray | None,
                  n_inside: np.ndarray | None) -> None:
        """The sums every step adds, arrived or not: least clearance, cone steps, insides.
        (Once all have arrived, the progress toward the goal and E no longer move: only
        ``stuck`` read the progress, masked by the arrivals.)"""
        if clearance is not None:
            np.minimum(self.min_clearance, clearance, out=self.min_clearance)
        if n_cones is not None:
            self.cone_steps += n_cones > 0
        if n_inside is not None:
            self.inside_events += n_inside

    @property
    def going(self) -> np.ndarray:
        """The agents this step counts: not arrived before it (once a step, in ``update``)."""
        if self._now is not None:
            return self._now[0]
        return ~self.arrived | (self.arrival_time == self.t)

    def restart_progress(self, who: np.ndarray, t: float) -> None:
        """Agents with a new target (a task's next one), or standing at one as their task
        says: progress toward the goal counts afresh, and standing is not being stuck."""
        self._now = None
        self.best_dist = npf.where(who, np.inf, self.best_dist)
        self.last_progress = npf.where(who, t, self.last_progress)

    def update_gaps(self, clearance: np.ndarray, swept: np.ndarray) -> None:
        """Discomfort (clearance under DISCOMFORT) and CrowdNav-rule collisions (swept gap
        below zero) of this step, for the agents that have not arrived before it."""
        if self.over:  # each sum masked by going: unchanged
            return
        going = self.going  # up to the arrival step
        self.steps += going
        self.discomfort_steps += going & (clearance < DISCOMFORT)
        self.swept_collisions += going & (swept < 0.0)

    def update_records(self, vel: np.ndarray, toward: np.ndarray | None, max_speed: np.ndarray,
                       clearance: np.ndarray, margin: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This step's efficacy, safety violation and deadlock of every agent (after
        ``update``), as navground records them, and their sums up to arrival:

        - efficacy: the speed toward the target over the optimal speed, v . e / max_speed
          (navground_core/src/behavior.cpp ``Behavior::get_efficacy``: v . v_t / |v_t|^2 with
          v_t = e * optimal speed); 0 once arrived (navground: target satisfied);
        - safety violation: how deep the nearest body reaches into the agent's safety
          margin, max(0, margin - clearance) (navground_sim/src/world.cpp
          ``World::compute_safety_violation``; margin 0: none, as there);
        - deadlock: not arrived and no progress for ``stuck_window``
          (navground_sim/src/agent.cpp: stuck since, ``World::get_agents_in_deadlock``).

        ``toward`` (n, 2): unit vectors to each agent's current target (0 at it); unread
        (None will do) once every agent has arrived (``over``)."""
        going = self.going  # arrived before this step: efficacy 0
        viol = npf.where(margin > 0, np.maximum(0.0, margin - clearance), 0.0)
        if self.over:  # nobody counts: efficacy 0 and no deadlock, every sum unchanged
            return np.zeros(self.n), viol, np.zeros(self.n, bool)
        eff = npf.where(going, np.einsum("ij,ij->i", vel, toward) / max_speed, 0.0)
        dead = self.stuck
        self.efficacy_sum += eff  # 0.0 where not going already
        self.violation_steps += going & (viol > 0)
        np.maximum(self.max_violation, viol, out=self.max_violation, where=going)
        return eff, viol, dead

    def records_by(self, kernel, vel: np.ndarray, e: np.ndarray, max_speed: np.ndarray,
                   clearance: np.ndarray, margin: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``update_records`` through ``kernel`` (``records_kernel.records``, the same
        bits), ``e`` each agent's vector to its target (``toward`` before it is a unit);
        not once every agent has arrived (``over``)."""
        c, f = np.ascontiguousarray, float
        eff, viol = kernel(c(vel, f), c(e, f), c(max_speed, f), c(clearance, f), c(margin, f),
                           c(self.going, bool), self.efficacy_sum, self.violation_steps,
                           self.max_violation)
        return eff, viol, self.stuck

    @property
    def stuck(self) -> np.ndarray:
        """No progress of stuck_progress toward the goal for stuck_window seconds."""
        if self._now is not None:
            return self._now[1]
        return ~self.arrived & (self.t - self.last_progress >= self.stuck_window)

    def status(self) -> list[str]:
        stuck = self.stuck
        return ["arrived" if a else ("stuck" if s else "timeout")
                for a, s in zip(self.arrived, stuck, strict=True)]


def force_series(positions: np.ndarray, dt: float, mass: float = 1.0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The forces of eq. (8) along one sampled path (T, 2), starting at rest: m|a| and
    m R omega^2 = m|v||omega| at samples 1..T-1 (a loop over samples, for reports)."""
    p = np.asarray(positions, float)
    m = np.array([mass], float)
    f_acc, f_turn = np.zeros(max(0, len(p) - 1)), np.zeros(max(0, len(p) - 1))
    speed, heading, has = np.zeros(1), np.zeros(1), np.zeros(1, bool)
    for k in range(1, len(p)):
        e_acc, e_turn, _, speed, h, has_now = force_terms(
            p[k - 1 : k], p[k : k + 1], speed, heading, has, dt, m)
        heading = npf.where(has_now, h, heading)
        has = has_now
        f_acc[k - 1], f_turn[k - 1] = e_acc[0] / dt, e_turn[0] / dt
    return f_acc, f_turn


def accumulated_force(positions: np.ndarray, dt: float, mass: float = 1.0) -> float:
    """E of one sampled path (T, 2), starting at rest: eq. (9) as the sum of eq. (8) * dt."""
    f_acc, f_turn = force_series(positions, dt, mass)
    return float((f_acc + f_turn).sum() * dt)


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def _agent_row(metrics: RunMetrics, n: int, aid: str, status: str, contacts: int
               ) -> dict[str, Any]:
    """One agent's entry of metrics.json's ``agents``."""
    row = {
        "id": aid,
        "status": status,
        "time_to_goal": _num(metrics.arrival_time[n]),
        "path_length": float(metrics.length[n]),
        "min_clearance": _num(metrics.min_clearance[n]),
        "contacts": contacts,
        "E": float(metrics.E[n]),
        "E_accel": float(metrics.E_acc[n]),
        "E_turn": float(metrics.E_turn[n]),
        "final_goal_distance": float(metrics.goal_dist[n]),
        "cone_steps": int(metrics.cone_steps[n]),
        "inside_events": int(metrics.inside_events[n]),
        "discomfort_steps": int(metrics.discomfort_steps[n]),
        "swept_collisions": int(metrics.swept_collisions[n]),
        "max_turn_rate": float(metrics.max_turn_rate[n]),
        "curvature": (float(metrics.turn_total[n] / metrics.length[n])
                      if metrics.length[n] > 0 else None),
        "jerk_rms": (float(np.sqrt(metrics.jerk_sq[n] / metrics.jerk_steps[n]))
                     if metrics.jerk_steps[n] else None),
        "efficacy": (float(metrics.efficacy_sum[n] / metrics.steps[n])
                     if metrics.steps[n] else None),
        "safety_violation_time": float(metrics.violation_steps[n] * metrics.dt),
        "max_safety_violation": float(metrics.max_violation[n]),
    }
    if metrics.social is not None:
        row.update(metrics.social.agent(n, float(metrics.length[n]), bool(metrics.arrived[n])))
    return row


def summarize(ids: list[str], metrics: RunMetrics, contacts: np.ndarray,
              contact_kinds: dict[str, int]) -> dict[str, Any]:
    """The per-agent and per-world numbers of metrics.json (no wall-clock values)."""
    status = metrics.status()
    agents = [_agent_row(metrics, n, aid, status[n], int(contacts[n]))
              for n, aid in enumerate(ids)]  # once, at the end of a run
    arrived = int(metrics.arrived.sum())
    times = metrics.arrival_time[metrics.arrived]
    clearance = metrics.min_clearance
    return {
        "agents_total": len(ids),
        "arrived": arrived,
        "stuck": int(sum(s == "stuck" for s in status)),
        "timeout": int(sum(s == "timeout" for s in status)),
        # success, as CrowdNav counts it: every agent arrived and nothing ever touched
        "success": arrived == len(ids) and int(contacts.sum()) == 0,
        "all_arrived": arrived == len(ids),
        "contacts": int(contact_kinds["agent"] + contact_kinds["obstacle"]
                        + contact_kinds["wall"]),
        "contacts_by_kind": dict(contact_kinds),
        "collision_free": int(contacts.sum()) == 0,
        "min_clearance": _num(clearance.min()) if clearance.size else None,
        "time_all_arrived": _num(times.max()) if arrived == len(ids) and arrived else None,
        "mean_time_to_goal": _num(times.mean()) if arrived else None,
        "total_path_length": float(metrics.length.sum()),
        "discomfort_frequency": (float(metrics.discomfort_steps.sum() / metrics.steps.sum())
                                 if metrics.steps.sum() else None),
        "crowdnav_collision_free": int(metrics.swept_collisions.sum()) == 0,
        "E_total": float(metrics.E.sum()),
        "efficacy_mean": (float(metrics.efficacy_sum.sum() / metrics.steps.sum())
                          if metrics.steps.sum() else None),
        "safety_violation_time": float(metrics.violation_steps.sum() * metrics.dt),
        "max_safety_violation": float(metrics.max_violation.max()) if len(ids) else 0.0,
        **({"social": run_totals(agents)} if metrics.social is not None else {}),
        "agents": agents,
    }


def task_summary(summary: dict[str, Any], tasks, kinds: list[str | None]) -> None:
    """Each agent with targets (a waypoints or random task): ``legs`` (targets reached) and
    ``leg_time_mean`` (s, from leaving one target, or the start, to reaching the next);
    each direction agent: ``along``, the way gone along its direction (m); the run's
    totals of legs."""
    for k, a in enumerate(summary["agents"]):  # once, at the end of a run
        if kinds[k] in ("waypoints", "random"):
            a["legs"] = int(tasks.legs[k])
            a["leg_time_mean"] = (float(tasks.leg_sum[k] / tasks.legs[k])
                                  if tasks.legs[k] else None)
        elif kinds[k] == "direction":
            a["along"] = float(tasks.along[k])
    legs = int(tasks.legs.sum())
    summary["legs"] = legs
    summary["leg_time_mean"] = float(tasks.leg_sum.sum() / legs) if legs else None


def check_expect(expect: dict[str, Any], summary: dict[str, Any]) -> dict[str, Any]:
    """Compare a world's ``expect`` block with a run's summary; say what failed and why."""
    checks = []

    def add(key: str, want: Any, got: Any, ok: bool) -> None:
        checks.append({"key": key, "want": want, "got": got, "ok": bool(ok)})

    if "reach_goal" in expect:
        got = summary["all_arrived"]
        add("reach_goal", expect["reach_goal"], got, got == expect["reach_goal"])
    if "collision_free" in expect:
        got = summary["collision_free"]
        add("collision_free", expect["collision_free"], got, got == expect["collision_free"])
    if "max_time" in expect:
        got = summary["time_all_arrived"]
        add("max_time", expect["max_time"], got, got is not None and got <= expect["max_time"])
    if "min_legs" in expect:
        legs = [a["legs"] for a in summary["agents"] if "legs" in a]
        got = min(legs) if legs else None
        add("min_legs", expect["min_legs"], got, got is not None and got >= expect["min_legs"])
    if "min_clearance" in expect:
        got = summary["min_clearance"]
        add("min_clearance", expect["min_clearance"], got,
            got is None or got >= expect["min_clearance"])
    return {"ok": all(c["ok"] for c in checks), "checks": checks}


def run_document(sim, ended_by: str, signum: int | None, t_end: float,
                 video: dict[str, Any] | None, wall: float) -> dict[str, Any]:
    """metrics.json of a finished run of ``sim`` (a ``sim.Simulation``); worlds with
    pedestrians among walls add ``pedestrian_wall_gap`` (their smallest gap to a wall)."""
    doc = _run_document(sim, ended_by, signum, t_end, video, wall)
    if (gap := sim.pedestrian_wall_gap) is not None:
        doc["pedestrian_wall_gap"] = gap
    return doc


def _run_document(sim, ended_by: str, signum: int | None, t_end: float,
                  video: dict[str, Any] | None, wall: float) -> dict[str, Any]:
    world = sim.world
    summary = summarize([a.id for a in world.agents], sim.metrics, sim.contacts,
                        sim.contact_kinds)
    if sim.tasks is not None:
        task_summary(summary, sim.tasks, [a.task and a.task["type"] for a in world.agents])
    return {
        "world": world.name,
        "source": world.source,
        "control": world.control,
        "dt": world.dt,
        "seed": world.seed,
        "substeps": world.substeps,
        "planners": sim.planner_groups(),
        "notes": list(world.notes),
        "steps": sim.k,
        "t_end": t_end,
        "ended_by": ended_by,
        "interrupted": ended_by == "interrupted",
        "signal": signum or None,
        "summary": summary,
        "expect": check_expect(world.expect, summary),
        "video": video,
        "wall": {"wall_time_s": wall, "steps_per_s": (sim.k + 1) / wall if wall > 0 else None},
    }
