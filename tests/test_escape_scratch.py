"""The numpy escape's scratch buffers change no bit: ``collision_rate`` in its buffers
equals the plain expressions it stands for, whatever the buffers held before, and
nothing it returns lives in them."""

from __future__ import annotations

import numpy as np
import pytest

from apfcc2d.planners.apfcc_params import APFCC_PARAMS
from apfcc2d.planners.contract import PlannerInput
from apfcc2d.planners.escape import common, numpy_path
from apfcc2d.planners.escape.common import candidates, predict
from apfcc2d.planners.escape.numpy_path import collision_rate, pair_terms_numpy

P = {k: v.default for k, v in APFCC_PARAMS.items()}


def scene(seed: int) -> tuple[PlannerInput, np.ndarray, np.ndarray, np.ndarray]:
    """Six agents among four standing posts, every pair seen: partners and blind bodies,
    standing and moving, some overlapping their enlarged discs (the rare branches)."""
    rng = np.random.default_rng(seed)
    n, m = 6, 10
    body_q = rng.uniform(-4, 4, (m, 2))
    body_v = np.r_[rng.uniform(-1, 1, (n, 2)), np.zeros((m - n, 2))]
    body_v[1] = 0.0  # an agent standing still
    i, j = np.nonzero(np.arange(n)[:, None] != np.arange(m)[None, :])
    inp = PlannerInput(body_q[:n], body_v[:n], rng.uniform(-6, 6, (n, 2)),
                       np.full(n, 0.4), np.full(n, 1.2), body_q, body_v,
                       np.r_[np.full(n, 0.4), np.full(m - n, 0.6)], i, j, np.arange(n),
                       dt=0.2, body_agent=np.arange(m) < n)
    return inp, i, j, body_q[j] - body_q[i]


def plain(cx, cy, q, p, dt):
    """``collision_rate`` as plain expressions, one fresh array each (the reference)."""
    k = q.columns()
    wx, wy = k.scale * cx - k.ox, k.scale * cy - k.oy
    a = np.maximum(wx * wx + wy * wy, 1e-12)
    b = wx * k.dx + wy * k.dy
    A, B = a - k.gg, b + k.Rg
    disc = B * B - A * k.cc
    ok = ((B > 0) & (disc > 0)) | (A < -1e-9)
    rate = np.where(ok, (B + np.sqrt(np.maximum(disc, 0.0))) * k.icc, 0.0)
    end = k.D2 - 2 * dt * b + dt * dt * a
    moot = (rate > 0) & (q.to_goal[:, None] * rate <= np.sqrt(cx * cx + cy * cy))
    rate = np.where(q.standing[:, None] & moot, 0.0, rate)
    hit = np.where(b >= a * dt, end < k.t2, k.far_t2 * a < b * b) & (b > 0)
    own = (cx * k.dx + cy * k.dy) * dt > k.room
    return rate, np.where(q.half[:, None], own, hit), k.all_out


@pytest.mark.parametrize("gather", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_rates_in_scratch_are_the_plain_expressions_whatever_it_held(seed, gather,
                                                                    monkeypatch):
    """Both ways of the rare branches: over all rows, and gathering their own rows."""
    monkeypatch.setattr(numpy_path, "GATHER", 0 if gather else 1 << 30)
    inp, i, j, d = scene(seed)
    p = dict(P)
    q = predict(inp, i, j, d, p, inp.v)
    assert q.half.any() and not q.half.all() and q.standing.any()
    cand = candidates(inp, inp.v, int(p["headings"]), int(p["speeds"]))
    cx, cy = cand[q.i, :, 0], cand[q.i, :, 1]
    want_rate, want_hit, all_out = plain(cx, cy, q, p, inp.dt)
    for poison in (np.nan, -1.0, np.inf):
        common.scratch(cx.shape, 7)[...] = poison
        rate, hit = collision_rate(np.stack([cx, cy]), q, p, inp.dt)
        assert not any(np.shares_memory(x, common.scratch(cx.shape, 7)) for x in (rate, hit))
        assert hit.tobytes() == want_hit.tobytes()
        if all_out:
            assert rate.tobytes() == want_rate.tobytes()
        else:  # inside rows take _inside_rate: compare the others
            out = q.columns().out
            assert rate[out].tobytes() == want_rate[out].tobytes()


@pytest.mark.parametrize("variant", [{}, {"ttc_aggregate": "min"},
                                     {"ttc_aggregate_partner": "sum"}, {"w_partner": 1.0}])
def test_pair_terms_do_not_depend_on_what_scratch_held(variant):
    inp, i, j, d = scene(7)
    p = {**P, **variant}
    cand = candidates(inp, inp.v, int(p["headings"]), int(p["speeds"]))
    outs = []
    for poison in (np.nan, 0.0, -np.inf):
        common.scratch((len(i), cand.shape[1]), 7)[...] = poison
        q = predict(inp, i, j, d, p, inp.v)
        outs.append([x.tobytes() for x in pair_terms_numpy(inp, cand, q, p, True)])
    assert outs[0] == outs[1] == outs[2]
