"""The planner contract: arrays in, arrays out, and a registry of named planners.

A planner is a pure function of numpy arrays. It never sees pymunk, OpenCV or files, so
the same function runs in the simulator, in tests against a scalar reference, and in a
user's notebook.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from apfcc2d import plugins


@dataclass(frozen=True)
class Capsules:
    """Polygons and polylines as capsules in world coordinates this step
    (``planners.capsules``): segment a-b grown by r, the endpoints' velocities (omega x r
    included), and the (agent, capsule) pairs within sensing range. Always present: a world
    of circles has none (``Capsules.none()``), so planners test ``len``, never None."""

    a: np.ndarray  # (c, 2)
    b: np.ndarray  # (c, 2)
    r: np.ndarray  # (c,)
    va: np.ndarray  # (c, 2)
    vb: np.ndarray  # (c, 2)
    own_b: np.ndarray  # (c,) bool: endpoint b is no other capsule's a
    prev: np.ndarray  # (c,) the capsule ending where this one starts, or -1
    pair_i: np.ndarray  # (pc,) agent (index into this call's agents)
    pair_c: np.ndarray  # (pc,) capsule
    #: each pair's closest point on its segment and that point's parameter, as the
    #: simulator's capsule search measured them (``closest_points`` of these very rows:
    #: not measured twice); None: ``virtual_discs`` measures them
    near: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @classmethod
    def none(cls) -> Capsules:
        z2, z = np.zeros((0, 2)), np.zeros(0, np.intp)
        return cls(z2, z2, np.zeros(0), z2, z2, np.zeros(0, bool), z, z, z)

    def __len__(self) -> int:
        return len(self.r)


#: a bicycle, which cannot turn standing, drives at least |u| times this while it turns
#: toward a command behind it (``sim.kinematics.drive``; the planners' own model of it too)
BICYCLE_CREEP = 0.25

#: rad: a command within this of the robot's back is turned toward the way the robot
#: already turns, when it turns on the spot (``turn_way``)
TURN_KEEP = 0.25

#: m/s: the speed of a command that only turns the robot (``escape.steer_guard``): the
#: drive reads its direction and drives |u| cos e, at most this; a robot no faster turns
#: on the spot (``turn_way``)
TURN_ONLY = 1e-6


def turn_way(e: np.ndarray, omega: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """The heading error e (wrapped to [-pi, pi)) taken the way the robot already turns
    (its turn rate omega) when the command is within ``TURN_KEEP`` of its back and the
    robot turns on the spot (|speed| <= ``TURN_ONLY``). Without it a command near the back
    flipped sides with a few degrees of change: a unicycle facing a wall, told by turns to
    go back and to go on (``social_narrow_hallway``, seed 1, noisy), turned 0.1 rad one
    way and back every step for the rest of the run. Only on the spot: a disc turning
    where it stands covers the same ground either way, so the longer way is as safe as the
    shorter; a robot still moving brakes along an arc that bends the way it turns, which
    the way kept would change untested (``warehouse`` seed 1, noisy unicycle: kept at 1.2
    m/s, robot d took another aisle and met a cart)."""
    other = e - np.copysign(2.0 * np.pi, e)
    keep = ((omega * e < 0.0) & (np.abs(other) <= np.pi + TURN_KEEP)
            & (np.abs(speed) <= TURN_ONLY))
    return np.where(keep, other, e)


@dataclass(frozen=True)
class Steering:
    """What a planner knows of its agents' own steering (``sim.kinematics``), per agent of
    the call: the state the engine drives from and the limits it holds them to. Holonomic
    rows have ``steered`` False (their other values mean nothing)."""

    steered: np.ndarray  # (n,) bool: the agent has a heading of its own
    heading: np.ndarray  # (n,) rad
    speed: np.ndarray  # (n,) forward speed now (m/s; negative: reversing)
    omega: np.ndarray  # (n,) turn rate now (rad/s)
    v_max: np.ndarray  # (n,) forward speed limit (m/s)
    reverse: np.ndarray  # (n,) bool: may drive backwards, down to -v_max
    omega_max: np.ndarray  # (n,) turn-rate limit (rad/s; inf: none)
    a_max: np.ndarray  # (n,) forward acceleration limit (m/s^2)
    gain: np.ndarray  # (n,) heading error to turn rate (1/s)
    wheel_base: np.ndarray  # (n,) m
    steer_max: np.ndarray  # (n,) a bicycle's steering limit (rad; 0: not a bicycle)
    wheel_max: np.ndarray  # (n,) a diff drive's wheel speed limit (m/s; inf: not one)

    def rows(self, sel) -> Steering:
        return Steering(**{k: v[sel] for k, v in self.__dict__.items()})


@dataclass
class PlannerInput:
    """Everything a planner may know about one step, for a group of n agents.

    Bodies are every agent and obstacle of the world (m of them). Pairs name the bodies
    within sensing range of each agent: ``pair_i`` indexes the n agents of this call,
    ``pair_j`` the m bodies; an agent is never paired with its own body.
    """

    q: np.ndarray  # (n, 2) agent positions
    v: np.ndarray  # (n, 2) agent velocities
    goal: np.ndarray  # (n, 2)
    radius: np.ndarray  # (n,)
    max_speed: np.ndarray  # (n,)
    body_q: np.ndarray  # (m, 2)
    body_v: np.ndarray  # (m, 2)
    body_r: np.ndarray  # (m,)
    pair_i: np.ndarray  # (p,) int
    pair_j: np.ndarray  # (p,) int
    self_body: np.ndarray  # (n,) int: each agent's own index among the m bodies
    bounds: np.ndarray | None = None  # (2, 2) [min, max] of the world's walls, if any
    dt: float = 0.0  # the planner period (s)
    #: (m,) bool: bodies that plan too (agents), so they share the avoidance; None: the
    #: agents of this call
    body_agent: np.ndarray | None = None
    #: polygons and polylines as capsules this step (empty in a world of circles)
    caps: Capsules = field(default_factory=lambda: Capsules.none())
    #: (m',) for bodies appended as virtual discs (``shapes.with_virtual_discs``): the
    #: capsule each stands for; -1 for real bodies. None: no virtual discs.
    body_capsule: np.ndarray | None = None
    #: (m,) bool: bodies that are polygons or polylines (seen through the capsules, not as
    #: discs); None in a world of circles
    body_is_shape: np.ndarray | None = None
    #: (m,) seconds a body's constant-velocity prediction holds (NaN: the planner's own
    #: horizon); set for the predicted discs of ``escape.lead``; None: every body NaN
    body_horizon: np.ndarray | None = None
    #: (m,) in a periodic world, the body each row is an image of across the seam (-1 for
    #: the bodies themselves, and for virtual discs); None: no images this step
    body_image_of: np.ndarray | None = None
    #: the agents' own steering (heading, speed, limits) when any is steered; None: all
    #: holonomic
    steer: Steering | None = None
    #: (m,) 1-sigma spread of each body's velocity as perceived (m/s; 0: known exactly),
    #: from its track (``sim.sensors``): how far a course read from it can be trusted;
    #: None: every velocity exact
    body_vspread: np.ndarray | None = None
    #: (m,) bool: bodies that are people (the world's pedestrians, and the tracks of
    #: them), which stand together in groups (``escape.groups``); None: no one is known
    #: to be a person
    body_person: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.q.shape[0])


@dataclass
class PlannerOutput:
    """The command of every agent and the terms it was made of (recorded and drawn)."""

    command: np.ndarray  # (n, 2) force, or velocity under velocity control
    f_att: np.ndarray  # (n, 2)
    f_rep: np.ndarray  # (n, 2)
    f_cc: np.ndarray  # (n, 2)
    n_cones: np.ndarray  # (n,) int: cones that contained the tested velocity
    n_inside: np.ndarray  # (n,) int: pairs closer than the enlarged radius
    cone_i: np.ndarray = field(default_factory=lambda: np.zeros(0, np.intp))  # active cones
    cone_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # tangent points
    cone_b: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @classmethod
    def zeros(cls, n: int) -> PlannerOutput:
        z = np.zeros((n, 2))
        return cls(z, z.copy(), z.copy(), z.copy(), np.zeros(n, np.int64), np.zeros(n, np.int64))

    def put(self, idx: np.ndarray, part: PlannerOutput) -> None:
        """Write a planner group's per-agent rows (cones are joined by the caller)."""
        for name in ("command", "f_att", "f_rep", "f_cc", "n_cones", "n_inside"):
            getattr(self, name)[idx] = getattr(part, name)


PlannerFn = Callable[[PlannerInput, Mapping[str, Any]], PlannerOutput]


@dataclass(frozen=True)
class Param:
    """One planner parameter: its default, its JSON Schema, and what it means."""

    default: Any
    schema: dict[str, Any]
    doc: str


@dataclass(frozen=True)
class PlannerInfo:
    name: str
    fn: PlannerFn
    params: Mapping[str, Param]
    doc: str
    #: "force" planners output a force-like vector; the engine clips it to max_force or,
    #: under velocity control, to max_speed. "velocity" planners output a velocity always.
    #: A function of the parameters when that depends on them.
    output: str | Callable[[Mapping[str, Any]], str] = "force"
    #: planners that keep state between steps: ``factory(params)`` returns the function for
    #: one simulation (called once per run and planner group)
    factory: Callable[[Mapping[str, Any]], PlannerFn] | None = None

    def output_for(self, params: Mapping[str, Any]) -> str:
        return self.output(params) if callable(self.output) else self.output

    def make(self, params: Mapping[str, Any]) -> PlannerFn:
        return self.factory(params) if self.factory is not None else self.fn


_REGISTRY: dict[str, PlannerInfo] = {}


def register_planner(
    name: str,
    fn: PlannerFn | None,
    params: Mapping[str, Param] | None = None,
    doc: str = "",
    output: str | Callable[[Mapping[str, Any]], str] = "force",
    factory: Callable[[Mapping[str, Any]], PlannerFn] | None = None,
    replace: bool = False,
) -> PlannerInfo:
    """Make ``name`` usable as ``planner.type`` in world files (and on the command line).

    Give ``fn`` for a pure planner (a function of its input alone: a simulation may give
    an equal input's last output again instead of calling it, ``sim.plan_memo``), or
    ``factory`` for one that keeps state per run. A name
    that is taken is refused unless ``replace`` is true (a silent overwrite would change
    what every world naming it means).
    """
    if name in _REGISTRY and not replace:
        raise ValueError(f"planner {name!r} is already registered (pass replace=True to "
                         "replace it)")
    if not callable(output) and output not in ("force", "velocity"):
        raise ValueError("output must be 'force' or 'velocity'")
    if (fn is None) == (factory is None):
        raise ValueError("give exactly one of fn and factory")
    info = PlannerInfo(name, fn, dict(params or {}), doc, output, factory)
    _REGISTRY[name] = info
    return info


PLUGINS = "apfcc2d.planners"  # the entry-point group of other packages' planners


def _adopt(name: str, obj: Any) -> None:
    """A plugin's planner function that did not register itself: register it under its
    entry point's name, with its ``params``, ``output`` and docstring if it has them."""
    if isinstance(obj, PlannerInfo):
        _REGISTRY[name] = obj
        return
    if not callable(obj):
        raise TypeError(f"{obj!r} is neither a planner function nor a PlannerInfo")
    doc = (obj.__doc__ or "").strip().split("\n")[0]
    register_planner(name, obj, getattr(obj, "params", None), doc,
                     getattr(obj, "output", "force"))


def get_planner(name: str) -> PlannerInfo:
    """The planner registered as ``name`` (built-in, registered in Python, or a plugin)."""
    return plugins.lookup(PLUGINS, _REGISTRY, _adopt, name, "planner")


def planner_names() -> list[str]:
    """Every registered planner name, installed plugins included."""
    return plugins.names(PLUGINS, _REGISTRY, _adopt)


DEFAULT_SENSING = 10.0  # m, for planners that name no range of their own


def sensing_range(params: Mapping[str, Any]) -> float:
    """How far (surface gap) a planner with these parameters sees: ``sensing_range``, else
    ``d_rep``, else DEFAULT_SENSING. The one place this default is decided."""
    s = params.get("sensing_range")
    return float(s if s is not None else params.get("d_rep", DEFAULT_SENSING))


def clip_norm(x: np.ndarray, limit: np.ndarray | float) -> np.ndarray:
    """Scale rows of x down to at most ``limit`` in length (rows of zero stay zero)."""
    if x.ndim == 2 and x.shape[1] == 2:  # np.linalg.norm's sqrt(x0 x0 + x1 x1), unwrapped
        n = np.sqrt(x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1])
    else:
        n = np.linalg.norm(x, axis=1)
    scale = np.minimum(1.0, np.asarray(limit) / np.maximum(n, 1e-300))
    return x * scale[:, None]
