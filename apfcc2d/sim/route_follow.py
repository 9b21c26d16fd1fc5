"""Following a route: agents with waypoints (or a visibility route) steer toward their
current point, which moves on when near or when the next point is in sight. A component
every ``Simulation`` has (``sim.routes``; without routes the planner's goal is the goal);
arrival is at the final goal.

An agent pushed off its route (through a door, by others) may find its current point
behind a wall: attraction then holds it against the wall for good. When the straight line
to the current point has crossed static geometry for ``REPLAN_AFTER`` seconds in which the
agent came no closer to that point along its route (through the point it last passed), the
agent's route is planned again from where it stands (the visibility route of
``world.routes``, at its clearance). A route agent in a standoff with people, or with
another agent that outranks it, steps back to let them pass (``standoff``)."""

from __future__ import annotations

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.capsules import TINY, closest_points
from apfcc2d.sim.capsule_table import Shapes
from apfcc2d.sim.standoff import Standoffs
from apfcc2d.world import World
from apfcc2d.world.bodies import Bodies
from apfcc2d.world.outlines import static_geometry
from apfcc2d.world.routes import visibility_route

#: seconds an agent must stay behind a wall from its current point, coming no closer to it,
#: before its route is planned again: only long enough that a sighting grazing a jamb for a
#: step or two does not count. A route's current point is in sight by construction, so an
#: agent behind a wall from it has been pushed off; waiting longer only let the attraction
#: pin it there or slide it along the wall away from the door (10 s until round 24:
#: ``door_crowd``'s unicycle slid 4 m up the wall and back)
REPLAN_AFTER = 1.0
#: getting this much closer to the current point (m) counts as progress
REPLAN_PROGRESS = 0.1
#: m: a line and a static shape whose grown boxes are farther apart than this are not
#: measured (far above the measure's rounding, so no pair that could block is skipped)
BOX_SLACK = 1e-6


class Routes:
    """The waypoint phase of ``Simulation.sense``: ``plan_goal`` is each agent's goal for
    the planner this step."""

    def __init__(self, world: World, bodies: Bodies, shapes: Shapes | None) -> None:
        """Agents with waypoints or a route steer toward their current point (the planner's
        goal); arrival is at the final goal."""
        self.n, self.goal, self.radius = bodies.n, bodies.goal, bodies.radius[: bodies.n]
        self.bodies, self.body_r, self.shapes = bodies, bodies.radius, shapes
        #: the static capsules' endpoints where they stand (set at the first placement)
        self.static_caps: tuple[np.ndarray, np.ndarray] | None = None
        self.plan_goal = self.goal
        self.has_route = np.array([len(a.path) > 0 for a in world.agents], bool)
        self.active = bool(self.has_route.any())
        if self.active:
            self._set_up(world)

    def _set_up(self, world: World) -> None:
        """The route table: points, lengths, the route still to go from each point."""
        L = max(len(a.path) for a in world.agents)
        self.route = np.repeat(self.goal[:, None, :], L, axis=1)
        for i, a in enumerate(world.agents):  # set-up only
            if a.path:
                self.route[i, : len(a.path)] = a.path
        self.route_len = np.array([max(1, len(a.path)) for a in world.agents], np.intp)
        # length of the route from each of its points to the goal
        seg = np.hypot(*np.diff(self.route, axis=1).transpose(2, 0, 1))
        self.route_rest = npf.concatenate([np.cumsum(seg[:, ::-1], axis=1)[:, ::-1],
                                          np.zeros((self.n, 1))], axis=1)
        self.route_at = np.zeros(self.n, np.intp)
        self._rows = np.arange(self.n)  # every agent's row (never written)
        self.plan_goal = self.route[:, 0].copy()
        self.waypoint_tol = self.radius + 0.5
        self.world, self._geoms = world, None
        self._boxes: dict[str, tuple[np.ndarray, ...]] | None = None  # ``_static_boxes``
        self.lost = np.zeros(self.n, np.intp)  # steps behind a wall without progress
        self.lost_best = np.full(self.n, np.inf)  # the closest to the point while behind it
        self.replan_steps = max(1, int(round(REPLAN_AFTER / world.dt)))
        self.replans = np.zeros(self.n, np.int64)
        # the next point is in sight when the line to it keeps the route's clearance
        self.sight_r = self.radius + np.array([a.clearance for a in world.agents])
        b = self.bodies
        self._static_circles = self.n + np.flatnonzero(~b.moves & ~b.is_shape[self.n:])
        person = np.zeros(len(b.radius), bool)
        person[self.n:] = [o.behavior is not None for o in world.obstacles]
        #: route agents step back from a standoff with a person or another agent
        #: (``standoff``)
        self.standoffs = (Standoffs(self.n, world.dt, person, b.radius, self.has_route)
                          if person.any() or self.n > 1 else None)

    def advance(self, pos: np.ndarray, body_pos: np.ndarray | None = None,
                body_vel: np.ndarray | None = None, pi: np.ndarray | None = None,
                pj: np.ndarray | None = None) -> None:
        """Move on to the next point when within ``waypoint_tol`` of the current one, or
        when the next one is in sight (no static capsule within the agent's radius of the
        straight line to it). Given every body's position and velocity and the neighbour
        pairs, an agent in a standoff with a person or another agent steps back
        (``standoff``)."""
        rows = self._rows
        at0 = self.route_at
        yielding = (self.standoffs.yielding.copy() if self.standoffs is not None
                    else np.zeros(self.n, bool))
        behind = None
        for k in range(2):  # at most two points per step
            more = self.has_route & (self.route_at + 1 < self.route_len)
            if not npf.count_nonzero(more):
                break
            cur = self.route[rows, self.route_at]
            to = pos - cur
            dist = np.hypot(to[:, 0], to[:, 1])
            near = dist < self.waypoint_tol
            nxt = self.route[rows, np.minimum(self.route_at + 1, self.route_len - 1)]
            seen = np.zeros(self.n, bool)
            cand = (more & ~near).nonzero()[0]
            # the first time round, the sight of the current points (``_check_sight``'s) in
            # the same search: row by row, so each row is what a search of its own gives
            far = (self.has_route & (dist > self.waypoint_tol)).nonzero()[0] if k == 0 \
                else cand[:0]
            if len(cand) or len(far):
                vis = self._in_sight(npf.concatenate([pos[cand], pos[far]]),
                                     npf.concatenate([nxt[cand], cur[far]]),
                                     npf.concatenate([self.sight_r[cand], np.zeros(len(far))]))
                seen[cand] = vis[: len(cand)]
                if k == 0:
                    behind = (far, ~vis[len(cand):])
            step = more & (near | seen) & ~yielding
            if not npf.count_nonzero(step):
                break
            self.route_at = self.route_at + step
        moved_on = self.route_at != at0
        wp = self.route[rows, self.route_at]
        e = wp - pos
        d = np.hypot(e[:, 0], e[:, 1])  # |pos - wp| too: hypot takes no sign
        if self._check_sight(pos, wp, d, behind, moved_on):  # routes replanned
            wp = self.route[rows, self.route_at]
            e = wp - pos
            d = np.hypot(e[:, 0], e[:, 1])
        # The planner's goal: toward the current point, as far away as the goal is along
        # the route (an attraction that fades near every waypoint would stall the agent
        # before each door); the goal itself once it is the current point.
        far = (d + self.route_rest[rows, self.route_at]) / np.maximum(d, 1e-9)
        last = self.route_at + 1 >= self.route_len
        self.plan_goal = npf.where((last | ~self.has_route)[:, None], wp, pos + e * far[:, None])
        if self.standoffs is not None and body_pos is not None:
            self.plan_goal = self.standoffs.aim(pos, body_pos, body_vel, pi, pj,
                                                self.plan_goal)
            # one yielding to another agent heads again for the route point it last
            # passed (the door), not for one beyond the wall beside it
            back = self.standoffs.yielding & ~yielding & (self.route_at > 0)
            self.route_at = self.route_at - back

    def _check_sight(self, pos: np.ndarray, wp: np.ndarray, d: np.ndarray,
                     behind: tuple[np.ndarray, np.ndarray] | None = None,
                     moved_on: np.ndarray | None = None) -> bool:
        """Count the steps each agent has been behind static geometry from its current
        point ``wp`` (at distance ``d``; the straight line to it crosses a wall: not an
        agent beside a door jamb, whose line only grazes it) without coming closer to it
        along its route (``_way_left``); re-plan those that have for ``replan_steps`` (True:
        some were). ``behind``:
        (agents, blocked) already searched from the points they had before ``moved_on``
        (only those who moved on are searched again)."""
        if moved_on is not None and npf.count_nonzero(moved_on):
            self.lost_best = npf.where(moved_on, np.inf, self.lost_best)  # a new point
        cand = (self.has_route & (d > self.waypoint_tol)).nonzero()[0]
        blocked = np.zeros(self.n, bool)
        if behind is not None:
            blocked[behind[0]] = behind[1]
            blocked &= ~moved_on
            cand = cand[moved_on[cand]]
        if len(cand):
            blocked[cand] = ~self._in_sight(pos[cand], wp[cand], np.zeros(len(cand)))
        if not npf.count_nonzero(blocked):  # (most steps) what the rule below leaves then
            self.lost_best = np.full(self.n, np.inf)
            self.lost = np.zeros(self.n, np.intp)
            return False
        way = self._way_left(pos, d)
        closer = way < self.lost_best - REPLAN_PROGRESS
        self.lost_best = npf.where(blocked, npf.where(closer, way, self.lost_best), np.inf)
        self.lost = npf.where(blocked & ~closer, self.lost + 1, 0)
        due = (self.lost >= self.replan_steps).nonzero()[0]
        if len(due):
            self._replan(due, pos)
        return bool(len(due))

    def _way_left(self, pos: np.ndarray, d: np.ndarray) -> np.ndarray:
        """How far each agent is from its current point along its route as it stands:
        back to the point it last passed, then on from there (``d``, the straight line,
        for one still on its first point). Progress of an agent cut off from its point is
        counted on it: the straight line's length also shrank as the point's pull slid
        the agent along the wall away from the door it must go back through
        (``door_crowd``, seed 3, noisy diff drive: 6 m down the wall before it re-planned)."""
        at = self.route_at
        prev = self.route[self._rows, np.maximum(at - 1, 0)]
        back, on = pos - prev, prev - self.route[self._rows, at]
        via = np.hypot(back[:, 0], back[:, 1]) + np.hypot(on[:, 0], on[:, 1])
        return npf.where(at > 0, via, d)

    def _replan(self, due: np.ndarray, pos: np.ndarray) -> None:
        """New visibility routes from where the agents ``due`` stand (an event, not every
        step: one shapely search per agent re-planned); an agent with no route from there
        keeps its own."""
        if self._geoms is None:
            self._geoms = static_geometry(self.world)
        for i in due:  # the few agents pushed off their routes, rarely
            a = self.world.agents[i]
            route = visibility_route(tuple(pos[i]), a.goal, self._geoms, self.world.bounds,
                                     a.radius, a.clearance)
            self.lost[i], self.lost_best[i] = 0, np.inf
            if route is None:
                continue
            self.replans[i] += 1
            k = len(route)
            if k > self.route.shape[1]:
                grow = k - self.route.shape[1]
                self.route = npf.concatenate(
                    [self.route, np.repeat(self.route[:, -1:], grow, axis=1)], axis=1)
                self.route_rest = npf.concatenate(
                    [self.route_rest, np.zeros((self.n, grow))], axis=1)
            self.route[i, :k] = route
            self.route[i, k:] = route[-1]
            seg = np.hypot(*np.diff(self.route[i, :k], axis=0).T)
            self.route_rest[i] = 0.0
            self.route_rest[i, :k] = npf.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
            self.route_len[i], self.route_at[i] = k, 0

    def _in_sight(self, p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        """The straight line p -> q keeps r (the agent's radius + its route clearance) from
        every static capsule and static circle. Only the (line, shape) pairs whose boxes,
        grown by both radii, come within ``BOX_SLACK`` of each other are measured: any
        other pair is farther apart than that, so its measure could not block."""
        blocked = np.zeros(len(p), bool)
        if self._boxes is None:
            self._boxes = self._static_boxes()
        rr = r[:, None]
        lo, hi = np.minimum(p, q) - rr, np.maximum(p, q) + rr
        (lx, ly), (hx, hy) = lo.T[:, :, None], hi.T[:, :, None]
        for kind, (slo, shi, idx, srad) in self._boxes.items():
            # both axes (.all(axis=2)'s), each a row of the boxes' transposed corners
            near = (lx <= shi[0]) & (hx >= slo[0]) & (ly <= shi[1]) & (hy >= slo[1])
            ii, jj = np.nonzero(near)
            if not len(ii):
                continue
            cc = idx[jj]
            if kind == "caps":
                a, b = self.static_caps
                d = _segment_distance(p[ii], q[ii], a[cc], b[cc]) - srad[jj] - r[ii]
            else:
                _, _, d = closest_points(self.bodies.start[cc], p[ii], q[ii])
                d = d - srad[jj] - r[ii]
            blocked[ii[d <= 0.0]] = True
        return ~blocked

    def _static_boxes(self) -> dict[str, tuple[np.ndarray, ...]]:
        """The bounding boxes (low, high corners, grown by the radius and BOX_SLACK; each
        (2, k): a row per axis) of the static capsules and static circles, with their rows
        and radii; they never move."""
        out = {}
        sh = self.shapes
        if sh is not None and sh.static.any():
            caps = np.flatnonzero(sh.static)
            a, b = self.static_caps[0][caps], self.static_caps[1][caps]
            rad = sh.radius[caps][:, None]
            out["caps"] = (np.minimum(a, b) - rad, np.maximum(a, b) + rad, caps)
        circ = self._static_circles
        if len(circ):
            c, rad = self.bodies.start[circ], self.body_r[circ][:, None]
            out["circles"] = (c - rad, c + rad, circ)
        # with ``BOX_SLACK`` on, once: the same sums every test made
        return {k: (np.ascontiguousarray((lo - BOX_SLACK).T),
                    np.ascontiguousarray((hi + BOX_SLACK).T), idx,
                    (sh.radius if k == "caps" else self.body_r)[idx])
                for k, (lo, hi, idx) in out.items()}


def _segment_distance(p0: np.ndarray, p1: np.ndarray, a: np.ndarray, b: np.ndarray
                      ) -> np.ndarray:
    """``capsules.segment_distance``'s bits in fewer numpy calls (the sight test runs
    every step): its four cross products are those of the rows its ``closest_points``
    call measures (segment direction, point less segment start, block by block), so they
    are taken in one pass over those stacked rows, and ``closest_points``' own operations
    follow on the same differences."""
    p, st, en = (npf.concatenate(x) for x in ([p0, p1, a, b], [a, a, p0, p0], [b, b, p1, p1]))
    ab, pa = en - st, p - st
    d = (ab[:, 0] * pa[:, 1] - ab[:, 1] * pa[:, 0]).reshape(4, -1)
    crosses = (d[0] * d[1] < 0) & (d[2] * d[3] < 0)
    L2 = np.einsum("ij,ij->i", ab, ab)  # closest_points from here, operation by operation
    t = np.clip(np.einsum("ij,ij->i", pa, ab) / np.maximum(L2, TINY), 0.0, 1.0)
    t = npf.where(L2 > 0, t, 0.0)
    e = p - (st + t[:, None] * ab)
    dist = np.hypot(e[:, 0], e[:, 1])
    return npf.where(crosses, 0.0, dist.reshape(4, -1).min(axis=0))
