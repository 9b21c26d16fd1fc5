"""The APF terms' numba kernels (apfcc2d/planners/apf_kernel.py) against the numpy path, bit
for bit: the pairs seen, their geometry and the repulsion summed into each agent, with and
without the closing weights (partners and blind bodies, standing and moving)."""

import numpy as np
import pytest

pytest.importorskip("numba")

from apfcc2d import fastpath  # noqa: E402
from apfcc2d.planners import apfcc  # noqa: E402
from apfcc2d.planners.apfcc_params import APFCC_PARAMS  # noqa: E402
from apfcc2d.planners.contract import PlannerInput  # noqa: E402

P = {k: v.default for k, v in APFCC_PARAMS.items()}


def crowd(seed: int, n: int = 300) -> PlannerInput:
    """n agents and 40 posts packed close (gaps around d_rep, some pairs out of range),
    two agents on one spot (coincident centres), one standing, two moving alike, every
    agent-body pair a candidate."""
    rng = np.random.default_rng(seed)
    m = n + 40
    body_q = rng.uniform(-6, 6, (m, 2))
    body_q[1] = body_q[0]  # coincident centres: the fallback direction
    body_v = np.r_[rng.uniform(-1, 1, (n, 2)), np.zeros((40, 2))]
    body_v[2], body_v[3] = 0.0, body_v[4]  # standing; no relative velocity to a partner
    body_v[5] = [-0.0, 0.5]  # a signed zero
    i, j = np.nonzero(np.arange(n)[:, None] != np.arange(m)[None, :])
    keep = np.hypot(*(body_q[j] - body_q[i]).T) < 3.0
    return PlannerInput(body_q[:n], body_v[:n], rng.uniform(-6, 6, (n, 2)),
                        rng.uniform(0.2, 0.4, n), np.full(n, 1.2), body_q, body_v,
                        np.r_[rng.uniform(0.2, 0.4, n), np.full(40, 0.6)], i[keep], j[keep],
                        np.arange(n), dt=0.1, body_agent=np.arange(m) < n)


def terms(inp: PlannerInput, p: dict, numba: str, monkeypatch) -> list[np.ndarray]:
    monkeypatch.setenv("APFCC2D_NUMBA", numba)
    t = apfcc.apf_terms(inp, p, closing_only=True)
    plain = apfcc.apf_terms(inp, p, closing_only=False).f_rep  # no closing weights
    return [t.f_rep, plain, t.pairs.i, t.pairs.j, t.pairs.d, t.pairs.u, t.pairs.fallback,
            t.pairs.D]


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("change", [{}, {"sensing_range": 0.3}, {"repulsion": "center"},
                                    {"d_rep": 2.0, "eta": 0.5}])
def test_the_kernels_give_the_numpy_paths_bits(monkeypatch, seed, change):
    p = {**P, **change}
    inp = crowd(seed)
    assert len(inp.pair_i) >= apfcc.APF_PAIRS  # the kernels' work
    fast = terms(inp, p, "1", monkeypatch)
    slow = terms(inp, p, "0", monkeypatch)
    assert fastpath.numba_allowed() is False  # the last call was numpy's
    for a, b in zip(fast, slow, strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()
    assert np.abs(slow[0]).sum() > 0 and len(slow[2]) > 0
    if "sensing_range" in change:  # some pairs out of range: the kernel's compaction
        assert len(slow[2]) < len(inp.pair_i)


def test_once_numba_is_in_the_kernels_take_small_steps_too(monkeypatch):
    """``auto``: below APF_PAIRS the pair passes stay numpy while numba is out (its load
    would not pay), and run as kernels from APF_LOADED_PAIRS once another site loaded it;
    below that floor numpy still runs."""
    monkeypatch.delenv("APFCC2D_NUMBA", raising=False)
    monkeypatch.setattr(fastpath, "_clock", {"step": 0, "first": None, "left": None})
    monkeypatch.setattr(fastpath, "_sites", {})
    monkeypatch.setattr(fastpath, "_chosen", {})
    monkeypatch.setattr(fastpath, "_paid", {"union"})  # a site chose numba before
    inp = crowd(0, 10)
    assert apfcc.APF_LOADED_PAIRS <= len(inp.pair_i) < apfcc.APF_PAIRS
    monkeypatch.setattr(fastpath, "loaded", lambda: False)
    assert apfcc._fused(inp) is None
    monkeypatch.setattr(fastpath, "loaded", lambda: True)
    assert apfcc._fused(inp) is not None
    few = crowd(0, 2)
    assert len(few.pair_i) < apfcc.APF_LOADED_PAIRS and apfcc._fused(few) is None
