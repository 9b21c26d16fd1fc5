"""The neighbour search: the numba grid gives the k-d trees' pairs, order and distances."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d.sim import neighbours

grid = pytest.importorskip("apfcc2d.sim.neighbour_grid")


def kd_pairs(monkeypatch, a: np.ndarray, b: np.ndarray, reach: float):
    with monkeypatch.context() as m:
        m.setattr(neighbours, "_grid", lambda: None)
        return neighbours.neighbour_pairs(a, b, reach)


@pytest.mark.parametrize("case", ["crowd", "ring", "sparse", "line", "subset", "coincident"])
def test_grid_pairs_equal_kd_tree_pairs(case: str, monkeypatch) -> None:
    rng = np.random.default_rng(len(case))
    if case == "ring":
        t = 2 * np.pi * np.arange(800) / 800
        b = 640 * np.stack([np.cos(t), np.sin(t)], axis=1)
    elif case == "sparse":
        b = rng.uniform(-5000, 5000, (300, 2))
    elif case == "line":
        b = np.stack([np.arange(400) * 2.5, np.zeros(400)], axis=1)
    elif case == "coincident":
        b = np.repeat(rng.uniform(0, 20, (40, 2)), 3, axis=0)
    else:
        b = rng.uniform(0, 60, (700, 2))
    a = b[: len(b) // 2] if case == "subset" else b
    reach = 9.0
    ref = kd_pairs(monkeypatch, a, b, reach)
    got = grid.grid_pairs(a, b, reach)
    assert len(ref[0]) > 0
    for x, y in zip(got, ref, strict=True):
        assert x.dtype == y.dtype
        assert np.array_equal(x, y)  # bit for bit
    assert neighbours._grid() is grid.grid_pairs  # the one the simulation uses


@pytest.mark.parametrize("seed", range(6))
def test_small_worlds_dense_pairs_equal_kd_tree_pairs(seed: int) -> None:
    """A small world's dense matrix gives the k-d trees' pairs, order and distances, bit
    for bit, also at a reach met exactly (points on a 0.5 grid, reach 3)."""
    from apfcc2d.metrics.social import _pairs as social_pairs

    rng = np.random.default_rng(seed)
    m = int(rng.integers(2, 120)) if seed < 4 else 256  # the largest that stays dense
    b = rng.uniform(-20, 20, (m, 2))
    if seed % 2:
        b = np.round(b * 2) / 2
    a = b[: int(rng.integers(1, m + 1))] if seed < 4 else b
    assert len(a) * m <= neighbours.DENSE_CELLS
    got, ref = neighbours.dense_pairs(a, b, 3.0), neighbours._kd_pairs(a, b, 3.0)
    assert len(ref[0]) > 0
    for x, y in zip(got, ref, strict=True):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert all(np.array_equal(x, y) for x, y in zip(neighbours.neighbour_pairs(a, b, 3.0),
                                                    ref, strict=True))
    kd_i, kd_j = (np.asarray(x) for x in _social_kd(a, b, 3.0))
    si, sj = social_pairs(a, b, 3.0)
    assert np.array_equal(si, kd_i) and np.array_equal(sj, kd_j)


def _social_kd(a: np.ndarray, b: np.ndarray, reach: float):
    """metrics.social's pairs as its k-d trees give them."""
    from scipy.spatial import cKDTree

    sdm = cKDTree(a).sparse_distance_matrix(cKDTree(b), reach, output_type="ndarray")
    order = np.lexsort((sdm["j"], sdm["i"]))
    return sdm["i"][order].astype(np.intp), sdm["j"][order].astype(np.intp)


def test_grid_pairs_come_back_with_numpys_own_dtypes() -> None:
    """A kernel loaded from numba's cache makes its arrays with an unpickled copy of the
    dtype, for which np.minimum.at is many times slower; grid_pairs hands numpy's own
    (the second process loads the kernel from the cache the first one left)."""
    import subprocess
    import sys

    probe = ("import numpy as np\nfrom apfcc2d.sim.neighbour_grid import grid_pairs\n"
             "i, j, d = grid_pairs(np.zeros((2, 2)) + [[0, 0], [1, 0]], np.array([[0.0, 0.0],"
             " [1.0, 0.0]]), 2.0)\nprint(len(d), d.dtype is np.dtype(np.float64), "
             "i.dtype is np.dtype(np.intp), j.dtype is np.dtype(np.intp))\n")
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                             check=True).stdout.split()
        assert out == ["2", "True", "True", "True"]
