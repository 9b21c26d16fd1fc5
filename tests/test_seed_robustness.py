"""tools/seed_robustness.py: ``--set`` reaches the planner and is never recorded."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import seed_robustness  # noqa: E402


def _tool(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "tools" / "seed_robustness.py"), *args],
                          capture_output=True, text=True, cwd=ROOT)


def test_set_reaches_the_planner():
    job = ("circle_16_jitter", 0, None, None)
    plain = seed_robustness.one((*job, {}))
    blind = seed_robustness.one((*job, {"w_ttc": 0.0, "w_partner": 0.0, "margin": 0.0}))
    assert plain[4] == 0 and blind[4] > 0  # contacts: none at the defaults, some without


def test_set_is_refused_with_write_and_for_unknown_keys():
    for args in (("--set", "margin=0.1", "--write"), ("--set", "nope=1")):
        r = _tool(*args)
        assert r.returncode == 2 and "--" in r.stderr.splitlines()[-1]
