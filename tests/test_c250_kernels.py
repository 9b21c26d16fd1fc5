"""The union escape's numba helpers added for Circle-250's speed give numpy's bits."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d.planners.cones import tangent_normals
from apfcc2d.planners.escape.common import partner_course

numba_path = pytest.importorskip("apfcc2d.planners.escape.numba_path")


def _pairs(rng: np.random.Generator, p: int) -> tuple[np.ndarray, ...]:
    """p random pairs of 6 agents and 9 bodies, a few inside their disc or coincident."""
    i = np.sort(rng.integers(0, 6, p))
    j = rng.integers(0, 9, p)
    d = rng.normal(0.0, 3.0, (p, 2))
    d[:3] = [[0.0, 0.0], [1e-13, 0.0], [0.3, -0.2]]  # coincident, nearly, inside
    R = rng.uniform(0.5, 2.0, p)
    return i, j, d, R


@pytest.mark.parametrize("seed", range(4))
def test_cone_ends_equal_numpys(seed: int) -> None:
    """The video's cones (agent, right and left tangent points) as union_escape's numpy
    code builds them, bit for bit, inside and coincident pairs too."""
    rng = np.random.default_rng(seed)
    i, j, d, R = _pairs(rng, 200)
    act = rng.random(200) < 0.6
    act[:3] = True
    body_q = rng.normal(0.0, 10.0, (9, 2))
    right, left = tangent_normals(d[act], R[act])
    ref = (i[act], body_q[j[act]] + R[act][:, None] * right,
           body_q[j[act]] + R[act][:, None] * left)
    got = numba_path.cone_ends(i, j, d, R, act, body_q)
    for want, have in zip(ref, got, strict=True):
        assert have.dtype == want.dtype
        assert np.array_equal(have, want)


def test_partner_course_in_the_table_equals_numpys() -> None:
    """``_course`` of the bodies' speeds (``_one_side``) is ``common.partner_course`` per
    pair, NaN and zero speeds included."""
    rng = np.random.default_rng(7)
    vj = rng.normal(0.0, 1.5, (50, 2))
    vj[0] = 0.0
    vj[1] = [np.nan, 0.0]
    top = rng.uniform(0.0, 2.0, 50)
    top[2] = 0.0
    top[3] = np.nan

    class Inp:  # the two fields partner_course reads
        body_v, max_speed = vj, top

    idx = np.arange(50)
    want = partner_course(Inp, idx, idx)
    speed = numba_path._one_side(np.zeros((1, 2)), np.ones((1, 2)), vj, True, 0.0)[2]
    got = np.array([numba_path._course(speed[k], top[k]) for k in idx])
    assert np.array_equal(got, want, equal_nan=True)
    assert np.isnan(got[1]) and np.isnan(got[3]) and got[0] == 0.0

