"""Breaking standoffs: a robot that has made no progress for a while with a person (nearly)
standing just ahead of it (both waiting for the other, e.g. in a doorway or at a lift door
with people stepping out) steps back for a moment to let them pass, then goes on.

Two agents each just ahead of the other, neither coming closer to its goal for as long, are
a standoff between robots (two route robots in a one-body-wide door): exactly one yields,
the one of lower priority, and the other keeps its place. Priority is the distance still to
go along the route, the farther first: the heuristic of prioritised multi-robot planning
(van den Berg and Overmars, IROS 2005), since the robot with most still to go is the one
whose delay lengthens the makespan. Ties go to the lower index. Only a route agent yields,
so one facing a goal-only agent yields whatever its priority. The one that yields steps
back and to its right (``YIELD_ASIDE``): straight back it would wait on the other's way out
of the door, and the standoff would start again a step later."""

from __future__ import annotations

import numpy as np

from apfcc2d import npfast as npf

#: below this speed (m/s) a person waits (creeping toward a blocked door included)
PERSON_WAITS = 0.1
#: seconds a robot must come no closer to its goal, with a waiting person ahead of it,
#: before it steps back
STANDOFF_AFTER = 3.0
#: coming this much closer to its goal (m) is progress
PROGRESS = 0.1
#: seconds the robot goes for its retreat point before it heads on again
RETREAT_FOR = 4.0
#: how far back (m) the retreat point lies, away from where the robot was heading
RETREAT_DIST = 1.0
#: how far (m) to its right a robot yielding to another robot steps, beside the step back:
#: straight back is where the other comes through the door, and waiting there blocks it
YIELD_ASIDE = 1.0
#: a person counts as ahead within this surface gap (m) and 60 degrees of the heading
AHEAD_GAP = 0.6
AHEAD_COS = 0.5


class Standoffs:
    """Per agent: how long it has faced a waiting person without progress, and its
    retreat."""

    def __init__(self, n: int, dt: float, person: np.ndarray, radius: np.ndarray,
                 eligible: np.ndarray) -> None:
        self.n, self.person, self.radius, self.eligible = n, person, radius, eligible
        self.any_person = bool(np.any(person))
        self.after = max(1, int(round(STANDOFF_AFTER / dt)))
        self.hold = max(1, int(round(RETREAT_FOR / dt)))
        self.stood = np.zeros(n, np.intp)  # steps facing a waiting person, no progress
        self.best = np.full(n, np.inf)  # the closest to the goal meanwhile
        self.left = np.zeros(n, np.intp)  # steps of retreat left
        self.back = np.zeros((n, 2))
        self.retreats = np.zeros(n, np.int64)
        # the same for a standoff with another agent
        self.stood_r = np.zeros(n, np.intp)
        self.best_r = np.full(n, np.inf)
        #: how many of ``retreats`` were yielding to another agent
        self.yields = np.zeros(n, np.int64)
        #: agents stepping back for another agent (their route waits: ``Routes``)
        self.yielding = np.zeros(n, bool)
        #: set False to switch the agent-agent rule off (tests)
        self.between_agents = True

    def aim(self, q: np.ndarray, pos: np.ndarray, vel: np.ndarray, pi: np.ndarray,
            pj: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The planner's goal for each agent this step: ``goal``, or its retreat point."""
        e = goal - q
        gd = np.hypot(e[:, 0], e[:, 1])
        e = e / np.maximum(gd, 1e-9)[:, None]
        d = pos[pj] - q[pi]
        dist = np.hypot(d[:, 0], d[:, 1])
        # without persons no one faces a waiting one: ``best`` and ``stood`` stay as they
        # start (inf, 0), which is what the test below would leave them
        start = (self._person_standoffs(q, vel, d, dist, pi, pj, e, gd) if self.any_person
                 else np.zeros(self.n, bool))
        yields = (self._robot_standoffs(q, d, dist, pi, pj, e, gd, start)
                  if self.between_agents else np.zeros(self.n, bool))
        start |= yields
        if npf.count_nonzero(start):
            aside = YIELD_ASIDE * yields[:, None] * np.stack([e[:, 1], -e[:, 0]], axis=1)
            self.back[start] = (q - RETREAT_DIST * e + aside)[start]
            self.left[start] = self.hold
            self.stood[start] = 0
            self.retreats += start
        going = self.left > 0
        self.left = np.maximum(self.left - 1, 0)
        self.yielding &= self.left > 0
        return npf.where(going[:, None], self.back, goal)

    def _person_standoffs(self, q: np.ndarray, vel: np.ndarray, d: np.ndarray,
                          dist: np.ndarray, pi: np.ndarray, pj: np.ndarray, e: np.ndarray,
                          gd: np.ndarray) -> np.ndarray:
        """The agents that have faced a waiting person ahead, without progress, for
        ``after`` steps (arrays over the pairs)."""
        waits = self.person[pj] & (np.hypot(vel[pj, 0], vel[pj, 1]) < PERSON_WAITS)
        ahead = (waits & (dist - self.radius[pi] - self.radius[pj] < AHEAD_GAP)
                 & ((d * e[pi]).sum(1) > AHEAD_COS * dist))
        faced = np.zeros(self.n, bool)
        faced[pi[ahead]] = True
        faced &= self.eligible & (self.left == 0)
        closer = gd < self.best - PROGRESS
        self.best = npf.where(faced, npf.where(closer, gd, self.best), np.inf)
        self.stood = npf.where(faced & ~closer, self.stood + 1, 0)
        return self.stood >= self.after

    def _robot_standoffs(self, q: np.ndarray, d: np.ndarray, dist: np.ndarray,
                         pi: np.ndarray, pj: np.ndarray, e: np.ndarray,
                         gd: np.ndarray, person_start: np.ndarray) -> np.ndarray:
        """The agents that yield this step: in each pair of agents facing each other (each
        ahead of the other) and both stuck for ``after`` steps, the one of lower priority
        (see the module's docstring). Arrays over the pairs."""
        n = self.n
        a = np.flatnonzero(pj < n)
        # the agent pairs within the gap first (most steps none: the rest is all False)
        a = a[dist[a] - self.radius[pi[a]] - self.radius[pj[a]] < AHEAD_GAP]
        if not len(a):
            return self._none_faced()
        i, j, d, dist = pi[a], pj[a], d[a], dist[a]
        free = self.left == 0
        mutual = (free[i] & free[j] & (i != j)
                  & ((d * e[i]).sum(1) > AHEAD_COS * dist)
                  & ((-d * e[j]).sum(1) > AHEAD_COS * dist))
        if not npf.count_nonzero(mutual):
            return self._none_faced()
        faced = np.zeros(n, bool)
        faced[i[mutual]] = True
        faced[j[mutual]] = True
        closer = gd < self.best_r - PROGRESS
        self.best_r = npf.where(faced, npf.where(closer, gd, self.best_r), np.inf)
        self.stood_r = npf.where(faced & ~closer, self.stood_r + 1, 0)
        stuck = self.stood_r >= self.after
        k = mutual & stuck[i] & stuck[j]
        i, j = i[k], j[k]
        # i yields when it is a route agent and j is not, or both are and i ranks lower
        lower = (gd[i] < gd[j]) | ((gd[i] == gd[j]) & (i > j))
        el = self.eligible
        yi = el[i] & (~el[j] | lower)
        yj = el[j] & (~el[i] | ~lower)
        out = np.zeros(n, bool)
        out[i[yi]] = True
        out[j[yj]] = True
        out &= ~person_start
        if npf.count_nonzero(out):
            self.stood_r[out] = 0
            self.yields += out
            self.yielding |= out
        return out

    def _none_faced(self) -> np.ndarray:
        """No pair of agents faces each other (most steps): what the full rule leaves."""
        self.best_r = np.full(self.n, np.inf)
        self.stood_r = np.zeros(self.n, np.intp)
        return np.zeros(self.n, bool)
