import copy
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ROOT / "worlds"

BASE = {
    "name": "t",
    "dt": 0.05,
    "duration": 5,
    "bounds": {"min": [-10, -10], "max": [10, 10]},
    "agents": [
        {"id": "a", "start": [-5, 0], "goal": [5, 0]},
        {"id": "b", "start": [5, 3], "goal": [-5, 3]},
    ],
    "obstacles": [
        {"id": "o", "position": [0, -5], "radius": 1.0},
        {"id": "p", "radius": 0.5, "waypoints": [[-3, 6], [3, 6]], "loop": True},
    ],
}


@pytest.fixture
def base_doc():
    return copy.deepcopy(BASE)


@pytest.fixture
def write_world(tmp_path):
    def write(doc, name="w.json"):
        p = tmp_path / name
        p.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
        return p

    return write
