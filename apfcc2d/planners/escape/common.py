"""What both back ends of the union escape share: the per-pair prediction, the candidate
set and its order, the tie tolerance and the shape of a choice.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache, cached_property
from typing import Any, NamedTuple

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.contract import PlannerInput


@dataclass
class Prediction:
    """Per pair, what the candidates' time to collision needs (rows sorted by agent)."""

    i: np.ndarray  # agent
    d: np.ndarray  # (p, 2) agent -> body
    scale: np.ndarray  # 2 for a reciprocal partner (it does half), else 1
    offset: np.ndarray  # (p, 2) w = scale * c - offset
    touch: np.ndarray  # radius sum
    standing: np.ndarray
    parked: np.ndarray  # standing and not an agent: its disc does not grow
    horizon: np.ndarray
    to_goal: np.ndarray  # the agent's distance to its goal
    half: np.ndarray  # the step guard keeps the agent to its half of the gap (a partner)
    room: np.ndarray  # |d| max(|d| - touch, 0) / 2: c . d dt beyond it crosses the half gap
    # (0 when the discs overlap, as a perceived, grown body may: then no closing at all)
    R: np.ndarray  # touch + ``margin``: the enlarged disc's radius
    D2: np.ndarray  # |d|^2
    growth: np.ndarray  # the enlarged disc's growth rate (``margin_growth``, 0: parked)
    partner: np.ndarray  # a body that plans too (``reciprocal``): urgency at ``w_partner``,
    # whether shared with (scale 2) or pinned (``partner_room``)
    dead: np.ndarray | None = None  # a moving body that does not plan, in a world with bounds
    wall_room: np.ndarray | None = None  # (p, 4) the agent's centre to its bounds less its
    # radius: (x0 + r) - x, (y0 + r) - y, (x1 - r) - x, (y1 - r) - y (``dead_ends``)
    goal: np.ndarray | None = None  # (p, 3) ``goal_first``: the agent's goal - q (x, y) and
    # |goal - q|^2 - r^2 (-1 where the rule does not hold: ``goal_rows``); None: nowhere

    def rows(self, sel) -> Prediction:
        """The pairs ``sel``, with their rows of the columns if those were made (a mask
        as the indices it keeps: one count, not one per field); a field is indexed when
        first read (``_Rows``: a step's scoring reads about half of them)."""
        if isinstance(sel, np.ndarray) and sel.dtype == bool:
            sel = sel.nonzero()[0]
        sub = object.__new__(_Rows)  # the dataclass's __init__ sets these alone
        kept = sub.__dict__
        kept["_of"], kept["_sel"] = self, sel
        for name in _EAGER:
            v = getattr(self, name)
            kept[name] = None if v is None else v[sel]
        cols = self.__dict__.get("_columns")
        if cols is not None:
            sub._columns = cols.rows(sel, sub)
        return sub

    def with_i(self, i: np.ndarray) -> Prediction:
        """The same pairs (and columns, if made) with the agent index ``i`` (a shallow
        copy: ``copy.copy`` goes through pickling's protocol, many times slower)."""
        sub = object.__new__(type(self))
        sub.__dict__.update(self.__dict__)
        sub.i = i
        return sub

    def columns(self) -> PairColumns:
        """The per-pair terms of ``collision_rate`` as (p, 1) columns, once per prediction
        (a step scores the same pairs three times: v_apf, the candidates, v*)."""
        cols = self.__dict__.get("_columns")
        if cols is None:
            cols = self._columns = PairColumns.of(self)
        return cols


#: the fields a ``Prediction.rows`` subset indexes at once: the agent, and those with a
#: class default (None), which ``_Rows.__getattr__`` would never be asked for
_EAGER = ("i", "dead", "wall_room", "goal")


class _Rows(Prediction):
    """A ``Prediction.rows`` subset: each other field indexed from the whole (``_of``, at
    ``_sel``) when first read, then kept (the whole is not written meanwhile)."""

    def __getattr__(self, name: str) -> Any:
        if name[0] == "_":  # not a field: the usual error
            raise AttributeError(name)
        kept = self.__dict__
        v = getattr(kept["_of"], name)
        v = kept[name] = None if v is None else v[kept["_sel"]]
        return v


#: the float columns of ``PairColumns``, in the order of its table
COLUMNS = ("scale", "ox", "oy", "dx", "dy", "R", "D2", "gg", "Rg", "cc", "icc", "t2",
           "far_t2", "room", "growth")


class PairColumns:
    """(p, 1) columns of a ``Prediction`` (``COLUMNS``: views of one (p, 15) table, so a
    subset of the pairs is one copy), each the same arithmetic ``collision_rate`` did per
    call (so the same bits); ``out``: (p,) the pairs outside their enlarged disc; whether
    all are, and whether any pair is standing or a partner of the guard (the rare
    branches)."""

    def __init__(self, table: np.ndarray, out: np.ndarray, q: Prediction) -> None:
        self.table, self.out = table, out
        # (p, 1) views of the table's columns, in COLUMNS' order (one iteration, no slices)
        cols = table.T[:, :, None]
        self.__dict__.update(zip(COLUMNS, cols, strict=True))
        # (2, p, 1): (ox, oy) and (dx, dy), against a candidate's (2, p, K) x and y planes
        self.offset2, self.d2 = cols[1:3], cols[3:5]
        # counts, not .all() / .any(): those go through Python wrappers (microseconds)
        self.all_out = int(npf.count_nonzero(out)) == len(out)
        halves = int(npf.count_nonzero(q.half))
        self.any_standing, self.any_half = bool(npf.count_nonzero(q.standing)), halves > 0
        self.all_half = self.any_half and halves == len(q.half)
        self._standing, self._half = q.standing, q.half

    @cached_property
    def standing_rows(self) -> np.ndarray | None:
        """The standing pairs' rows (None: every row), once (small worlds: microseconds
        that count)."""
        s = self._standing
        return None if int(npf.count_nonzero(s)) == len(s) else s.nonzero()[0]

    @cached_property
    def half_rows(self) -> np.ndarray:
        """The rows of the guard's partners (``guard_reciprocal`` half_gap), once."""
        return self._half.nonzero()[0]

    @classmethod
    def of(cls, q: Prediction) -> PairColumns:
        R, D2, g = q.R, q.D2, q.growth
        cc = D2 - R * R
        out = cc > 0
        t2 = q.touch ** 2
        # one array call copies the 15 columns (as rows of its (15, p) result; the table is
        # its transpose, each column contiguous): 15 column writes cost more
        t = np.array((q.scale, q.offset[:, 0], q.offset[:, 1], q.d[:, 0], q.d[:, 1], R, D2,
                      g * g, R * g, cc, 1.0 / npf.where(out, cc, 1.0), t2, D2 - t2, q.room, g),
                     float).T
        return cls(t, out, q)

    def rows(self, sel, q: Prediction) -> PairColumns:
        """The pairs ``sel`` (``q``: their prediction)."""
        return PairColumns(self.table[sel], self.out[sel], q)


_SCRATCH = threading.local()
#: float64 elements of scratch memory a thread keeps between steps (a larger need gets
#: fresh memory each call)
KEEP = 1 << 22


def scratch(shape: tuple[int, int], count: int, first: int = 0) -> np.ndarray:
    """(count, *shape) float buffers, slots first .. first + count - 1 of this thread's
    scratch memory, kept from call to call: fresh memory the size of a (pairs, K)
    temporary costs a page fault per 4 KiB on its first touch, more than the arithmetic
    on it. Garbage until written: every user writes each element before it reads it, and
    nothing it returns is a view of it. A caller that holds slots while a callee takes
    lower ones asks first for the larger total, so the callee's never moves the memory."""
    size = shape[0] * shape[1]  # np.prod costs microseconds
    need = (first + count) * size
    buf = getattr(_SCRATCH, "buf", None)
    if buf is None or len(buf) < need:
        if need > KEEP:
            return np.empty((count, shape[0], shape[1]))
        grown = 2 * len(buf) if buf is not None else 0
        buf = _SCRATCH.buf = np.empty(min(max(need, grown), KEEP))
    return buf[first * size:need].reshape(count, shape[0], shape[1])


def body_plans(inp: PlannerInput) -> np.ndarray:
    """(m,) bool: bodies that plan (agents), which share the avoidance (RVO)."""
    if inp.body_agent is not None:
        return inp.body_agent
    plans = np.zeros(len(inp.body_q), bool)
    plans[inp.self_body] = True
    return plans


def predict(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray,
            p: Mapping[str, Any], v_apf: np.ndarray) -> Prediction:
    """Constant-velocity predictions of the seen bodies, with the reciprocity and horizons
    that ``reciprocal``, ``horizon`` and ``horizon_standing`` ask for. A reciprocal pair's
    apex is RVO's, (v_i + v_j) / 2 with the agent's present velocity v_i (with its APF
    command for v_i instead, navground's Corridor fell from 0.93 to 0.65 efficacy); a
    partner pinned to the bounds (``partner_room``) is not shared with."""
    vb = inp.body_v[j] if p["predict"] == "constant_velocity" else np.zeros_like(d)
    plans = body_plans(inp)[j]
    recip = plans if p["reciprocal"] else np.zeros(len(i), bool)
    partners = bool(npf.count_nonzero(recip))
    vi = inp.v[i] if partners else None  # the agents' own velocities, for partners only
    standing = np.hypot(vb[:, 0], vb[:, 1]) <= float(p["standing_speed"])
    parked = standing & ~plans  # a slow agent in a jam is planning, not parked
    h = float(p["horizon"])
    hs = h if p["horizon_standing"] is None else float(p["horizon_standing"])
    e = inp.goal[i] - inp.q[i]
    touch = inp.radius[i] + inp.body_r[j]
    D = np.hypot(d[:, 0], d[:, 1])
    R = touch + float(p["margin"])
    w0 = vi - vb if partners else None  # the pair's present relative velocity
    partner = recip
    if partners and inp.bounds is not None and p["partner_room"] is not None:
        recip = recip & ~pinned(inp, j, d, D, w0, R, p)
    half = recip & (p["guard_reciprocal"] == "half_gap")
    horizon = npf.where(parked, hs, h)
    if inp.body_horizon is not None:  # a prediction that holds only so far (escape.lead)
        bh = inp.body_horizon[j]
        horizon = npf.where(np.isnan(bh), horizon, np.minimum(horizon, bh))
    scale = npf.where(recip, 2.0, 1.0)
    D2 = d[:, 0] ** 2 + d[:, 1] ** 2
    g = spread_growth(growth(parked, scale, p), inp, j, recip | parked, p)
    if not partners:  # vb + 0.0 is vb bit for bit (a -0.0 becomes 0.0 alike)
        offset = vb + 0.0
        return Prediction(i, d, scale, offset, touch, standing, parked, horizon,
                          np.hypot(e[:, 0], e[:, 1]), half,
                          0.5 * D * np.maximum(D - touch, 0.0), R, D2, g, partner,
                          *dead_ends(inp, i, plans, standing),
                          goal_rows(inp, i, j, e, plans, standing, p))
    if p["partner_growth_fade"]:
        keep = partner_course(inp, i, j)  # how far each partner keeps a course of its own
        fade = 1.0 - keep * (1.0 - growth_share(d, w0, D2, R, g, horizon))
        g = npf.where(recip, g * fade, g)
    offset = vb + npf.where(recip[:, None], vi, 0.0)
    if float(p["partner_side"]) != 0.0:  # partners only: others' bits kept
        vs = None if inp.body_vspread is None else inp.body_vspread[j]
        lean = side_shift(d, D, w0, R, float(p["partner_side"]), float(p["partner_side_time"]),
                          bool(p["partner_side_keep"]), vs)
        offset = npf.where(recip[:, None], offset + lean, offset)
    return Prediction(i, d, scale, offset, touch, standing, parked, horizon,
                      np.hypot(e[:, 0], e[:, 1]), half, 0.5 * D * np.maximum(D - touch, 0.0),
                      R, D2, g, partner, *dead_ends(inp, i, plans, standing),
                      goal_rows(inp, i, j, e, plans, standing, p))


def person_pairs(inp: PlannerInput, j: np.ndarray) -> np.ndarray:
    """(p,) bool: the pairs whose body is a person (``PlannerInput.body_person``; rows
    appended after it, virtual discs, are no one)."""
    out = np.zeros(len(j), bool)
    if inp.body_person is not None:
        keep = j < len(inp.body_person)
        out[keep] = inp.body_person[j[keep]]
    return out


def goal_rows(inp: PlannerInput, i: np.ndarray, j: np.ndarray, e: np.ndarray,
              plans: np.ndarray, standing: np.ndarray, p: Mapping[str, Any]
              ) -> np.ndarray | None:
    """``goal_first``: (p, 3) per pair the agent's goal - q (e) and |e|^2 - r^2 (r its
    radius: > 0 while its body does not cover the goal), that term -1 where the rule does
    not hold (a body that plans, stands or is no person, an agent on its goal); None if
    it holds for none (the same bits as without the rule)."""
    if p["goal_first"] is None or inp.body_person is None:
        return None
    r = inp.radius[i]
    gcc = (e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1]) - r * r
    on = person_pairs(inp, j) & ~plans & ~standing & (gcc > 0)
    if not npf.count_nonzero(on):
        return None
    out = np.empty((len(i), 3))
    out[:, 0], out[:, 1] = e[:, 0], e[:, 1]
    out[:, 2] = npf.where(on, gcc, -1.0)
    return out


def dead_ends(inp: PlannerInput, i: np.ndarray, plans: np.ndarray, standing: np.ndarray
              ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(dead, wall_room): the pairs whose candidates may end at the bounds (a moving body
    that does not plan: it comes on while the agent stands at a wall; a partner, pinned
    or not, avoids too), and each pair's agent's room to its bounds
    (``Prediction.wall_room``); (None, None) without bounds."""
    if inp.bounds is None or not npf.count_nonzero(np.isfinite(inp.bounds)):  # none, or a torus
        return None, None
    b = np.asarray(inp.bounds, float)
    r, q = inp.radius[i][:, None], inp.q[i]
    # the columns (x0 + r) - x, (y0 + r) - y, (x1 - r) - x, (y1 - r) - y, as two blocks
    room = npf.concatenate([(b[0] + r) - q, (b[1] - r) - q], axis=1)
    return ~plans & ~standing, room


def pinned(inp: PlannerInput, j: np.ndarray, d: np.ndarray, D: np.ndarray, w0: np.ndarray,
           R: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """``partner_room``: (p,) bool, partners whose room to the bounds along the way they
    avoid to is under ``partner_room`` R. That way is the left normal n of the line d to
    the partner (the partner passes on the agent's left, as ``partner_side`` leans), or -n
    once the present course misses by more than R the other way (where
    ``partner_side_keep`` turns the lean round; without a lean, the side of the miss);
    D = |d|, w0 the pair's relative velocity."""
    sa = np.sqrt(w0[:, 0] * w0[:, 0] + w0[:, 1] * w0[:, 1])
    m = (d[:, 1] * w0[:, 0] - d[:, 0] * w0[:, 1]) / np.maximum(sa, 1e-12)
    turn = -R if float(p["partner_side"]) != 0.0 else 0.0
    s = npf.where(m > turn, 1.0, -1.0) / np.maximum(D, 1e-12)
    room = ray_room(inp.body_q[j], inp.body_r[j], -d[:, 1] * s, d[:, 0] * s, inp.bounds)
    return room < float(p["partner_room"]) * R


def ray_room(q: np.ndarray, r: np.ndarray, nx: np.ndarray, ny: np.ndarray,
             bounds: np.ndarray) -> np.ndarray:
    """(p,) how far discs (centres q, radii r) can move along the unit (nx, ny) before they
    touch the bounds (inf along a periodic axis, whose bounds are infinite); the two axes
    as the rows of (2, p) arrays, each step one call for both."""
    lo, hi = (np.asarray(b, float)[:, None] for b in bounds)  # (2, 1)
    n = np.empty((2, len(q)))
    n[0], n[1] = nx, ny
    wall = npf.where(n > 0, hi - r, npf.where(n < 0, lo + r, np.inf))
    along = n != 0
    t = (wall - q.T) / npf.where(along, n, 1.0)
    t = npf.where(along, t, np.inf)
    return np.maximum(np.minimum(t[0], t[1]), 0.0)  # min(inf, tx) is tx: out's first min


def side_shift(d: np.ndarray, D: np.ndarray, w0: np.ndarray, R: np.ndarray, side: float,
               lead: float, keep: bool = False, vs: np.ndarray | None = None) -> np.ndarray:
    """``partner_side``: (p, 2) added to a partner's apex offset, along the left normal of
    the line d to it, so the predicted relative velocity leans to the agent's right and
    passing on the right costs less than passing on the left. The partner, seeing the
    agent along -d with the opposite relative velocity, adds the opposite vector: both
    predict the same relative motion, so the convention holds without a word between
    them. The shift is ``side`` m/s times cos^2 of the angle between the pair's present
    relative velocity w0 and d (a convention for pairs meeting head-on: a crossing pair's
    sides are set by the geometry), times min(1, t / ``partner_side_time``), t the time
    until the disc R at the present closing speed (the side is chosen early; near
    contact the prediction is the plain one, so the lean eats no clearance there); 0 for
    a pair not closing in. Exact sensing lets it lean nearer, but with estimated
    velocities that touched (tools/seed_robustness.py --sensing noisy). ``keep``
    (``partner_side_keep``) scales it by clip(1 + m / R, -1, 1), m the miss of the
    present course on the lean's side, less its doubt 2 D vs / |w0| where ``vs`` (the
    partners' velocity spreads) is given."""
    b0 = d[:, 0] * w0[:, 0] + d[:, 1] * w0[:, 1]
    sa = np.sqrt(w0[:, 0] * w0[:, 0] + w0[:, 1] * w0[:, 1])
    tg = np.maximum(D - R, 0.0) * D / npf.where(b0 > 0, b0, 1.0)
    cos = np.maximum(b0, 0.0) / np.maximum(sa * D, 1e-12)
    f = npf.where(b0 > 0, np.minimum(1.0, tg / lead), 1.0) * cos * cos
    if keep:  # ``partner_side_keep``: m, the present course's miss on the lean's side
        m = (d[:, 1] * w0[:, 0] - d[:, 0] * w0[:, 1]) / np.maximum(sa, 1e-12)
        if vs is not None:  # only the part of the miss its velocity's spread resolves
            m = np.sign(m) * np.maximum(np.abs(m) - 2.0 * D * vs / np.maximum(sa, 1e-12), 0.0)
        f = f * npf.clip(1.0 + m / R, -1.0, 1.0)
    k = side * f / np.maximum(D, 1e-12)
    out = np.empty((len(D), 2))  # np.stack's columns, without its wrappers
    np.multiply(-d[:, 1], k, out=out[:, 0])
    np.multiply(d[:, 0], k, out=out[:, 1])
    return out


def growth(parked: np.ndarray, scale: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """Per pair, how fast the enlarged disc grows: ``margin_growth``
    (``margin_growth_partner`` for a partner), 0 for a parked body."""
    gp = p["margin_growth"] if p["margin_growth_partner"] is None else p["margin_growth_partner"]
    if float(gp) == float(p["margin_growth"]):  # one rate: the inner choice is moot
        return npf.where(parked, 0.0, float(gp))
    return npf.where(parked, 0.0, npf.where(scale > 1.0, float(gp), float(p["margin_growth"])))


def spread_growth(g: np.ndarray, inp: PlannerInput, j: np.ndarray, skip: np.ndarray,
                  p: Mapping[str, Any]) -> np.ndarray:
    """The growth rates g with ``spread_growth`` standard deviations of each body's
    estimated velocity added (at most ``spread_growth_max``), but for the pairs ``skip``
    (partners, which avoid too, and parked bodies): the cones extrapolate the estimate,
    and the body may move as far off it as its spread says. g itself without spreads."""
    k = float(p["spread_growth"])
    if inp.body_vspread is None or k == 0.0:
        return g
    add = k * np.minimum(inp.body_vspread[j], float(p["spread_growth_max"]))
    return npf.where(skip, g, g + add)


def growth_share(d: np.ndarray, w0: np.ndarray, D2: np.ndarray, R: np.ndarray,
                 g: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``partner_growth_fade``: the share of a partner's disc growth g. On the pair's
    present course (relative velocity w0) the closest approach, ``miss`` at time t, is
    set against the disc grown until then, R + G with G = g min(t, h): the share is 1 for
    miss <= R, 0 for miss >= R + G (the course passes clear of the grown disc), linear
    between; 0 for a pair not closing in. A partner that shares the avoidance does not
    turn toward an agent it already passes clear of, so its disc need not grow over that
    course (oncoming lanes in a corridor); on a collision course which way it turns is
    unknown, and the disc grows as before."""
    a0 = w0[:, 0] * w0[:, 0] + w0[:, 1] * w0[:, 1]
    b0 = w0[:, 0] * d[:, 0] + w0[:, 1] * d[:, 1]
    closing = (b0 > 0) & (a0 > 0)
    a0 = npf.where(closing, a0, 1.0)
    miss = np.sqrt(np.maximum(D2 - b0 * b0 / a0, 0.0))
    G = g * np.minimum(b0 / a0, h)
    share = npf.where(G > 0, (R + G - miss) / npf.where(G > 0, G, 1.0), 1.0 * (miss <= R))
    return npf.where(closing, np.minimum(1.0, np.maximum(0.0, share)), 0.0)


def partner_course(inp: PlannerInput, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(p,) per pair, how far ``partner_growth_fade`` may trust partner j's present
    course: its speed over agent i's top speed, at most 1 (what a body's own state says:
    another agent's goal and limits are its own). A partner under way keeps its course
    unless it meets a threat, which the share already reads; one held up (crawling, or
    standing in a jam) will move whichever way frees it as soon as it can, so its disc
    grows whole: in a packed jam the grown discs of standing partners are what makes
    waiting cost something, and without them a jam stands for good (RVO2's Circle-250)."""
    vj = inp.body_v[j]
    sp = np.sqrt(vj[:, 0] * vj[:, 0] + vj[:, 1] * vj[:, 1])
    return np.minimum(1.0, sp / np.maximum(inp.max_speed[i], 1e-12))


def heading_order(headings: int) -> np.ndarray:
    """Steps of 2 pi / headings from the APF direction, 0, -1, +1, -2, +2, ...: among equal
    costs the smaller turn wins, and the right-hand one (clockwise) before the left. This is
    the deterministic tie-break of exactly symmetric meetings: pass on the right."""
    k = np.arange(1, headings)
    steps = npf.where(k % 2 == 1, -(k + 1) // 2, k // 2)
    return np.r_[0, steps]


@cache
def rotations(headings: int, warp: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The cos and sin of the ``heading_order`` rotations, once per ``headings`` and
    ``warp`` (shared by every step: never written). Step k turns by 2 pi k / headings,
    but within the front quarter, |k| < q = headings / 4, by (pi / 2) (k / q) ** warp:
    finer near the APF direction, where the deviation is small and the choice between two
    close ways out is made; from 90 degrees on the even steps are kept (the even set's
    headings along the walls of a corner were the way out of robots parked there:
    ``corner_goals`` seed 20 was run over with the whole circle warped)."""
    k = heading_order(headings)
    th = 2 * np.pi * k / headings
    if warp != 1.0:  # the front quarter turns warped; from 90 degrees on, evenly
        s = k / (headings / 4)
        th = npf.where(np.abs(s) < 1, 0.5 * np.pi * np.sign(s) * np.abs(s) ** warp, th)
    return np.cos(th), np.sin(th)


@cache
def levels(speeds: int) -> np.ndarray:
    """The speed fractions 1/speeds .. 1 of the candidates (shared: never written)."""
    return np.arange(1, speeds + 1) / speeds


def directions(inp: PlannerInput, v_apf: np.ndarray, headings: int,
               warp: float | np.ndarray = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 2) unit of v_apf's direction (the goal's, for an agent the field leaves at rest)
    and the cos and sin of the ``headings`` rotations from it, in ``heading_order``
    (``rotations``' ``warp``; (n,) a warp per agent: (n, headings) rotations)."""
    sp = np.hypot(v_apf[:, 0], v_apf[:, 1])
    base = npf.where((sp > 1e-9)[:, None], v_apf, inp.goal - inp.q)
    bl = np.hypot(base[:, 0], base[:, 1])
    u = npf.where((bl > 0)[:, None], base / npf.where(bl > 0, bl, 1.0)[:, None], [1.0, 0.0])
    if np.ndim(warp) == 0:
        return (u, *rotations(headings, float(warp)))  # rotations of u: no trig per agent
    return (u, *agent_rotations(headings, np.asarray(warp, float)))


def agent_rotations(headings: int, warp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, headings) cos and sin of each agent's ``rotations`` at its own ``warp``."""
    cos, sin = np.empty((len(warp), headings)), np.empty((len(warp), headings))
    # the values as a set, not np.unique: its first call imports numpy.ma (18 ms CPU, in
    # a small world's step: numba's early choice read it as the step's work)
    for w in set(warp.tolist()):  # one or two values: not a loop over agents
        rows = warp == w
        cos[rows], sin[rows] = rotations(headings, float(w))
    return cos, sin


def person_warps(person: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """(n,) each agent's ``heading_warp``: the warp for one that a walking body that does
    not plan threatens (``person``, as ``commit_person`` reads it), even spacing (1) for
    the others: among partners, which share the avoidance, the warp touched under noisy
    sensing (``tools/seed_robustness.py --sensing noisy --seeds 36``: 211 of 216, 216
    evenly)."""
    return npf.where(person, float(p["heading_warp"]), 1.0)


def candidates(inp: PlannerInput, v_apf: np.ndarray, headings: int, speeds: int,
               dirs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
               warp: float | np.ndarray = 1.0) -> np.ndarray:
    """(n, K, 2): v_apf, standing still, then ``headings`` x ``speeds`` velocities spread
    from v_apf's direction (``directions`` with ``warp``; ``dirs``: its result, if the
    caller has it, which ``deviation`` reuses)."""
    n = inp.n
    u, cos, sin = directions(inp, v_apf, headings, warp) if dirs is None else dirs
    ct, st = (cos, sin) if cos.ndim == 2 else (cos[None, :], sin[None, :])
    ux, uy = u[:, 0:1], u[:, 1:2]
    lev = inp.max_speed[:, None] * levels(speeds)[None, :]
    buf = np.empty((2, n, 2 + headings * speeds))  # x and y planes: cand[..., 0] contiguous
    buf[:, :, 0] = v_apf.T
    buf[:, :, 1] = 0.0
    for plane, unit in ((buf[0], ux * ct - uy * st), (buf[1], uy * ct + ux * st)):
        np.multiply(unit[:, :, None], lev[:, None, :],  # the x and y planes, not agents
                    out=plane[:, 2:].reshape(n, headings, speeds))
    return buf.transpose(1, 2, 0)


TIE = 1e-9  # costs this close are a tie, whatever the rounding of each agent's own frame


class Choice(NamedTuple):
    """The union escape's decision for every agent of a step."""

    best: np.ndarray  # (n,) index of the chosen candidate (0: v_apf itself)
    v_star: np.ndarray  # (n, 2) the chosen velocity
    act: np.ndarray  # (p,) pairs whose cone v_star lies in within the horizon
    R: np.ndarray  # (p,) each pair's enlarged radius
    n_cones: np.ndarray  # (n,) cones holding v_apf within the horizon
    n_inside: np.ndarray  # (n,) enlarged discs the agent is inside


def hot_input(inp: PlannerInput, h: np.ndarray) -> PlannerInput:
    """The agents h alone (their rows of the per-agent fields): a shallow copy with those
    fields replaced (``dataclasses.replace`` runs the whole constructor, microseconds that
    count in a small world's step)."""
    sub = object.__new__(PlannerInput)
    sub.__dict__.update(inp.__dict__)
    sub.q, sub.v, sub.goal = inp.q[h], inp.v[h], inp.goal[h]
    sub.radius, sub.max_speed, sub.self_body = inp.radius[h], inp.max_speed[h], inp.self_body[h]
    sub.steer = None if inp.steer is None else inp.steer.rows(h)
    return sub
