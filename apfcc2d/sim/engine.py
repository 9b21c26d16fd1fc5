"""The one module that touches pymunk: bodies, contacts, batch state I/O, control modes.

Agents are dynamic circles (infinite moment: they slide, never spin), obstacles kinematic
circles whose velocity the motion model sets every step, bounds static walls. Polygons
(split into convex parts) and polylines (segments, radius = half the thickness) are
kinematic bodies when they move or turn (the angular velocity is set once: a kinematic
body keeps it), static bodies otherwise. Every moving body's state goes in and out through
``pymunk.batch`` in one call each way; static bodies are not in the batch.

Periodic worlds (``periodic``, as navground's lattice): every body has one ghost per lattice
shift (1 for a torus in one axis, 3 in both), a kinematic circle that follows it at the
image nearest the seam it is closest to (``Torus.ghost_sign``). Ghosts touch real bodies
only (a shape filter), so a body near one seam collides with the images of bodies near the
other; each agent takes its ghost partner as immovable, which is what a pair of agents
does on each other's ghosts. Contacts with ghosts count as with their owner, a pair of
agents once. After every step, bodies that left the interval are put back at its other end.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb

from apfcc2d import npfast as npf
from apfcc2d.planners.torus import Torus
from apfcc2d.sim import kinematics as km
from apfcc2d.world import World
from apfcc2d.world.bodies import Bodies

AGENT, OBSTACLE, WALL = 1, 2, 3
GHOST_AGENT, GHOST_OBSTACLE = 4, 5  # images of bodies across a periodic seam
_GHOST_FILTER = pymunk.ShapeFilter(categories=0b10, mask=0b01)  # ghosts meet real shapes only
_READ = pb.BodyFields.BODY_ID | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_WRITE_VF = pb.BodyFields.VELOCITY | pb.BodyFields.FORCE
_WRITE_F = pb.BodyFields.FORCE
_WRITE_P = pb.BodyFields.POSITION
_ARB = (pb.ArbiterFields.BODY_A_ID | pb.ArbiterFields.BODY_B_ID | pb.ArbiterFields.NORMAL
        | pb.ArbiterFields.CONTACT_COUNT)


class Engine:
    """A pymunk space built from a world; bodies are ordered agents first, then obstacles."""

    def __init__(self, world: World, bodies: Bodies | None = None,
                 layers: np.ndarray | None = None) -> None:
        """``layers`` (m,) int in 0..31, optional: bodies collide only with bodies of their
        own layer and with the bounds (the copies of a batch share one space this way)."""
        self.world = world
        self._layers = layers
        bodies = bodies if bodies is not None else Bodies.of(world)
        self.n = len(world.agents)
        self.k = len(world.obstacles)
        self.m = self.n + self.k
        self.dt = world.dt
        self.substeps = world.substeps
        self.control = world.control
        self.space = pymunk.Space()
        self.space.iterations = 20
        # A spatial hash, not chipmunk's default bounding-box tree: measured here, a step of
        # 5000 circles takes 0.55 ms with it and 37 ms with the tree.
        circ = bodies.radius[np.array(bodies.shapes) == "circle"]
        cell = 2.0 * float(np.sort(circ)[len(circ) // 2])
        self.space.use_spatial_hash(cell, max(1000, 10 * bodies.m))
        self._bodies: list[pymunk.Body] = []  # strong references: shapes keep weak ones
        self._rows: list[int] = []  # the body row of each of _bodies (those in the batch)
        self._static: list[pymunk.Body] = []
        self._static_rows: list[int] = []
        self._turning: list[tuple[int, pymunk.Body]] = []
        self._index: dict[pymunk.Shape, int] = {}
        self.angle0 = np.zeros(self.m)
        self.torus = Torus.of(world.periodic)
        self._add_bodies(bodies)
        self._ghost_shift = np.zeros((0, 2))
        if self.torus is not None:
            self._add_ghosts(bodies)
        self._M = len(self._rows) + len(self._static)  # rows: bodies, then their ghosts
        if world.bounds is not None:
            self._add_walls(world.bounds)
        self.mass, self.max_speed, self.max_force = (bodies.mass, bodies.max_speed,
                                                     bodies.max_force)
        #: holonomic agents' |dv/dt| limit (m/s^2; inf: none); steered ones' is the drive's
        self.max_accel = np.array([np.inf if a.max_acceleration is None else
                                   a.max_acceleration for a in world.agents], float)
        self.max_accel[[a.kinematics is not None and a.kinematics["type"] != "holonomic"
                        for a in world.agents]] = np.inf
        self._accel_limited = bool(np.isfinite(self.max_accel).any())
        #: contact begin events per agent, and per kind of partner
        self.contacts = np.zeros(self.n, np.int64)
        self.contact_kinds = {"agent": 0, "obstacle": 0, "wall": 0}
        for other, kind in ((AGENT, "agent"), (OBSTACLE, "obstacle"), (WALL, "wall")):
            self.space.on_collision(AGENT, other, begin=self._begin, data=kind)
        for other, kind in ((GHOST_AGENT, "agent"), (GHOST_OBSTACLE, "obstacle")):
            self.space.on_collision(AGENT, other, begin=self._begin_ghost, data=kind)
        self._batch_buffers()
        self._lo, self._hi = self._agent_box(bodies.radius[: self.n])
        self.drive = None  # kinematic models (``kinematics``): None when all are holonomic
        if any(a.kinematics is not None and a.kinematics["type"] != "holonomic"
               for a in world.agents):
            self._init_drive(bodies)
        self.read()

    def _agent_box(self, r: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(n, 2) lowest and highest centre of each agent inside the bounds (None without
        bounds; unbounded along a periodic axis, which has no walls)."""
        if self.world.bounds is None:
            return None, None
        lo = np.array(self.world.bounds[0]) + r[:, None]
        hi = np.array(self.world.bounds[1]) - r[:, None]
        if self.torus is not None:
            lo = npf.where(self.torus.axes, -np.inf, lo)
            hi = npf.where(self.torus.axes, np.inf, hi)
        return lo, hi

    def _add_bodies(self, bodies: Bodies) -> None:
        """Agents as dynamic circles that never spin, obstacles as kinematic circles."""
        obstacles = self.world.obstacles
        for k in range(bodies.m):  # set-up only
            if k >= self.n and obstacles[k - self.n].shape != "circle":
                self._add_shape(k, obstacles[k - self.n])
                continue
            if k < self.n:
                b = pymunk.Body(float(bodies.mass[k]), float("inf"))
            else:
                b = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            b.position = tuple(bodies.start[k])
            self._add(b, float(bodies.radius[k]), AGENT if k < self.n else OBSTACLE)

    def _add_shape(self, row: int, o) -> None:
        """A polygon (convex parts) or polyline (segments) on its own body."""
        kind = pymunk.Body.KINEMATIC if o.moves else pymunk.Body.STATIC
        b = pymunk.Body(body_type=kind)
        b.position = tuple(o.position)
        b.angle = float(o.angle)
        self.angle0[row] = o.angle
        if o.angular_velocity:
            b.angular_velocity = float(o.angular_velocity)
            self._turning.append((row, b))
        r = float(o.radius or 0.0)
        if o.shape == "polygon":
            shapes = [pymunk.Poly(b, part, radius=r) for part in convex_parts(o.vertices)]
        else:
            pts = list(o.points)
            shapes = [pymunk.Segment(b, p, q, r) for p, q in zip(pts, pts[1:], strict=False)
                      if p != q]
        for sh in shapes:
            sh.collision_type = OBSTACLE
            sh.friction = sh.elasticity = 0.0
            self._index[sh] = row
        self.space.add(b, *shapes)
        if o.moves:
            self._rows.append(row)
            self._bodies.append(b)
        else:
            self._static.append(b)
            self._static_rows.append(row)

    def angles(self) -> np.ndarray:
        """The angle of every body now (turning shapes read from pymunk; the rest fixed)."""
        out = self.angle0.copy()
        for row, b in self._turning:
            out[row] = b.angle
        return out

    def _add_ghosts(self, bodies: Bodies) -> None:
        """One kinematic image of every body per lattice shift, after all bodies (rows
        m + k m + j: shift k of body j), placed by ``_sync_ghosts``."""
        shifts = self.torus.shifts()
        for k in range(len(shifts)):  # set-up only
            for j in range(self.m):
                b = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
                b.position = tuple(bodies.start[j] + shifts[k])
                shape = pymunk.Circle(b, float(bodies.radius[j]))
                shape.collision_type = GHOST_AGENT if j < self.n else GHOST_OBSTACLE
                shape.friction = shape.elasticity = 0.0
                shape.filter = _GHOST_FILTER
                self.space.add(b, shape)
                self._index[shape] = j
                self._rows.append(self.m * (k + 1) + j)
                self._bodies.append(b)
        self._ghost_shift = np.repeat(shifts, self.m, axis=0)

    def _extend(self, a: np.ndarray) -> np.ndarray:
        """Rows of every body (m, 2) with their ghosts' rows after them."""
        g = len(self._ghost_shift) // max(self.m, 1)
        return a if not g else npf.concatenate([a, np.tile(a, (g, 1))])

    def _sync_ghosts(self) -> None:
        """Bodies that left the periodic interval wrapped back into it, and every ghost at
        its body's image toward the nearer seam (one batch write of positions)."""
        real = self.torus.wrap(self.pos[: self.m])
        self.pos[: self.m] = real
        sign = np.tile(self.torus.ghost_sign(real), (len(self._ghost_shift) // self.m, 1))
        self.pos[self.m :] = self._extend(real)[self.m :] + self._ghost_shift * sign
        self._wp[self._perm] = self.pos[self._dyn]
        pb.set_space_bodies(self.space, _WRITE_P, self._bp)

    def _add_walls(self, bounds) -> None:
        (x0, y0), (x1, y1) = bounds
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        sides = list(zip(corners, corners[1:] + corners[:1], strict=True))
        if self.torus is not None:  # no wall on a seam; walls along a seam's axis outrun it
            (px, py), (lx, ly) = self.torus.axes, self.torus.period
            sides = [((x0 - lx, y0), (x1 + lx, y0)), ((x1, y0 - ly), (x1, y1 + ly)),
                     ((x1 + lx, y1), (x0 - lx, y1)), ((x0, y1 + ly), (x0, y0 - ly))]
            sides = [s for k, s in enumerate(sides) if not (py if k % 2 == 0 else px)]
        for p, q in sides:
            seg = pymunk.Segment(self.space.static_body, p, q, 0.0)
            seg.collision_type = WALL
            seg.friction = seg.elasticity = 0.0
            self.space.add(seg)

    def _batch_buffers(self) -> None:
        """pymunk.batch buffers for reading and writing every body, allocated once. A write
        visits every body of the space, static ones too, so the write buffers hold a row
        for each (static rows keep zero velocity and their own position: a shorter buffer
        would hand them whatever memory lies past its end)."""
        self._rbuf = pb.Buffer()
        ids = np.array([b.id for b in self._bodies], dtype=np.uint64)
        mb = len(self._bodies)
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, self._rbuf)
        native = len(np.frombuffer(self._rbuf.int_buf(), dtype=np.uint64))
        self._order_ids = ids
        self._perm = np.arange(mb)
        #: body rows in the batch (all of them unless some shapes are static)
        self._dyn = slice(None) if mb == self._M else np.array(self._rows, np.intp)
        self.pos = np.zeros((self._M, 2))
        self.vel = np.zeros((self._M, 2))
        for row, b in zip(self._static_rows, self._static, strict=True):
            self.pos[row] = tuple(b.position)
        self._wvf = np.zeros((native, 4))
        self._wf = np.zeros((native, 2))
        self._bvf, self._bf = pb.Buffer(), pb.Buffer()
        self._bvf.set_float_buf(self._wvf)
        self._bf.set_float_buf(self._wf)
        self._native_ids = np.zeros(0, np.uint64)
        self._native_bytes = b""
        self._sorted_ids = np.sort(ids)
        self._sorted_to_body = np.argsort(ids, kind="stable")
        if mb != self._M:
            self._sorted_to_body = np.array(self._rows, np.intp)[self._sorted_to_body]
        self._abuf = pb.Buffer()
        #: ``_contact_rows``' last answer: (id table, arbiters' bytes, rows a, rows b)
        self._rows_memo: tuple | None = None
        #: ``respect_contacts``' last (contacts and velocities, stops)
        self._stops_memo: tuple | None = None
        self._wp = np.zeros((native, 2))
        self._bp = pb.Buffer()
        self._bp.set_float_buf(self._wp)

    def _add(self, body: pymunk.Body, radius: float, ctype: int) -> None:
        row = len(self._rows) + len(self._static)  # bodies are added in row order
        shape = self._circle(body, radius, ctype, row)
        self.space.add(body, shape)
        self._index[shape] = row
        self._rows.append(row)
        self._bodies.append(body)

    def _circle(self, body: pymunk.Body, radius: float, ctype: int, row: int) -> pymunk.Circle:
        shape = pymunk.Circle(body, radius)
        shape.collision_type = ctype
        shape.friction = 0.0
        shape.elasticity = 0.0
        if self._layers is not None:
            bit = 1 << int(self._layers[row])
            shape.filter = pymunk.ShapeFilter(categories=bit, mask=bit)
        return shape

    def replace_bodies(self, rows: np.ndarray, start: np.ndarray, radius: np.ndarray,
                       mass: np.ndarray) -> None:
        """New circle bodies at body ``rows`` (a batch copy's next episode): at rest, with no
        contact history, no pending position correction and no contacts counted, as a new
        Engine would hold them. ``mass`` is used for agents' rows. Set-up of an episode,
        a loop over the rows replaced (worlds of circles, every body in the batch)."""
        for row, p, r, ms in zip(rows.tolist(), start.tolist(), radius.tolist(),
                                 mass.tolist(), strict=True):
            old = self._bodies[row]
            for sh in old.shapes:
                del self._index[sh]
            self.space.remove(old, *old.shapes)
            agent = row < self.n
            b = (pymunk.Body(float(ms), float("inf")) if agent
                 else pymunk.Body(body_type=pymunk.Body.KINEMATIC))
            b.position = tuple(p)
            shape = self._circle(b, float(r), AGENT if agent else OBSTACLE, row)
            self.space.add(b, shape)
            self._index[shape] = row
            self._bodies[row] = b
            if agent:
                self.mass[row] = ms
                self.contacts[row] = 0
                if self._lo is not None:
                    self._lo[row] = np.array(self.world.bounds[0]) + r
                    self._hi[row] = np.array(self.world.bounds[1]) - r
            self.pos[row], self.vel[row] = p, (0.0, 0.0)
            self._order_ids[row] = b.id
        ids = self._order_ids
        self._sorted_ids = np.sort(ids)
        self._sorted_to_body = np.argsort(ids, kind="stable")
        self._native_ids = np.zeros(0, np.uint64)  # re-match on the next read
        self._native_bytes = b""

    def _begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, kind: str) -> None:
        for shape in arbiter.shapes:
            if shape.collision_type == AGENT:
                self.contacts[self._index[shape]] += 1
        self.contact_kinds[kind] += 1

    def _begin_ghost(self, arbiter: pymunk.Arbiter, space: pymunk.Space, kind: str) -> None:
        """An agent touching a ghost: counted for the agent; two agents touch on each
        other's ghosts, counted once among the kinds."""
        a, g = arbiter.shapes if arbiter.shapes[0].collision_type == AGENT else \
            arbiter.shapes[::-1]
        me, owner = self._index[a], self._index[g]
        self.contacts[me] += 1
        if kind != "agent" or me < owner:
            self.contact_kinds[kind] += 1

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities of all bodies, in world order (agents, then obstacles)."""
        self._rbuf.clear()
        pb.get_space_bodies(self.space, _READ, self._rbuf)
        ids = np.frombuffer(self._rbuf.int_buf(), dtype=np.uint64)
        f = np.frombuffer(self._rbuf.float_buf(), dtype=np.float64).reshape(-1, 4)
        if ids.tobytes() != self._native_bytes:  # native order changed: re-match ids
            where = {int(v): r for r, v in enumerate(ids)}
            # _perm[k]: the native row of our body k (rows follow pymunk's own order)
            self._perm = np.array([where[int(v)] for v in self._order_ids], np.intp)
            self._native_ids = ids.copy()
            self._native_bytes = ids.tobytes()
            self._wvf[:] = 0.0  # rows not ours (static bodies) write zero velocity and force
            self._wf[:] = 0.0
            self._wp[:] = f[:, 0:2]  # and their own position
        self.pos[self._dyn] = f[self._perm, 0:2]
        self.vel[self._dyn] = f[self._perm, 2:4]
        if self._lo is not None:
            self._keep_inside()
        if self.torus is not None:
            self._sync_ghosts()
        return self.pos[: self.m], self.vel[: self.m]

    def _keep_inside(self) -> None:
        """A kinematic obstacle pushes with unlimited force and can squeeze an agent through
        a wall; put any agent that left the bounds back on them (rare: one batch write)."""
        a = self.pos[: self.n]
        within = (a >= self._lo) & (a <= self._hi)  # what clipping leaves as it is (NaN not)
        if int(npf.count_nonzero(within)) == within.size:
            return
        inside = np.clip(a, self._lo, self._hi)
        self.pos[: self.n] = inside
        self._wp[self._perm] = self.pos[self._dyn]
        pb.set_space_bodies(self.space, _WRITE_P, self._bp)

    def _body_index(self, ids: np.ndarray) -> np.ndarray:
        """Body index of each pymunk body id, -1 for bodies that are not ours (walls)."""
        at = np.minimum(np.searchsorted(self._sorted_ids, ids), len(self._sorted_ids) - 1)
        return npf.where(self._sorted_ids[at] == ids, self._sorted_to_body[at], -1)

    def respect_contacts(self, v: np.ndarray) -> np.ndarray:
        """Under velocity control, drop the part of each agent's commanded velocity that
        drives it into a body it touches. Chipmunk integrates positions before it solves
        contacts, so an overwritten velocity would otherwise push an agent deeper every step.
        ``v`` (m, 2) holds the velocities about to be written; agents' rows are changed."""
        self._abuf.clear()
        pb.get_space_arbiters(self.space, _ARB, self._abuf)
        ints = np.frombuffer(self._abuf.int_buf(), dtype=np.uint64).reshape(-1, 3)
        if ints.shape[0] == 0:
            return v
        normal = np.frombuffer(self._abuf.float_buf(), dtype=np.float64).reshape(-1, 2)
        # the same contacts against the same velocities (a robot held at a wall): the
        # same stops, a function of these alone
        key = (self._sorted_ids, ints.tobytes(), normal.tobytes(), v.tobytes())
        last = self._stops_memo
        if last is not None and last[0][0] is key[0] and last[0][1:] == key[1:]:
            return last[1].copy()
        touching = ints[:, 2] > 0
        out = contact_stops(v, *self._contact_rows(ints, touching), normal[touching],
                            self.n, self.m)
        self._stops_memo = (key, out.copy())
        return out

    def _contact_rows(self, ints: np.ndarray, touching: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The body rows of the touching arbiters' two bodies: kept while the arbiters and
        the id table are the same (a contact lasts many steps), each step's arrays its own."""
        key = ints.tobytes()
        last = self._rows_memo
        if last is None or last[0] is not self._sorted_ids or last[1] != key:
            last = self._rows_memo = (self._sorted_ids, key, self._body_index(ints[touching, 0]),
                                      self._body_index(ints[touching, 1]))
        return last[2].copy(), last[3].copy()

    def agent_velocity(self, command: np.ndarray) -> np.ndarray:
        """Velocity of each agent for the coming step: the command clipped to max_speed."""
        speed = np.hypot(command[:, 0], command[:, 1])
        scale = np.minimum(1.0, self.max_speed / np.maximum(speed, 1e-300))
        return command * scale[:, None]

    def limit_acceleration(self, v: np.ndarray) -> np.ndarray:
        """Holonomic agents' velocities for the coming step (n, 2) within max_acceleration
        of their velocity now: |v - v_now| <= a dt (navground's ``Twist2::interpolate``,
        common.cpp). Both lie within max_speed, so the result does too."""
        dv = v - self.vel[: self.n]
        mag = np.hypot(dv[:, 0], dv[:, 1])
        step = self.max_accel * self.dt
        over = mag > step  # the others keep their velocity bit for bit
        scale = npf.where(over, step / np.maximum(mag, 1e-300), 1.0)
        return npf.where(over[:, None], self.vel[: self.n] + dv * scale[:, None], v)

    def agent_force(self, command: np.ndarray) -> np.ndarray:
        """Force on each agent under force control: the command clipped to max_force, plus
        drag, reduced where needed so that the speed after the step stays <= max_speed."""
        v = self.vel[: self.n]
        mag = np.hypot(command[:, 0], command[:, 1])
        f = command * np.minimum(1.0, self.max_force / np.maximum(mag, 1e-300))[:, None]
        f = f - (self.world.drag * self.mass)[:, None] * v
        v_next = v + f * (self.dt / self.mass)[:, None]
        s = np.hypot(v_next[:, 0], v_next[:, 1])
        over = s > self.max_speed
        capped = v_next * (self.max_speed / np.maximum(s, 1e-300))[:, None]
        f_cap = (capped - v) * (self.mass / self.dt)[:, None]
        f = npf.where(over[:, None], f_cap, f)
        if self._accel_limited:  # |f| / m <= max_acceleration, drag included
            mag = np.hypot(f[:, 0], f[:, 1])
            top = self.max_accel * self.mass
            f = npf.where((mag > top)[:, None], f * (top / np.maximum(mag, 1e-300))[:, None], f)
        return f

    def step(self, command: np.ndarray, obstacle_velocity: np.ndarray,
             velocity_output: np.ndarray | None = None) -> np.ndarray:
        """Apply the agents' commands and the obstacles' velocities, advance one dt.

        ``velocity_output`` (n,) bool: these agents' commands are velocities even under force
        control (then the force that reaches it in one step, within max_force, is applied).
        Returns the force applied to each agent (zero under velocity control).
        """
        n = self.n
        vel = self._wvf[:, 0:2]
        frc = self._wvf[:, 2:4]
        ordered_v = self.vel[: self.m].copy()
        ordered_v[n:] = obstacle_velocity
        ordered_f = np.zeros((self.m, 2))
        if self.control == "velocity":
            ordered_v[:n] = self.agent_velocity(command)
            if self._accel_limited:
                ordered_v[:n] = self.limit_acceleration(ordered_v[:n])
            ordered_v = self.respect_contacts(ordered_v)
        else:
            cmd = command
            if velocity_output is not None and velocity_output.any():
                want = self.agent_velocity(command)
                reach = (want - self.vel[:n]) * (self.mass / self.dt)[:, None]
                cmd = npf.where(velocity_output[:, None], reach, command)
            ordered_f[:n] = self.agent_force(cmd)
        if self.drive is not None:
            self._steer(command, velocity_output, ordered_v, ordered_f)
        ext_v, ext_f = self._extend(ordered_v), self._extend(ordered_f)
        if len(self._ghost_shift):
            ext_f[self.m :] = 0.0  # ghosts are kinematic: they move at their body's velocity
        vel[self._perm] = ext_v[self._dyn]
        if self.control != "velocity" or len(self._ghost_shift) or self.drive is not None:
            frc[self._perm] = ext_f[self._dyn]  # velocity control: the zeros already there
        sub = self.dt / self.substeps
        pb.set_space_bodies(self.space, _WRITE_VF, self._bvf)
        self.space.step(sub)
        for _ in range(self.substeps - 1):
            self._wf[self._perm] = ext_f[self._dyn]  # pymunk clears forces every step
            pb.set_space_bodies(self.space, _WRITE_F, self._bf)
            self.space.step(sub)
        return ordered_f[:n]

    # -- kinematic models (see sim/kinematics.py) -------------------------------------------------
    def _init_drive(self, bodies: Bodies) -> None:
        """Heading, forward speed and turn rate of every agent, kept here in numpy: bodies
        keep their infinite moment (frictionless circles take no torque, and a heading
        integrated here is exact, vectorised and independent of the contact solver)."""
        self.drive = km.Limits.of(self.world, bodies.max_speed, bodies.radius[: self.n])
        self.steered = self.drive.steered
        self.heading = km.initial_heading(self.world, bodies.start[: self.n], bodies.goal)
        self.speed = np.zeros(self.n)
        self.omega = np.zeros(self.n)

    def _steer(self, command: np.ndarray, velocity_output: np.ndarray | None,
               ordered_v: np.ndarray, ordered_f: np.ndarray) -> None:
        """Steered agents' rows of the step's velocities (and zero force): the command
        mapped by ``kinematics.drive``; their heading advances by omega dt."""
        n, k = self.n, self.steered
        if self.control == "velocity":
            u = self.agent_velocity(command)
        else:
            u = self.agent_velocity(km.force_to_velocity(
                command, self.vel[:n], self.mass, self.max_force, self.world.drag, self.dt))
            if velocity_output is not None and velocity_output.any():
                u = npf.where(velocity_output[:, None], self.agent_velocity(command), u)
        s, w = km.drive(u, self.heading, self.speed, self.dt, self.drive, self.omega)
        v = km.chord_velocity(s, self.heading, w, self.dt)
        ordered_v[:n][k] = v[k]
        ordered_f[:n][k] = 0.0
        ordered_v[:n][k] = self.respect_contacts(ordered_v)[:n][k]
        self.speed = npf.where(k, s, 0.0)
        self.omega = npf.where(k, w, 0.0)
        self.heading = npf.where(k, km.wrap(self.heading + w * self.dt), self.heading)


def contact_stops(v: np.ndarray, a: np.ndarray, b: np.ndarray, nrm: np.ndarray, n: int,
                  m: int) -> np.ndarray:
    """``v`` (m, 2) less each agent's velocity into the bodies it touches: contact k
    between body rows a[k] and b[k] (-1: a wall; rows from m on: ghosts), normal nrm[k]
    from a to b. Agents are rows below n; two agents share a correction.

    pymunk lists arbiters in the order of a hash set keyed by memory addresses, which
    differs between processes; an agent's corrections are summed in an order of their own
    (partner, normal), so that the same world gives the same bits in every process."""
    me, other = npf.concatenate([a, b]), npf.concatenate([b, a])  # both sides of a contact
    n_ = npf.concatenate([nrm, -nrm])  # pointing at the partner
    agent = (me >= 0) & (me < n)
    if not npf.count_nonzero(agent):
        return v
    mi, oi, n_ = me[agent], other[agent], n_[agent]
    oi = npf.where(oi >= 0, oi % m, oi)  # a ghost moves as its body does
    order = np.lexsort((n_[:, 1], n_[:, 0], oi, mi))
    mi, oi, n_ = mi[order], oi[order], n_[order]
    v_other = npf.where((oi >= 0)[:, None], v[np.maximum(oi, 0)], 0.0)
    approach = np.einsum("ij,ij->i", v[mi] - v_other, n_)
    # two agents share the correction; against an obstacle or wall an agent takes it all
    share = npf.where((oi >= 0) & (oi < n), 0.5, 1.0)
    out = v.copy()
    np.add.at(out, mi, -(share * np.maximum(approach, 0.0))[:, None] * n_)  # in that order
    return out


def convex_parts(vertices) -> list[list[tuple[float, float]]]:
    """A simple polygon as convex parts (pymunk.autogeometry.convex_decomposition on the
    counter-clockwise ring; a triangulation by shapely if that fails)."""
    import shapely
    from pymunk.autogeometry import convex_decomposition

    poly = shapely.geometry.polygon.orient(shapely.Polygon(vertices), 1.0)
    ring = [tuple(map(float, p)) for p in poly.exterior.coords]
    try:
        parts = convex_decomposition(ring, 0.0)
        parts = [[(v.x, v.y) for v in part[:-1]] for part in parts]
        area = sum(shapely.Polygon(p).area for p in parts if len(p) >= 3)
        if abs(area - poly.area) <= 1e-6 * max(1.0, poly.area):
            return parts
    except (AssertionError, ValueError):
        pass
    tris = shapely.constrained_delaunay_triangles(poly)
    return [list(t.exterior.coords)[:-1] for t in tris.geoms]
