"""The robot blocks of the world format: an agent's ``kinematics``, ``sensing`` (world level,
overridable per agent) and the world's ``lidar``. Schemas, defaults and the checks a
schema cannot make (latency a multiple of dt). ``spec.py`` declares the fields and points
here for their schemas and conversions.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from apfcc2d.presets import KINEMATICS, SENSING_PRESETS
from apfcc2d.world.errors import WorldError
from apfcc2d.world.limits import check_latency

_POS = {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6}
_NONNEG = {"type": "number", "minimum": 0, "maximum": 1e6}
_FOV = {"type": "number", "exclusiveMinimum": 0, "maximum": 360,
        "description": "degrees, in (0, 360]"}

#: a steered robot's forward acceleration limit when its agent gives none (m/s^2): the
#: kinematics block's old default, so that worlds written before the agent's
#: ``max_acceleration`` run the same
STEERED_ACCELERATION = 3.0
#: kinematics keys still read from old files, and where they went
MOVED = {"max_acceleration": "the agent's `max_acceleration` (old spelling; moved there "
                             "at load)"}
KINEMATICS_DOC = {
    "max_angular_speed": "turn-rate limit (rad/s)",
    "turn_gain": "heading error to turn rate (1/s), omega = gain * error, saturated",
    "wheel_base": "distance between the wheels / axles (m; null: the agent's diameter)",
    "max_wheel_speed": "wheel rim speed limit (m/s; null: the agent's max_speed)",
    "max_steering_angle": "front wheel steering limit (rad, below pi/2)",
    "tracking_margin": "extra room (m) the planner keeps around the robot for the error of "
                       "following its holonomic command by turning (as NH-ORCA's epsilon), "
                       "at the share of its top speed it drives (half of it standing); "
                       "larger is safer, but narrow gaps close",
    "reverse": "the robot may drive backwards (forward speed down to -max_speed), as "
               "CrowdNav++'s unicycle may: a command behind it is then followed backwards, "
               "turning its back toward it; false: forward only (a goal behind is reached by "
               "turning)",
}


def kinematics_schema() -> dict[str, Any]:
    props: dict[str, Any] = {"type": {"enum": list(KINEMATICS)}}
    branches = []
    for name, params in KINEMATICS.items():
        p = {"type": {"const": name}}
        for k in params:
            s = dict(_POS)
            if k == "tracking_margin":
                s = dict(_NONNEG)
            if k == "reverse":
                s = {"type": "boolean"}
            if k == "max_steering_angle":
                s = {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": math.pi / 2}
            if KINEMATICS[name][k] is None:
                s = {**s, "type": ["number", "null"]}
            p[k] = dict(s, description=KINEMATICS_DOC[k])
        if params:  # the steered models still read the keys that moved
            p.update({k: dict(_POS, description=v) for k, v in MOVED.items()})
        branches.append({"if": {"properties": {"type": {"const": name}}},
                         "then": {"properties": p, "additionalProperties": False}})
    return {"type": ["object", "null"], "required": ["type"], "properties": props,
            "allOf": branches}


def kinematics_block(b: dict[str, Any] | None) -> dict[str, Any] | None:
    """A kinematics block with its model's defaults filled in (None: holonomic)."""
    if b is None:
        return None
    t = b.get("type", "holonomic")
    if t not in KINEMATICS:  # the schema refuses it first; kept for built-in use
        raise WorldError(f"kinematics.type: unknown kinematics type '{t}'")
    return {"type": t, **KINEMATICS[t], **{k: v for k, v in b.items() if k != "type"}}


SENSING_DEFAULTS: dict[str, Any] = {"range": None, "fov": 360.0, "occlusion": False,
                                    "position_noise": 0.0, "velocity": "true", "latency": 0.0,
                                    "scan_rate": 1.5}
SENSING_DOC = {
    "range": "surface gap beyond which nothing is seen (m; null: the planner's own reach)",
    "fov": "field of view (degrees, in (0, 360]) centred on the heading (holonomic agents: "
           "on the direction of motion)",
    "occlusion": "a body whose whole angular extent a nearer disc covers, or that is behind "
                 "a wall or shape, is not seen",
    "position_noise": "Gaussian sigma added to each seen body's position (m)",
    "velocity": "\"true\" velocities, or \"estimated\" by a constant-velocity Kalman filter "
                "per seen body from the noisy positions",
    "latency": "the planner sees the world as it was this long ago (s, a multiple of dt), "
               "carried forward along the perceived velocities",
    "scan_rate": "a holonomic agent that stands (so has no direction of motion to look along) "
                 "sweeps its field of view round at this rate (rad/s; 0: it keeps looking "
                 "the way it last moved): nothing comes up on a waiting robot unseen; one "
                 "that moves turns its view off its course, by at most half its blind sector "
                 "(ahead stays in view), toward the nearest walker within 3 m that it "
                 "remembers but no longer sees (0: neither)",
}


def sensing_schema() -> dict[str, Any]:
    props = {"range": {"type": ["number", "null"], "exclusiveMinimum": 0, "maximum": 1e6},
             "fov": _FOV, "occlusion": {"type": "boolean"}, "position_noise": _NONNEG,
             "velocity": {"enum": ["true", "estimated"]}, "latency": _NONNEG,
             "scan_rate": _NONNEG}
    return {"type": ["object", "null"], "additionalProperties": False,
            "properties": {k: dict(v, description=SENSING_DOC[k]) for k, v in props.items()}}


def sensing_block(b: dict[str, Any] | None) -> dict[str, Any] | None:
    """As given (defaults are filled when merged with the world's block: ``effective``)."""
    return None if b is None else dict(b)


def effective_sensing(world_block: dict[str, Any] | None,
                      agent_block: dict[str, Any] | None) -> dict[str, Any] | None:
    """An agent's sensing: its own block over the world's, defaults under both; None when
    neither says anything (exact perception)."""
    if world_block is None and agent_block is None:
        return None
    return {**SENSING_DEFAULTS, **(world_block or {}), **(agent_block or {})}


LIDAR_DEFAULTS: dict[str, Any] = {"beams": 36, "fov": 360.0, "range": 10.0, "noise": 0.0}
LIDAR_DOC = {"beams": "rays per agent", "fov": "degrees, in (0, 360], centred on the heading",
             "range": "the longest reading (m)", "noise": "Gaussian sigma on each range (m)"}


def lidar_schema() -> dict[str, Any]:
    props = {"beams": {"type": "integer", "minimum": 1, "maximum": 4096}, "fov": _FOV,
             "range": _POS, "noise": _NONNEG}
    return {"type": ["object", "null"], "additionalProperties": False,
            "properties": {k: dict(v, description=LIDAR_DOC[k]) for k, v in props.items()}}


def lidar_block(b: dict[str, Any] | None) -> dict[str, Any] | None:
    return None if b is None else {**LIDAR_DEFAULTS, **b}


def latency_steps(latency: float, dt: float, path: str) -> int:
    """Latency in whole steps; refused (naming ``path``) if it is not a multiple of dt."""
    k = round(latency / dt)
    if abs(k * dt - latency) > 1e-9 * max(1.0, latency):
        raise WorldError(f"{path}.latency: {latency:g} s is not a multiple of dt {dt:g} s "
                         f"(use {k * dt:g} or {(k + 1) * dt:g})")
    return int(k)


def check_robots(w) -> None:
    """What the schema cannot say about the robot blocks (called by ``checks``); a latency
    is bounded by the memory its ring of past pictures takes."""
    m = len(w.agents) + len(w.obstacles)
    if w.sensing is not None:
        lat = float(w.sensing.get("latency", 0.0))
        check_latency(latency_steps(lat, w.dt, "sensing"), m, "sensing", lat)
    for n, a in enumerate(w.agents):
        if a.sensing is not None and "latency" in a.sensing:
            lat, path = float(a.sensing["latency"]), f"agents[{n}].sensing"
            check_latency(latency_steps(lat, w.dt, path), m, path, lat)


def with_kinematics(w, kind: str, **params: Any):
    """The same world with every agent on the model ``kind`` (its defaults, updated by
    ``params``), as ``run --kinematics`` does. Headings are left as the world gives them."""

    if kind not in KINEMATICS:
        raise WorldError(f"kinematics.type: unknown kinematics type '{kind}'; known: "
                         f"{', '.join(KINEMATICS)}")
    block = None if kind == "holonomic" else kinematics_block({"type": kind, **params})
    agents = tuple(dataclasses.replace(a, kinematics=block) for a in w.agents)
    return dataclasses.replace(w, agents=agents)


def with_sensing(w, preset: str):
    """The same world under the named sensing preset (``run --sensing``), which replaces
    the world's and the agents' sensing blocks. A preset latency that is not a multiple of
    the world's dt is rounded to the nearest multiple (at least one step), and a note says
    so."""

    if preset not in SENSING_PRESETS:
        raise WorldError(f"sensing: unknown preset '{preset}'; known: "
                         f"{', '.join(SENSING_PRESETS)}")
    block = SENSING_PRESETS[preset]
    notes = list(w.notes)
    if block is not None and block.get("latency"):
        k = max(1, round(block["latency"] / w.dt))
        if abs(k * w.dt - block["latency"]) > 1e-9:
            notes.append(f"sensing: latency {block['latency']:g} s rounded to {k * w.dt:g} s "
                         f"({k} steps of dt {w.dt:g})")
        block = {**block, "latency": k * w.dt}
    agents = tuple(dataclasses.replace(a, sensing=None) for a in w.agents)
    return dataclasses.replace(w, agents=agents, sensing=block, notes=tuple(notes))


def lidar_offsets(cfg: dict) -> np.ndarray:
    """(beams,) each ray's angle from the heading: evenly round a full circle, else from
    one edge of the field of view to the other (one beam: straight ahead)."""
    beams = int(cfg["beams"])
    fov = np.radians(float(cfg["fov"]))
    if cfg["fov"] >= 360.0:
        return -np.pi + fov * np.arange(beams) / beams
    if beams == 1:
        return np.zeros(1)
    return np.linspace(-fov / 2, fov / 2, beams)
