"""What the single-agent and the parallel environment share: the world and its seeds, one
episode of a Simulation with some agents driven from outside, the reward, and the frames.

One env step is one simulation step: the sense and plan phases run for every agent (the
planner's command of a driven agent is kept as ``info["planner_action"]``, the expert's
action), the driven agents' rows of the command are replaced by the actions, and the act
phase advances one dt (``Simulation.advance(step, command)``).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apfcc2d.envs.observation import ObservationBuilder
from apfcc2d.metrics.run_metrics import summarize
from apfcc2d.render.frame import FrameDrawer, FrameState
from apfcc2d.sim.simulation import Simulation, Step
from apfcc2d.world import MAX_BODIES, World, build, parse
from apfcc2d.world.samplers import has_samplers


@dataclass(frozen=True)
class Reward:
    """CrowdNav's reward (Chen et al. 2019), per driven agent and step, by precedence:
    a new contact gives ``collision``; else the first arrival ``success``; else, when the
    smallest surface gap d to another body is below ``discomfort_dist``,
    ``(d - discomfort_dist) * discomfort_factor * dt``. ``time_cost * dt`` is added to every
    step before arrival (0: CrowdNav has none; the discount already favours arriving
    early)."""

    success: float = 1.0
    collision: float = -0.25
    discomfort_dist: float = 0.2
    discomfort_factor: float = 0.5
    time_cost: float = 0.0


def world_document(world: str | Path | dict[str, Any]) -> tuple[dict[str, Any], str]:
    """The document of a world file (or a document given as a dict), and its source."""
    if isinstance(world, dict):
        return copy.deepcopy(world), ""
    if isinstance(world, World):
        raise TypeError("give the world as a file path or a document (dict): reset(seed=) "
                        "rebuilds it from its document")
    p = Path(world)
    return parse(p.read_text(encoding="utf-8")), str(p)


class Worlds:
    """A world's document and its builds by seed (a world without generators is built
    once; its seed changes nothing else)."""

    def __init__(self, world: str | Path | dict[str, Any]) -> None:
        self.doc, self.source = world_document(world)
        self.base = build(copy.deepcopy(self.doc), source=self.source)
        self.generated = "generate" in self.doc or has_samplers(self.doc)
        self._cache: dict[int, World] = {self.base.seed: self.base}

    def get(self, seed: int) -> World:
        seed = int(seed)
        w = self._cache.get(seed)
        if w is None:
            if self.generated:
                doc = copy.deepcopy(self.doc)
                doc["seed"] = seed
                w = build(doc, source=self.source)
            else:
                w = dataclasses.replace(self.base, seed=seed)
            if len(self._cache) > 64:
                self._cache.pop(next(iter(self._cache)))
            self._cache[seed] = w
        return w


def check_agent(agent: Any, ids: list[str], world_name: str) -> int:
    """An agent given by id or by index, as its index (ValueError/TypeError naming
    ``agent``): an index must be a plain int in range, not a bool, float or negative."""
    if isinstance(agent, str):
        if agent not in ids:
            raise ValueError(f"agent: no agent {agent!r} in world {world_name!r}; agents: "
                             f"{', '.join(ids[:20])}")
        return ids.index(agent)
    if isinstance(agent, (bool, np.bool_)) or not isinstance(agent, (int, np.integer)):
        raise TypeError(f"agent: must be an agent id (str) or an index (int), not "
                        f"{type(agent).__name__} {agent!r}")
    if not 0 <= int(agent) < len(ids):
        raise ValueError(f"agent: index {int(agent)} is not in 0..{len(ids) - 1} (the world "
                         f"has {len(ids)} agents)")
    return int(agent)


def check_count(k: Any, name: str = "k") -> int:
    """A non-negative int argument, at most a world's bodies (ValueError/TypeError naming
    it): the observation's size grows with it."""
    if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)):
        raise TypeError(f"{name}: must be an int, not {type(k).__name__} {k!r}")
    if not 0 <= k <= MAX_BODIES:
        raise ValueError(f"{name}: must be in 0..{MAX_BODIES}, not {int(k)}")
    return int(k)


def check_action(action: Any, name: str = "action") -> np.ndarray:
    """An action as a float (2,) array, checked before the physics step so a bad one leaves
    the episode as it was (ValueError/TypeError naming ``name``)."""
    if isinstance(action, (str, bytes)):
        raise TypeError(f"{name}: must be 2 numbers, not {type(action).__name__}")
    try:
        a = np.asarray(action)
    except (ValueError, TypeError):
        raise TypeError(f"{name}: must be 2 numbers") from None
    if a.dtype.kind not in "iuf":
        raise TypeError(f"{name}: must be 2 numbers, not an array of {a.dtype}")
    if a.size != 2 or a.ndim not in (1, 2) or (a.ndim == 2 and 1 not in a.shape):
        raise ValueError(f"{name}: must have shape (2,), not {a.shape}")
    a = a.astype(float).reshape(2)
    if not np.isfinite(a).all():
        raise ValueError(f"{name}: must be finite, not {a.tolist()}")
    return a


def action_limits(world: World) -> np.ndarray:
    """Per agent: the limit of each action component (max_speed or max_force)."""
    key = "max_speed" if world.control == "velocity" else "max_force"
    return np.array([getattr(a, key) for a in world.agents], float)


class Episode:
    """One run of a world in which agents ``driven`` take their commands from outside."""

    def __init__(self, world: World, k: int, sense_range: float | None,
                 reward: Reward, layout: str = "nearest") -> None:
        self.world = world
        self.sim = Simulation(world)
        self.builder = ObservationBuilder(self.sim, k, sense_range, layout)
        self.reward = reward
        self.ids = [a.id for a in world.agents]
        self.step_: Step = self.sim.observe()
        self.rewarded = np.zeros(self.sim.n, bool)  # success already paid
        self.t_end = self.step_.t

    def observe(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = self.step_
        return self.builder.build(idx, s.pos, s.vel)

    def planner_action(self, idx: np.ndarray) -> np.ndarray:
        return self.step_.out.command[idx].copy()

    def advance(self, idx: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Act with ``actions`` (len(idx), 2) for agents idx, the planner's command for the
        rest; sense and plan the next step. Returns each agent's new contacts."""
        before = self.sim.contacts.copy()
        cmd = self.step_.out.command.copy()
        if len(idx):
            cmd[idx] = np.asarray(actions, float).reshape(len(idx), 2)
        self.sim.advance(self.step_, cmd)
        self.step_ = self.sim.observe()
        self.t_end = self.step_.t
        return self.sim.contacts - before

    def rewards(self, idx: np.ndarray, new_contacts: np.ndarray, gap: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(reward, arrived, collided) of agents idx after a step; gap: their smallest
        surface gap."""
        rw = self.reward
        arrived = self.step_.arrived[idx]
        collided = new_contacts[idx] > 0
        first = arrived & ~self.rewarded[idx]
        self.rewarded[idx] |= arrived
        disc = np.where(gap < rw.discomfort_dist,
                        (gap - rw.discomfort_dist) * rw.discomfort_factor * self.world.dt, 0.0)
        r = np.where(collided, rw.collision, np.where(first, rw.success, disc))
        r = r + np.where(arrived & ~first, 0.0, rw.time_cost * self.world.dt)
        return r, arrived, collided

    @property
    def out_of_time(self) -> bool:
        return self.sim.k >= self.world.steps

    def summary(self) -> dict[str, Any]:
        """metrics.json's summary of the episode so far (``metrics.summarize``)."""
        sim = self.sim
        return summarize(self.ids, sim.metrics, sim.contacts, sim.contact_kinds)


class Frames:
    """RGB frames as the run's video draws them (``FrameDrawer.draw`` of the state)."""

    def __init__(self, world: World, bodies) -> None:
        r = world.render
        w, h = r.width + r.width % 2, r.height + r.height % 2
        self.drawer = FrameDrawer(world, w, h, "", bodies)
        self.show_cones, self.show_forces = r.show_cones, r.show_forces

    def draw(self, step: Step) -> np.ndarray:
        img = self.drawer.draw(FrameState.of(step), None, self.show_cones,
                               self.show_forces)
        return np.ascontiguousarray(img[..., ::-1])


def episode_seed(seed: int | None, first: bool, rng: np.random.Generator, base: int) -> int:
    """The world seed of the next episode: the one asked for; the world's own on the first
    reset; else one drawn from the env's generator (so each episode is a new crowd)."""
    if seed is not None:
        return int(seed)
    if first:
        return base
    return int(rng.integers(2**31 - 1))


def rgb_frame(env):
    """``render()`` of both envs: the video frame of the current state as RGB (rgb_array
    mode only), the drawer made on first use and again for each new crowd."""
    if env.render_mode != "rgb_array" or env._ep is None:
        return None
    if env._frames is None:
        env._frames = Frames(env._ep.world, env._ep.sim.bodies)
    return env._frames.draw(env._ep.step_)
