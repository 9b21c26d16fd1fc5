"""Tracks that know the walls (``tracks.Bounce``): a tracked body is not carried on
through the bounds; one that bounces is followed at once."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d.planners.torus import Torus
from apfcc2d.sim.sensors.perception import Perception, walls_of
from apfcc2d.sim.sensors.tracks import Bounce, Tracks

LO, HI = np.array([-5.0, -5.0]), np.array([5.0, 5.0])


def test_fold_reflects_only_what_goes_on_into_a_wall():
    """Beyond a wall (by the body's radius) and moving into it: mirrored at the wall, the
    velocity across it reversed; beyond it but moving away, or inside: as it was."""
    b = Bounce(LO, HI, np.array([0.5, 0.25]))
    x = np.array([[4.7, 0.0], [4.7, 0.0], [4.7, 0.0], [0.0, -4.9]])
    v = np.array([[1.0, 0.3], [-1.0, 0.3], [1.0, 0.3], [0.2, -0.5]])
    key = np.array([0, 0, 1, 1])  # bodies 0 (r 0.5), 0, 1 (r 0.25), 1
    fx, fv = b.fold(x, v, key)
    assert fx[0] == pytest.approx([4.3, 0.0]) and fv[0] == pytest.approx([-1.0, 0.3])
    assert fx[1] == pytest.approx(x[1]) and fv[1] == pytest.approx(v[1])  # moving away
    assert fx[2] == pytest.approx(x[2]) and fv[2] == pytest.approx(v[2])  # within 4.75
    assert fx[3] == pytest.approx([0.0, -4.6]) and fv[3] == pytest.approx([0.2, 0.5])


def test_a_track_coasted_past_a_wall_comes_back_off_it():
    """A body last seen moving toward a wall, then not seen: its predicted position over a
    gap is where a bouncing body would be, not beyond the wall; without walls it would be."""
    for walls, want_x, want_v in ((None, 5.0, 1.0), (Bounce(LO, HI, np.ones(2)), 3.0, -1.0)):
        t = Tracks(0.1, walls)
        for k in range(3):
            t.update(np.array([1]), np.array([[3.0 + 0.1 * k, 0.0]]), np.zeros(1), k)
        x, v, _ = t.predicted(np.array([0]), np.array([1.8]))  # to 5.0, a metre beyond the wall
        assert x[0, 0] == pytest.approx(want_x) and v[0, 0] == pytest.approx(want_v)


def test_a_noisy_track_follows_a_bounce_at_once():
    """Noisy sightings of a body bouncing off a wall at 0.5 m/s: with the walls known the
    perceived velocity points back into the room from the step after the bounce; a tracker
    that does not know them still has it pointing into the wall a few steps later."""
    dt, r = 0.05, 0.5
    cfg = {"range": None, "fov": 360.0, "occlusion": False, "position_noise": 0.05,
           "velocity": "estimated", "latency": 0.1}
    bounds = np.array([LO, HI])

    def run(walled: bool) -> list[float]:
        p = Perception([cfg], dt, 3, np.array([0.5, r]), bounds=bounds if walled else None)
        x, vx, out = 2.0, 0.5, []
        for _ in range(140):
            if x + vx * dt + r > HI[0] and vx > 0:  # as ``motion`` bounces it
                vx = -vx
            pos, vel = np.array([[0.0, -3.0], [x, 0.0]]), np.array([[0.0, 0.0], [vx, 0.0]])
            out.append(p.perceive(pos, vel, np.zeros(2), np.zeros(1, np.intp),
                                  np.array([1])).v[0, 0])
            x += vx * dt
        return out

    bounce = int(np.ceil((HI[0] - r - 2.0) / (0.5 * dt)))  # the step its velocity turns
    after = slice(bounce + 3, bounce + 10)  # past the latency (2 steps) and one more
    assert max(run(True)[after]) < 0.0
    assert max(run(False)[after]) > 0.0


def test_walls_of_the_world_and_none_across_a_seam():
    assert walls_of(None, None) is None
    b = ((-3.0, -2.0), (3.0, 2.0))
    assert walls_of(b, None).tolist() == [[-3.0, -2.0], [3.0, 2.0]]
    torus = Torus.of({"x": (-3.0, 3.0)})
    assert walls_of(b, torus).tolist() == [[-np.inf, -2.0], [np.inf, 2.0]]
