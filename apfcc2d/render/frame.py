"""Offscreen frames drawn with OpenCV from recorded state (world y points up)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apfcc2d.runfiles.trajectory import as_recorded
from apfcc2d.world import World
from apfcc2d.world.bodies import Bodies
from apfcc2d.world.robot import effective_sensing, lidar_offsets

BG = (250, 250, 250)
OBSTACLE = (150, 150, 150)
OBSTACLE_MOVING = (120, 120, 170)
PEDESTRIAN = (60, 160, 230)  # BGR: orange, so a walker is told from a scripted obstacle
INK = (40, 40, 40)
SEAM = (200, 120, 40)  # BGR: a periodic world's seam, dashed


@dataclass
class FrameState:
    """What one frame shows: recorded state at time t (bodies agents first)."""

    t: float
    pos: np.ndarray  # (m, 2)
    vel: np.ndarray  # (m, 2)
    arrived: np.ndarray  # (n,)
    force: np.ndarray  # (n, 2)
    contacts: int
    cone_i: np.ndarray
    cone_a: np.ndarray
    cone_b: np.ndarray
    heading: np.ndarray | None = None  # (m,) rad: a tick from each agent's centre
    lidar: np.ndarray | None = None  # (n, beams) ranges
    seen: tuple[np.ndarray, np.ndarray] | None = None  # (agent, perceived position) pairs
    view: np.ndarray | None = None  # (n,) where each sensor points (default: the heading)

    @classmethod
    def of(cls, step) -> FrameState:
        """The frame of a simulation step (``sim.Step``, read by its fields: the renderer
        knows nothing of the simulation). The one place a step becomes a frame: values as
        the files record them (``as_recorded``), so that ``apfcc2d render`` draws the same."""
        o = step.out
        return cls(step.t, as_recorded(step.pos, "x"), as_recorded(step.vel, "vx"),
                   step.arrived, as_recorded(o.command, "fx"), step.contacts, o.cone_i,
                   as_recorded(o.cone_a, "cone"), as_recorded(o.cone_b, "cone"),
                   as_recorded(step.heading, "heading"), step.lidar, step.seen, step.view)


def _outline_at(o, pos, angle: float) -> np.ndarray:
    """A shape obstacle's vertices or points in world coordinates at this pose."""
    c, s = np.cos(angle), np.sin(angle)
    p = np.asarray(o.outline, float)
    return np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], axis=1) + pos


def fill_colours(world: World) -> list[tuple[int, int, int]]:
    """Each obstacle's BGR fill: its ``color``, else orange for a pedestrian, grey (reddish
    brown when it moves) for the rest."""
    out = []
    for o in world.obstacles:
        if o.color is None and o.behavior is not None:
            out.append(PEDESTRIAN)
        elif o.color is None:
            out.append(OBSTACLE_MOVING if o.moves else OBSTACLE)
        else:
            r, g, b = (int(o.color[k:k + 2], 16) for k in (1, 3, 5))
            out.append((b, g, r))
    return out


LEGEND_FONT = 0  # cv2.FONT_HERSHEY_SIMPLEX (cv2 loads when a frame is drawn)
SCALE_BAR = 140  # pixels of the legend line kept for the scale bar and its length


def _goal_mark(img: np.ndarray, p: tuple[int, int], colour, r: int) -> None:
    """A goal: a ring with a cross in the robot's colour (a target, not a body)."""
    import cv2

    cv2.circle(img, p, r, colour, 1, cv2.LINE_AA)
    cv2.drawMarker(img, p, colour, cv2.MARKER_CROSS, 2 * r, 1)


def _pedestrian_mark(img: np.ndarray, p: tuple[int, int], r: int, colour) -> None:
    """A pedestrian: its disc with a dark centre dot, unlike a scripted obstacle's."""
    import cv2

    cv2.circle(img, p, r, colour, -1, cv2.LINE_AA)
    cv2.circle(img, p, r, INK, 1, cv2.LINE_AA)
    cv2.circle(img, p, max(1, r // 3), INK, -1, cv2.LINE_AA)


def _nice_length(target: float) -> float:
    """A round length (1, 2 or 5 times a power of ten) at most ``target`` metres, for the
    scale bar."""
    if not np.isfinite(target) or target <= 0:
        return 1.0
    k = 10.0 ** np.floor(np.log10(target))
    return float(max(m * k for m in (1, 2, 5) if m * k <= target))


def palette(n: int) -> np.ndarray:
    """n distinct BGR colours (golden-ratio hues, saturation 200 and value 210 of 255), the
    same for an id on every frame; HSV to RGB in numpy (plots need no OpenCV)."""
    hue = (np.arange(n) * 0.618033988749895 % 1.0 * 180).astype(np.uint8)  # OpenCV's 0-179
    h = hue / 30.0  # sixths of the circle
    k = np.floor(h).astype(int) % 6
    f = (h - np.floor(h))[:, None]
    s, v = 200 / 255, 210 / 255
    p, q, t = np.full((n, 1), v * (1 - s)), v * (1 - s * f), v * (1 - s * (1 - f))
    V = np.full((n, 1), v)
    rgb = np.select([k[:, None] == i for i in range(6)],
                    [np.hstack(c) for c in ((V, t, p), (q, V, p), (p, V, t), (p, q, V),
                                            (t, p, V), (V, p, q))])
    return np.rint(rgb[:, ::-1] * 255).astype(int)


def _view(world: World, radius: np.ndarray, periodic: dict) -> tuple[np.ndarray, np.ndarray]:
    """The world's corners in view: its bounds, else everything it names with a margin; a
    torus's periodic axes show one period."""
    if world.bounds is not None:
        lo, hi = np.array(world.bounds[0], float), np.array(world.bounds[1], float)
    else:
        pts = [a.start for a in world.agents] + [a.goal for a in world.agents]
        pts += [o.position for o in world.obstacles]
        for o in world.obstacles:
            pts += list(o.waypoints or ())
            if o.shape != "circle":
                pts += [tuple(p) for p in _outline_at(o, o.position, o.angle)]
        arr = np.array(pts, float)
        span = float(radius.max()) * 2 + 1.0
        lo, hi = arr.min(0) - span, arr.max(0) + span
    for axis, (a, b) in periodic.items():
        d = "xy".index(axis)
        lo[d], hi[d] = a, b
    return lo, hi


class FrameDrawer:
    def __init__(self, world: World, width: int, height: int, label: str = "",
                 bodies: Bodies | None = None) -> None:
        import cv2

        bodies = bodies if bodies is not None else Bodies.of(world)
        self.w, self.h = width, height
        self.n = bodies.n
        self.label = label or world.name
        self.radius = bodies.radius
        self.goal = bodies.goal
        self.moving = bodies.moves
        self.fill = fill_colours(world)
        self.colours = palette(self.n)
        self.periodic = world.periodic or {}
        lo, hi = self.lo, self.hi = _view(world, self.radius, self.periodic)
        self.bounded = world.bounds is not None
        self.sensing = self._sensing_geometry(world)
        self.pedestrians = np.array([o.behavior is not None for o in world.obstacles], bool)
        self.legend = self._legend_items(world)
        # room for the status line, and a second line for the legend if it does not fit
        top = 30 if self._legend_width() + 420 <= width else 52
        pad = 12
        sx = (width - 2 * pad) / (hi[0] - lo[0])
        sy = (height - 2 * pad - top) / (hi[1] - lo[1])
        self.scale = min(sx, sy)
        self.ox = pad + 0.5 * ((width - 2 * pad) - self.scale * (hi[0] - lo[0]))
        self.oy = height - pad - 0.5 * ((height - 2 * pad - top) - self.scale * (hi[1] - lo[1]))
        self.base = np.full((height, width, 3), BG, np.uint8)
        if self.periodic:
            self._draw_seams()
        elif self.bounded:
            a, b = self.px(lo[None])[0], self.px(hi[None])[0]
            cv2.rectangle(self.base, tuple(a), tuple(b), INK, 2, cv2.LINE_AA)
        self._draw_key(top)
        # What never moves is drawn once: goals, static obstacles.
        self.rad = np.maximum(1, np.rint(self.radius * self.scale)).astype(int)
        self.obstacles = world.obstacles
        self.shaped = np.array([o.shape != "circle" for o in world.obstacles], bool)
        self._draw_static(world)
        n = self.n
        self.moving_idx = n + np.flatnonzero(self.moving)
        bg = np.array(BG, float)
        # trail colours by agent and fade level (0 = oldest), as uint8 rows
        fades = 0.15 + 0.85 * np.linspace(0, 1, 16)
        self.trail_lut = (bg + (self.colours[None, :, :] - bg) * fades[:, None, None]
                          ).astype(np.uint8)

    def _legend_items(self, world: World) -> list[str]:
        """The kinds of body this world has, in the legend's order."""
        items = ["robot", "goal"]
        if any(not o.moves for o in world.obstacles):
            items.append("obstacle")
        if any(o.moves and o.behavior is None for o in world.obstacles):
            items.append("moving obstacle")
        if self.pedestrians.any():
            items.append("pedestrian")
        return items

    def _legend_width(self) -> int:
        """Pixels the legend takes: the scale bar, then a mark and a word per item."""
        import cv2

        return SCALE_BAR + sum(22 + cv2.getTextSize(t, LEGEND_FONT, 0.45, 1)[0][0] + 12
                               for t in self.legend)

    def _scale_bar(self, img: np.ndarray, x: int, y: int) -> None:
        """A bar of a round length (at most 80 px) with its length in metres."""
        import cv2

        metres = _nice_length(80.0 / self.scale)
        length = max(1, int(round(metres * self.scale)))
        aa = cv2.LINE_AA
        cv2.line(img, (x, y - 4), (x + length, y - 4), INK, 2, aa)
        for xe in (x, x + length):
            cv2.line(img, (xe, y - 9), (xe, y + 1), INK, 1, aa)
        cv2.putText(img, f"{metres:g} m", (x + length + 5, y), LEGEND_FONT, 0.45, INK, 1, aa)

    def _draw_key(self, top: int) -> None:
        """A scale bar and the legend (top right) in the base image, so a reader can read
        distances and tell robots, obstacles, pedestrians and goals apart."""
        import cv2

        img, aa = self.base, cv2.LINE_AA
        x = max(10, self.w - 10 - self._legend_width())
        y = 18 if top == 30 else 42
        self._scale_bar(img, x, y)
        x += SCALE_BAR
        marks = {"robot": lambda p: (cv2.circle(img, p, 6, self._robot_colour(), -1, aa),
                                     cv2.circle(img, p, 6, INK, 1, aa)),
                 "goal": lambda p: _goal_mark(img, p, self._robot_colour(), 6),
                 "obstacle": lambda p: (cv2.circle(img, p, 6, OBSTACLE, -1, aa),
                                        cv2.circle(img, p, 6, INK, 1, aa)),
                 "moving obstacle": lambda p: (cv2.circle(img, p, 6, OBSTACLE_MOVING, -1, aa),
                                               cv2.circle(img, p, 6, INK, 1, aa)),
                 "pedestrian": lambda p: _pedestrian_mark(img, p, 6, PEDESTRIAN)}
        for t in self.legend:
            marks[t]((x + 7, y - 4))
            cv2.putText(img, t, (x + 18, y), LEGEND_FONT, 0.45, INK, 1, aa)
            x += 22 + cv2.getTextSize(t, LEGEND_FONT, 0.45, 1)[0][0] + 12

    def _draw_seams(self) -> None:
        """A periodic world's frame: its seams dashed, the walls along them (bounds on the
        other axis) solid (set-up only)."""
        import cv2

        (x0, y0), (x1, y1) = self.lo, self.hi
        sides = (((x0, y0), (x1, y0), "y"), ((x1, y0), (x1, y1), "x"),
                 ((x1, y1), (x0, y1), "y"), ((x0, y1), (x0, y0), "x"))
        for p, q, axis in sides:  # a side at the ends of an axis is its seam
            a, b = self.px(np.array([p, q], float))
            if axis in self.periodic:
                steps = max(1, int(np.hypot(*(b - a)) // 12))
                for k in range(0, steps, 2):
                    u, v = a + (b - a) * k / steps, a + (b - a) * min(k + 1, steps) / steps
                    cv2.line(self.base, tuple(int(c) for c in u), tuple(int(c) for c in v),
                             SEAM, 1, cv2.LINE_8)
            elif self.bounded:
                cv2.line(self.base, tuple(a), tuple(b), INK, 2, cv2.LINE_AA)

    def _images(self, img: np.ndarray, pos: np.ndarray) -> None:
        """Bodies across a seam drawn at their image at the other end as well, so a body
        half through the seam shows both halves."""
        import cv2

        lo, hi = self.lo, self.hi
        period = hi - lo
        for d, axis in enumerate("xy"):
            if axis not in self.periodic:
                continue
            for sign, near in ((1.0, pos[:, d] - self.radius < lo[d]),
                               (-1.0, pos[:, d] + self.radius > hi[d])):
                for b in np.flatnonzero(near):  # the few bodies on a seam
                    q = pos[b].copy()
                    q[d] += sign * period[d]
                    c = (tuple(int(x) for x in self.colours[b]) if b < self.n
                         else self.fill[b - self.n])
                    P = tuple(self.px(q[None])[0])
                    cv2.circle(img, P, int(self.rad[b]), c, -1, cv2.LINE_AA)
                    cv2.circle(img, P, int(self.rad[b]), INK, 1, cv2.LINE_AA)

    def _robot_colour(self) -> tuple[int, int, int]:
        """The first robot's colour, for the legend's robot and goal."""
        return tuple(int(x) for x in self.colours[0]) if self.n else INK

    def _draw_static(self, world: World) -> None:
        """What never moves, drawn once into the base image: goals, routes, static shapes
        and static circles."""
        import cv2

        G = self.px(self.goal)
        for a in range(self.n):
            c = tuple(int(x) for x in self.colours[a])
            _goal_mark(self.base, tuple(G[a]), c, max(4, int(self.rad[a])))
        n = self.n
        for a, ag in enumerate(world.agents):  # routes: thin polylines
            if ag.path:
                c = tuple(int(x) for x in self.colours[a])
                route = self.px(np.array([ag.start, *ag.path], float))
                cv2.polylines(self.base, [route], False, c, 1, cv2.LINE_AA)
        for o in np.flatnonzero(self.shaped & ~self.moving):  # walls, polygons, the map
            ob = world.obstacles[o]
            self._shape(self.base, ob, ob.position, ob.angle, self.fill[o])
        fixed = [o for o in range(len(world.obstacles))
                 if not self.moving[o] and not self.shaped[o]]
        if fixed:
            P = self.px(np.array([world.obstacles[o].position for o in fixed], float))
            for k, o in enumerate(fixed):
                cv2.circle(self.base, tuple(P[k]), int(self.rad[n + o]), self.fill[o], -1,
                           cv2.LINE_AA)
                cv2.circle(self.base, tuple(P[k]), int(self.rad[n + o]), INK, 1, cv2.LINE_AA)

    @staticmethod
    def _sensing_geometry(world: World):
        """Per agent (fov degrees, range m or None) and the lidar's beam offsets, for
        render.show_sensing."""
        fov = []
        for a in world.agents:
            b = effective_sensing(world.sensing, a.sensing) or {"fov": 360.0, "range": None}
            fov.append((float(b["fov"]), b["range"]))
        lid = None
        if world.lidar is not None:
            lid = lidar_offsets(world.lidar)
        return fov, lid

    def _draw_sensing(self, img: np.ndarray, s: FrameState, P: np.ndarray) -> None:
        """Lidar rays, each agent's field of view, and the positions it perceives."""
        import cv2

        aa, n = cv2.LINE_AA, self.n
        fov, lid = self.sensing
        if s.lidar is not None and lid is not None and s.heading is not None:
            ang = s.heading[:n, None] + lid[None, :]
            ends = s.pos[:n, None, :] + s.lidar[:, :, None] * np.stack(
                [np.cos(ang), np.sin(ang)], axis=2)
            E = self.px(ends.reshape(-1, 2)).reshape(n, -1, 2)
            for a in range(n):
                c = tuple(int(0.5 * x + 0.5 * 255) for x in self.colours[a])
                for e in E[a]:
                    cv2.line(img, tuple(P[a]), tuple(e), c, 1, aa)
        if s.heading is not None:
            for a in range(n):
                deg, rng = fov[a]
                if deg >= 360.0:
                    continue
                r = int((rng if rng is not None else 3.0) * self.scale)
                look = s.heading if s.view is None else s.view
                h = -np.degrees(look[a])  # pixel y points down
                c = tuple(int(x) for x in self.colours[a])
                cv2.ellipse(img, tuple(P[a]), (r, r), h, -deg / 2, deg / 2, c, 1, aa)
                for side in (-deg / 2, deg / 2):
                    t = np.radians(h + side)
                    tip = (int(P[a][0] + r * np.cos(t)), int(P[a][1] + r * np.sin(t)))
                    cv2.line(img, tuple(P[a]), tip, c, 1, aa)
        if s.seen is not None and len(s.seen[0]):
            Q = self.px(s.seen[1])
            for i, q in zip(s.seen[0], Q, strict=True):
                c = tuple(int(x) for x in self.colours[i])
                cv2.drawMarker(img, tuple(q), c, cv2.MARKER_TILTED_CROSS, 7, 1)
    def _shape(self, img: np.ndarray, o, pos, angle: float, fill) -> None:
        """A polygon filled and outlined, or a polyline as a thick stroke with round ends."""
        import cv2

        P = self.px(_outline_at(o, pos, angle))
        aa = cv2.LINE_AA
        if o.shape == "polygon":
            cv2.fillPoly(img, [P], fill, aa)
            cv2.polylines(img, [P], True, INK, 1, aa)
            return
        thick = max(1, int(round(2 * float(o.radius) * self.scale)))
        cv2.polylines(img, [P], False, INK, thick + 2, aa)
        cv2.polylines(img, [P], False, fill, thick, aa)

    def px(self, p: np.ndarray) -> np.ndarray:
        """World coordinates (k, 2) to integer pixels, y flipped."""
        x = self.ox + (p[:, 0] - self.lo[0]) * self.scale
        y = self.oy - (p[:, 1] - self.lo[1]) * self.scale
        return np.stack([np.rint(x), np.rint(y)], axis=1).astype(np.int32)

    def draw(self, s: FrameState, trail: np.ndarray | None = None, show_cones: bool = False,
             show_forces: bool = False, show_sensing: bool = False) -> np.ndarray:
        """One BGR frame. ``trail`` is (L, n, 2) of past agent positions, oldest first."""
        import cv2

        img = self.base.copy()
        n = self.n
        P = self.px(s.pos)
        rad = self.rad
        aa = cv2.LINE_AA
        if trail is not None and len(trail) > 1:
            self._trails(img, trail)
        for o in self.moving_idx:
            ob = self.obstacles[o - n]
            if ob.shape != "circle":  # turning ones at their angle at time t
                self._shape(img, ob, s.pos[o], ob.angle + ob.angular_velocity * s.t,
                            self.fill[o - n])
            elif self.pedestrians[o - n]:
                _pedestrian_mark(img, tuple(P[o]), int(rad[o]), self.fill[o - n])
            else:
                cv2.circle(img, tuple(P[o]), int(rad[o]), self.fill[o - n], -1, aa)
                cv2.circle(img, tuple(P[o]), int(rad[o]), INK, 1, aa)
            if ob.shape != "circle" and not np.any(s.vel[o]):
                continue  # turning in place: no arrow
            tip = self.px(s.pos[o : o + 1] + s.vel[o : o + 1])[0]
            cv2.arrowedLine(img, tuple(P[o]), tuple(tip), INK, 1, aa, tipLength=0.3)
        if show_sensing:
            self._draw_sensing(img, s, P)
        if show_cones and len(s.cone_i):
            A, B = self.px(s.cone_a), self.px(s.cone_b)
            for c, i in enumerate(s.cone_i):
                col = tuple(int(x) for x in self.colours[i])
                cv2.line(img, tuple(P[i]), tuple(A[c]), col, 1, aa)
                cv2.line(img, tuple(P[i]), tuple(B[c]), col, 1, aa)
        for a in range(n):
            c = tuple(int(x) for x in self.colours[a])
            r = int(rad[a])
            cv2.circle(img, tuple(P[a]), r, c, -1, aa if r > 2 else cv2.LINE_8)
            if r > 2:
                cv2.circle(img, tuple(P[a]), r, INK, 2 if s.arrived[a] else 1, aa)
        if s.heading is not None:  # a tick from the centre to the rim along the heading
            h = s.heading[:n]
            tips = self.px(s.pos[:n] + self.radius[:n, None] * np.stack([np.cos(h), np.sin(h)], 1))
            for a in range(n):
                if rad[a] > 2:
                    cv2.line(img, tuple(P[a]), tuple(tips[a]), INK, 1, aa)
        if show_forces:
            tips = self.px(s.pos[:n] + s.force)
            for a in range(n):
                cv2.arrowedLine(img, tuple(P[a]), tuple(tips[a]), INK, 1, aa, tipLength=0.2)
        if self.periodic:
            self._images(img, s.pos)
        text = (f"{self.label}  t = {s.t:7.2f} s   arrived {int(s.arrived.sum())}/{n}"
                f"   contacts {s.contacts}")
        cv2.putText(img, text, (10, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, INK, 1, aa)
        return img

    def _trails(self, img: np.ndarray, trail: np.ndarray) -> None:
        """Fading trails as one vectorised write of every past position's pixel (and its
        right and lower neighbours, so the trace is two pixels wide), oldest first."""
        L, n = trail.shape[0], trail.shape[1]
        pts = self.px(trail.reshape(-1, 2))
        level = (np.arange(L) * (len(self.trail_lut) - 1) // max(1, L - 1)).repeat(n)
        agent = np.tile(np.arange(n), L)
        colour = self.trail_lut[level, agent]
        h, w = img.shape[:2]
        for dx, dy in ((0, 0), (1, 0), (0, 1)):
            x, y = pts[:, 0] + dx, pts[:, 1] + dy
            ok = (x >= 0) & (x < w) & (y >= 0) & (y < h)
            img[y[ok], x[ok]] = colour[ok]  # later (newer) points overwrite older ones
