"""tools/bench_navground.py measures both simulators' runs with one function, and says so
when navground is missing."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from tests.conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import bench_navground as ng  # noqa: E402


def test_efficacy_contacts_and_arrivals_from_positions() -> None:
    """Agent 0 runs straight at full speed (efficacy 1) and arrives after 10 steps; agent 1
    moves at half speed toward its target; then they stand (arrived steps do not count)."""
    T = 21
    pos = np.zeros((T, 2, 2))
    pos[:, 0, 0] = np.minimum(np.arange(T), 10) * ng.SPEED * ng.DT
    pos[:, 1] = [5.0, 0.0]
    pos[:, 1, 1] = np.arange(T) * 0.5 * ng.SPEED * ng.DT
    targets = np.array([[1.0, 0.0], [5.0, 10.0]])
    m, active = ng.measure(pos, targets, 0.01)
    assert abs(m.efficacy - 0.75) < 1e-9  # (1 + 0.5) / 2
    assert active[:, 0].sum() == 10 and active[:, 1].all()
    assert m.contacts == 0 and m.arrived == 0.5 and abs(m.arrival - 1.0) < 1e-9
    pos[5:8, 1] = pos[5:8, 0] + [0.5, 0.0]  # closer than the radius sum, three steps
    assert ng.measure(pos, targets, 0.01)[0].contacts == 3


def test_a_missing_navground_is_one_line_and_status_2() -> None:
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "bench_navground.py"),
                        "--navground-python", "/nonexistent/python", "--seeds", "1",
                        "--no-page"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "navground" in r.stderr
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "bench_navground.py"),
                        "--scenarios", "Cross", "--no-page"], capture_output=True, text=True)
    assert r.returncode == 2 and "loop tasks" in r.stderr
