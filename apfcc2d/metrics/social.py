"""Social-navigation measures, accumulated step by step from arrays (docs/social-metrics.md).

Each is defined as the benchmark that reports it defines it in its code:

- **Proxemic zones** (HuNavSim, robotics-upo/hunav_sim,
  ``hunav_evaluator/hunav_evaluator/hunav_metrics.py``, ``space_intrusions`` and
  ``indicator_function``): each step the robot is in the zone of its *closest* person by
  *surface* distance (centre distance minus both radii, clipped at 0): intimate < 0.45 m,
  personal [0.45, 1.2), social [1.2, 3.6). HuNavSim reports the share of steps; here the
  time (s, steps x dt) and the share.
- **Intrusion time ratio and social distance** (CrowdNav++, Shuijing725/
  CrowdNav_Prediction_AttnGraph, ``crowd_sim/envs/crowd_sim_var_num.py``, ``calc_reward``
  with ``danger_zone='future'`` and ``calc_human_future_traj('truth')``, counted in
  ``rl/evaluation.py``): a step is an intrusion when the robot's position is within
  robot radius + 0.3 m (``config.humans.radius``, whatever the person's own radius) of
  where a person it sees (surface gap within its sensor range) truly is in any of the next
  5 steps of 0.25 s (1.25 s); ITR = intrusion steps / steps; SD = the smallest of those
  centre distances, averaged over intrusion steps. Our future is the recorded one: each step
  is judged ``horizon`` seconds later (the last steps of a run with the future it had).
- **Path irregularity** (SocNavBench, CMU-TBD/SocNavBench, ``metrics/cost_functions.py``,
  ``path_irregularity``): the mean over steps of the angle between the robot's heading and
  the ray to its goal (rad). SocNavBench's docstring and paper define it so; its code takes
  the angle between the ray and the robot's *position vector*, which we take to be a slip.
- **Path efficiency** (SEAN 2.0; SocNavBench's ``path_length_ratio`` is its inverse): the
  straight-line distance from start to goal over the path length travelled up to arrival
  (1 = straight; None for an agent that did not arrive).
- **Time not moving** (HuNavSim, ``time_not_moving``): time with linear speed < 0.01 m/s and
  turn rate < 0.02 rad/s.
- **Deadlock** (navground's and issue 22's: no progress for a set time while not arrived):
  time spent in one (RunMetrics' ``stuck_window`` / ``stuck_progress``), and whether any.

Everything counts the steps of an agent up to its arrival (as path length does). "Person":
an obstacle with a ``behavior`` (a pedestrian), as CrowdNav++ counts its humans. In a
periodic world every distance is taken to the nearest image across the seam.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.torus import Torus

ZONES = (("intimate", 0.0, 0.45), ("personal", 0.45, 1.2), ("social", 1.2, 3.6))  # HuNavSim
ZONE_LO, ZONE_HI = (np.array([[z[k]] for z in ZONES]) for k in (1, 2))  # (zones, 1), read only
ITR_MARGIN = 0.3  # m: CrowdNav++'s config.humans.radius, added to the robot's radius
ITR_HORIZON = 1.25  # s: CrowdNav++'s predict_steps (5) x time_step (0.25)
DENSE_CELLS = 20_000  # rows x rows up to which a dense distance matrix is the cheapest
STILL_SPEED, STILL_TURN = 0.01, 0.02  # HuNavSim's time_not_moving thresholds (m/s, rad/s)


def _pairs(a: np.ndarray, b: np.ndarray, reach: float, torus: Torus | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """(row of a, row of b) pairs with centres within reach, in a fixed order (a dense
    matrix for few rows, k-d trees for many: the same pairs; on a torus by the nearest
    image, dense in blocks of rows)."""
    if not len(a) or not len(b):
        z = np.zeros(0, np.intp)
        return z, z.copy()
    if torus is not None:
        rows = max(1, DENSE_CELLS // len(b))
        parts = [_dense(a[lo:lo + rows], b, reach, torus, lo)  # memory blocks, not agents
                 for lo in range(0, len(a), rows)]
        return npf.concatenate([i for i, _ in parts]), npf.concatenate([j for _, j in parts])
    if len(a) * len(b) <= DENSE_CELLS and np.isfinite(a).all() and np.isfinite(b).all():
        return _dense(a, b, reach)
    from scipy.spatial import cKDTree  # scipy loads when first needed (start-up)

    sdm = cKDTree(a).sparse_distance_matrix(cKDTree(b), reach, output_type="ndarray")
    i, j = sdm["i"].astype(np.intp), sdm["j"].astype(np.intp)
    order = np.lexsort((j, i))
    return i[order], j[order]


def _dense(a: np.ndarray, b: np.ndarray, reach: float, torus: Torus | None = None,
           first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``_pairs`` by a dense distance matrix (rows of a numbered from ``first``)."""
    d = a[:, None, :] - b[None, :, :]
    if torus is not None:
        d = torus.image(d)
    i, j = np.nonzero(d[..., 0] ** 2 + d[..., 1] ** 2 <= reach * reach)  # cKDTree's cut-off
    return (i + first).astype(np.intp), j.astype(np.intp)


def _gap(torus: Torus | None, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Centre distances a - b row by row (nearest image on a torus)."""
    d = a - b if torus is None else torus.image(a - b)
    return np.hypot(d[:, 0], d[:, 1])


class SocialMetrics:
    """Per-agent social accumulators for one run: n agents, persons at body rows ``persons``."""

    def __init__(self, n: int, dt: float, radius: np.ndarray, persons: np.ndarray,
                 person_radius: np.ndarray, sense_range: np.ndarray | None = None,
                 start: np.ndarray | None = None, goal: np.ndarray | None = None,
                 torus: Torus | None = None) -> None:
        self.n, self.dt, self.torus = n, float(dt), torus
        self.radius = np.asarray(radius, float)
        self.persons = np.asarray(persons, np.intp)
        self.person_radius = np.asarray(person_radius, float)
        self.range = np.full(n, np.inf) if sense_range is None else np.asarray(sense_range, float)
        self.straight = (np.full(n, np.nan) if start is None or goal is None
                         else _gap(torus, np.asarray(goal, float), np.asarray(start, float)))
        self.zone_steps = np.zeros((len(ZONES), n), np.int64)
        self.steps = np.zeros(n, np.int64)
        self.intrusions = np.zeros(n, np.int64)
        self.intrusion_dist = np.zeros(n)
        self.irregularity = np.zeros(n)
        self.not_moving = np.zeros(n, np.int64)
        self.deadlock_steps = np.zeros(n, np.int64)
        self.k_future = max(1, int(round(ITR_HORIZON / self.dt)))
        self._zone_reach = (ZONES[-1][2] + float(self.radius.max(initial=0.0))
                            + float(self.person_radius.max(initial=0.0)))
        # the last k steps, not yet judged: (agents' positions, persons' positions, going)
        self._past: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.finished = False
        self._last_terms: tuple | None = None  # ``_terms``' last key and answer

    def update(self, pos: np.ndarray, vel: np.ndarray, heading: np.ndarray, omega: np.ndarray,
               goal: np.ndarray, person_pos: np.ndarray, going: np.ndarray,
               stalled: np.ndarray, kernel=None) -> None:
        """One step: the agents' state (n rows), the persons' positions (p rows), which agents
        count this step (not arrived before it) and which are in a deadlock now;
        ``kernel``: ``records_kernel.social_terms`` for the sums but the zones (the same
        bits)."""
        if npf.count_nonzero(going):  # else each sum adds 0 (a step's intrusions: masked)
            self._count(pos, vel, heading, omega, goal, person_pos, going, stalled, kernel)
        # intrusions are judged once the future they look at has been recorded (CrowdNav++);
        # without persons there is none to judge
        if len(person_pos):
            self._past.append((pos.copy(), person_pos.copy(), going.copy()))
        if len(self._past) > self.k_future:
            self._intrusion(self._past[0], [p for _, p, _ in self._past[1:]])
            self._past.pop(0)

    def _count(self, pos: np.ndarray, vel: np.ndarray, heading: np.ndarray,
               omega: np.ndarray, goal: np.ndarray, person_pos: np.ndarray,
               going: np.ndarray, stalled: np.ndarray, kernel=None) -> None:
        """``update``'s per-step sums (steps, zones, irregularity, standing, deadlock)."""
        g = going.astype(np.int64)
        if len(person_pos):
            self._zones(pos, person_pos, g)
        # path irregularity: heading against the ray to the goal (SocNavBench)
        ray = goal - pos if self.torus is None else self.torus.image(goal - pos)
        to_goal = np.arctan2(ray[:, 1], ray[:, 0])
        if kernel is not None:
            c, f = np.ascontiguousarray, float
            kernel(c(going, bool), to_goal, c(heading, f), c(vel, f), c(omega, f),
                   c(stalled, bool), STILL_SPEED, STILL_TURN, self.steps, self.irregularity,
                   self.not_moving, self.deadlock_steps)
            return
        self.steps += g
        ang, standing = self._terms(to_goal, heading, vel, omega)
        np.add(self.irregularity, ang, out=self.irregularity, where=going)  # >= 0 sums
        self.not_moving += g * standing
        self.deadlock_steps += g * stalled

    def _terms(self, to_goal: np.ndarray, heading: np.ndarray, vel: np.ndarray,
               omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each agent's heading off the ray to its goal, and whether it stands (neither
        moving nor turning): the last step's again for the same inputs, bit for bit (one
        standing still repeats them)."""
        key = to_goal.tobytes() + heading.tobytes() + vel.tobytes() + omega.tobytes()
        if self._last_terms is None or self._last_terms[0] != key:
            ang = np.abs((to_goal - heading + np.pi) % (2 * np.pi) - np.pi)
            speed = np.hypot(vel[:, 0], vel[:, 1])
            self._last_terms = (key, ang, (speed < STILL_SPEED) & (np.abs(omega) < STILL_TURN))
        return self._last_terms[1], self._last_terms[2]

    def _zones(self, pos: np.ndarray, person_pos: np.ndarray, g: np.ndarray) -> None:
        """Proxemic zones by the surface gap to the closest person (HuNavSim)."""
        pr = self.person_radius
        i, j = _pairs(pos, person_pos, self._zone_reach, self.torus)
        if len(i):  # with no person within reach every gap is inf: in no zone
            gap = np.full(self.n, np.inf)
            d = _gap(self.torus, pos[i], person_pos[j]) - self.radius[i] - pr[j]
            np.minimum.at(gap, i, np.maximum(d, 0.0))
            self.zone_steps += g * ((gap >= ZONE_LO) & (gap < ZONE_HI))  # every zone at once

    def _intrusion(self, then: tuple[np.ndarray, np.ndarray, np.ndarray],
                   future: list[np.ndarray]) -> None:
        q, seen_at, going = then
        if not len(future) or not len(seen_at):
            return
        zone = self.radius + ITR_MARGIN
        best = np.full(self.n, np.inf)
        p = len(seen_at)
        every = npf.concatenate(future)  # the next k steps' persons, one after another
        if self._dense_at_once(len(q), p, every):
            # the pairs _pairs finds step by step (the same dense cut-off), in one matrix
            i, jj = _dense(q, every, float(zone.max()), self.torus)
            self._hits(best, q, seen_at, every[jj], i, jj % p, zone)
        else:
            for fut in future:  # the next k steps (five in CrowdNav++), not over agents
                i, j = _pairs(q, fut, float(zone.max()), self.torus)
                self._hits(best, q, seen_at, fut[j], i, j, zone)
        hit = going & np.isfinite(best)
        self.intrusions += hit
        self.intrusion_dist += npf.where(hit, best, 0.0)

    def _dense_at_once(self, n: int, p: int, every: np.ndarray) -> bool:
        """Whether ``_pairs`` takes each future step densely (so all of them can go in one
        matrix, of a bounded size)."""
        if len(every) * n > 10 * DENSE_CELLS:
            return False
        return self.torus is not None or (n * p <= DENSE_CELLS and np.isfinite(every).all())

    def _hits(self, best: np.ndarray, q: np.ndarray, seen_at: np.ndarray, there: np.ndarray,
              i: np.ndarray, j: np.ndarray, zone: np.ndarray) -> None:
        """Pairs (agent i, person j, the person then at ``there``): the least centre
        distance of each agent's intrusions into ``best``."""
        d = _gap(self.torus, q[i], there)
        gap_then = _gap(self.torus, q[i], seen_at[j]) - self.radius[i] - self.person_radius[j]
        hit = (d < zone[i]) & (gap_then <= self.range[i])
        np.minimum.at(best, i[hit], d[hit])

    def finish(self) -> None:
        """Judge the last steps with the future they had (once, at the end of a run)."""
        if self.finished:
            return
        self.finished = True
        while self._past:
            then = self._past.pop(0)
            self._intrusion(then, [p for _, p, _ in self._past])

    def agent(self, k: int, length: float, arrived: bool) -> dict[str, Any]:
        """The per-agent numbers of metrics.json."""
        self.finish()
        steps = int(self.steps[k])
        out: dict[str, Any] = {}
        for z, (name, _, _) in enumerate(ZONES):
            out[f"{name}_time"] = float(self.zone_steps[z, k] * self.dt)
            out[f"{name}_share"] = float(self.zone_steps[z, k] / steps) if steps else None
        out["intrusion_steps"] = int(self.intrusions[k])
        out["intrusion_time_ratio"] = float(self.intrusions[k] / steps) if steps else None
        out["social_distance"] = (float(self.intrusion_dist[k] / self.intrusions[k])
                                  if self.intrusions[k] else None)
        out["path_irregularity"] = float(self.irregularity[k] / steps) if steps else None
        straight = self.straight[k]
        out["path_efficiency"] = (float(straight / length) if arrived and length > 0
                                  and np.isfinite(straight) else None)
        out["time_not_moving"] = float(self.not_moving[k] * self.dt)
        out["deadlock_time"] = float(self.deadlock_steps[k] * self.dt)
        out["deadlock"] = bool(self.deadlock_steps[k] > 0)
        return out


def run_totals(agents: list[dict[str, Any]]) -> dict[str, Any]:
    """The per-run social numbers: times summed, ITR the agents' mean, SD over all their
    intrusion steps, path irregularity and efficiency the agents' means."""
    if not agents:
        return {}
    out: dict[str, Any] = {}
    for name, _, _ in ZONES:
        out[f"{name}_time"] = float(sum(a[f"{name}_time"] for a in agents))
    itr = [a["intrusion_time_ratio"] for a in agents if a["intrusion_time_ratio"] is not None]
    out["intrusion_steps"] = int(sum(a["intrusion_steps"] for a in agents))
    out["intrusion_time_ratio"] = float(np.mean(itr)) if itr else None
    sd = [(a["social_distance"], a["intrusion_steps"]) for a in agents
          if a["social_distance"] is not None]
    out["social_distance"] = (float(sum(d * c for d, c in sd) / sum(c for _, c in sd))
                              if sd else None)
    for key in ("path_irregularity", "path_efficiency"):
        xs = [a[key] for a in agents if a[key] is not None]
        out[key] = float(np.mean(xs)) if xs else None
    out["time_not_moving"] = float(sum(a["time_not_moving"] for a in agents))
    out["deadlocks"] = int(sum(a["deadlock"] for a in agents))
    return out
