"""APF-CC's cone force chosen against the union of all cones (``escape: "union"``).

The paper's F_CC adds one tangent-normal push per cone. With several cones at once (a
crowd) those pushes can steer the command into a third cone or cancel out, and a constant
push of size mu cannot brake. Here the fusion stays ``F = F_att + F_rep + F_CC``, but F_CC
is found against every cone at once: it is the step that takes the APF command
``v_apf = clip(F_att + F_rep, max_speed)`` to the best velocity of a fixed candidate set
(``headings`` x ``speeds`` around v_apf, v_apf itself, and standing still), scored as one
(pairs x candidates) array:

    cost(c) = |c - v_apf|_lateral                        stay with what the field asks
            + commit * (-(g x (c - v_apf)) sin(g, v))+   keep to the side already taken
            + w_ttc * sum_cones (1/ttc(c) - 1/horizon)+  urgency of entering the cones
            + inf if c may touch a body within dt        never into a body this step

|e|_lateral weights the part of e across v_apf's direction by ``lateral`` (turning gives
up less progress than braking as far). g is the goal's direction (repulsion does not turn
it, as it turns v_apf's), v the agent's own velocity (``PlannerInput.v``, the last choice
as the body carried it out), g x e > 0 for e on g's left, and a turn of v under about 1
degree is on no side (``numpy_path.SIDE``: rounding must not break the keep-right tie of
a symmetric meeting): a candidate lying further than v_apf toward the other side than v
pays for how far, in proportion to how far v itself turned. Without that hysteresis two
ways out of nearly equal cost, left and right of a body (a door jamb, seen as a disc at
its nearest point; an agent met head-on in a corridor), swap places as the agent moves
and its repulsion flicks on and off, and it turns back and forth on the spot; with it the
other side must be better by that margin, yet an urgency larger than it still turns the
agent at once. Speed along g costs nothing extra, and v_apf itself never pays, so away
from every cone it is still the best candidate: the term only chooses between ways out.

ttc(c) is the time until c carries the agent onto a body's enlarged disc, the body moving
on at its current velocity (the velocity obstacle of van den Berg et al.; the sampled cost
is that of RVO2's first version and of time-to-collision forces, Karamouzas et al. 2014);
in a world with bounds c stops where it meets them, and a moving body that does not plan
comes on (``numpy_path.dead_end_rate``: fleeing into a corner is no way out).
The step guard checks a body's straight motion over dt; against a partner that plans too
(``guard_reciprocal``), whose choice this step cannot be predicted, the agent keeps to its
half of the surface gap instead, so two agents that both do cannot touch at any dt. The
guard is strict (unless every candidate fails it, and even then for the walls and the
bodies that stand for good, which standing still never fails): no urgency, however large,
buys a touch.
When v_apf lies in no cone within the horizon it is its own best candidate and F_CC = 0:
away from everybody the planner is the APF. Braking is part of the set (slower speeds, and
zero), so an agent slows, waits or backs off when no full-speed way out exists.

Each choice but the dead end is a parameter of ``apfcc`` (see ``apfcc.APFCC_PARAMS``). No
Python loop over agents or pairs: only over memory blocks of about ``block`` pairs. With
numba installed the same choice runs as fused kernels (``numba_path.choose_numba``, bit for bit
``numpy_path.choose_numpy``) once the work pays for them (``fastpath.pays``: at least
``NUMBA_PAIRS`` pairs in a step, or any once numba's cache holds them).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import cache
from typing import Any

import numpy as np

from apfcc2d import fastpath
from apfcc2d import npfast as npf
from apfcc2d.planners.cones import tangent_normals
from apfcc2d.planners.contract import PlannerInput, PlannerOutput, clip_norm
from apfcc2d.planners.escape.common import Choice, body_plans
from apfcc2d.planners.escape.numpy_path import choose_numpy
from apfcc2d.planners.escape.rollout import steer_choice
from apfcc2d.planners.escape.steer_guard import brake_to_turn

# pairs in a step from which the kernels may pay a compile (a cold numba cache: about
# fastpath.COMPILE_S) as well as their load
NUMBA_PAIRS = 64
# the floor once numba's cache holds the fused kernel: the kernels beat numpy at every size
# measured (12 pairs as at 240, docs/benchmarks.md), so only the load decides
# (``fastpath.pays``): a long small world (``corner_goals``' 1200 steps) pays it back
WARM_PAIRS = 1


def arrive_attraction(inp: PlannerInput, arrive: float) -> np.ndarray:
    """``arrive``: attraction as a speed profile, max_speed toward the goal, ramping to 0
    only within ``arrive`` metres (eq. 5's -k e crawls over its last few metres)."""
    e = inp.goal - inp.q
    dist = np.hypot(e[:, 0], e[:, 1])
    s = inp.max_speed * np.minimum(1.0, dist / arrive)
    return e * (s / np.maximum(dist, 1e-12))[:, None]


_KERNELS = "apfcc2d.planners.escape.numba_path"


@cache
def _fused_kernel() -> Callable[..., Any] | None:
    """``numba_path.choose_numba`` where ``fastpath`` allows it: ``choose_numpy``'s
    choices, bit for bit, many times faster."""
    return fastpath.kernel(_KERNELS, "choose_numba")


def _floor() -> int:
    """The union escape's floor for numba (``fastpath.pays``): ``WARM_PAIRS`` once numba's
    cache holds its fused kernel, else ``NUMBA_PAIRS``: a small world never compiles."""
    if not fastpath.numba_allowed() or not fastpath.cached(_KERNELS, "_choose_serial"):
        return NUMBA_PAIRS
    return WARM_PAIRS


@cache
def _ends_kernel() -> Callable[..., Any] | None:
    """``numba_path.cone_ends``: the cones for the video, numpy's bits in one pass."""
    return fastpath.kernel(_KERNELS, "cone_ends")


def union_escape(inp: PlannerInput, f_att: np.ndarray, f_rep: np.ndarray, i: np.ndarray,
                 j: np.ndarray, d: np.ndarray, p: Mapping[str, Any],
                 gaps: np.ndarray | None = None) -> PlannerOutput:
    """F = F_att + F_rep + F_CC with F_CC chosen against the union of the cones (``gaps``:
    the agents' ``bounds.wall_gaps``, if the caller measured them)."""
    F = f_att + f_rep
    v_apf = clip_norm(F, inp.max_speed)
    if len(i) > 1 and npf.count_nonzero(i[1:] < i[:-1]):  # rows by agent, for per-agent reductions
        order = np.argsort(i, kind="stable")
        i, j, d = i[order], j[order], d[order]
    guard = bool(p["step_guard"]) and inp.dt > 0
    floor = _floor()
    fused = _fused_kernel() if fastpath.pays(len(i), floor) else None
    args = (inp, v_apf, i, j, d, p, guard)
    if fused is not None:  # one layout for the kernels (the dense pairs are views): one
        i, j = np.ascontiguousarray(i), np.ascontiguousarray(j)  # load each, not two
        c = fused(inp, v_apf, i, j, d, p, guard, gaps)
    elif len(i) >= floor and fastpath.numba_allowed():
        c = fastpath.timed(choose_numpy, *args, gaps)  # numpy's time counts toward numba
    else:
        c = choose_numpy(*args, gaps)
    f_cc = npf.where((c.best == 0)[:, None], 0.0, c.v_star - F)
    if (inp.steer is not None and p["rollout_step"] is not None
            and npf.count_nonzero(inp.steer.steered)):
        f_cc[inp.steer.steered] = 0.0  # v_apf, unless its rollout is threatened
        rows, u = steer_choice(inp, v_apf, i, j, d, p, guard)
        f_cc[rows] = u - F[rows]
    if guard and inp.steer is not None:  # the command as the steered really drive it
        cmd = F + f_cc
        braked = brake_to_turn(inp, cmd, i, j, d, p, gaps)
        if braked is not cmd:
            f_cc = braked - F
    out = PlannerOutput(command=F + f_cc, f_att=f_att, f_rep=f_rep, f_cc=f_cc,
                        n_cones=c.n_cones, n_inside=c.n_inside)
    if npf.count_nonzero(c.act):  # the cones the chosen velocity still lies in, for the video
        out.cone_i, out.cone_a, out.cone_b = _cones(inp, i, j, d, c, fused is not None)
    return out


def _cones(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray, c: Choice,
           fused: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The agents and tangent points of the cones ``c.act`` (through ``cone_ends`` where
    the fused kernel ran: numba is loaded, and it gives the same bits)."""
    ends = _ends_kernel() if fused else None
    if ends is not None:
        return ends(i, j, d, c.R, c.act, inp.body_q)
    a, jj, R = i[c.act], j[c.act], c.R[c.act]
    right, left = tangent_normals(d[c.act], R)
    return a, inp.body_q[jj] + R[:, None] * right, inp.body_q[jj] + R[:, None] * left


def closing_pairs(inp: PlannerInput, i: np.ndarray, j: np.ndarray, d: np.ndarray,
                  D: np.ndarray | None = None) -> np.ndarray:
    """``rep_closing_only``: each pair's weight on its repulsion, 0 for a body the agent
    does not close in on (one passing by or moving away does not deflect it). For a
    partner that plans too the weight is the cosine between the relative velocity and the
    line to it: a 0/1 test flicked on and off every step as two agents passed (each push
    turns the pair from closing to opening), and they zig-zagged past each other. Any other
    body closing in keeps the whole push: against people blind to the robot the cosine
    cost CrowdNav++ collisions (2 more of its 250 cases, docs/crowdnav.md). ``D``: |d|
    where the caller has it."""
    w = inp.v[i] - inp.body_v[j]
    num = np.einsum("pc,pc->p", w, d)
    den = np.hypot(w[:, 0], w[:, 1]) * (np.hypot(d[:, 0], d[:, 1]) if D is None else D)
    cos = np.maximum(num, 0.0) / np.maximum(den, 1e-300)
    return npf.where(body_plans(inp)[j], cos, 1.0 * (num > 0))
