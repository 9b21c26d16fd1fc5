"""A run folder read back as a whole: its world, metrics, trajectory and step records.

What render, report and a user's notebook need from a folder that ``apfcc2d run`` wrote,
without knowing which file holds what.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apfcc2d.runfiles.trajectory import (
    NUMERIC,
    iter_step_info,
    load_trajectory,
    read_numeric,
    trajectory_path,
)


@dataclass(frozen=True)
class RunFolder:
    """A finished (or interrupted) run's folder."""

    path: Path

    def metrics(self) -> dict[str, Any]:
        """metrics.json: the summary, per-agent numbers and expectations."""
        return json.loads((self.path / "metrics.json").read_text())

    def world(self) -> dict[str, Any]:
        """world.json: the world as run, every default written out (it builds again)."""
        return json.loads((self.path / "world.json").read_text())

    def trajectory(self, columns: tuple[str, ...] = NUMERIC) -> dict[str, np.ndarray]:
        """The trajectory's numeric columns by name, one row per body and step."""
        path = trajectory_path(self.path)
        if path is None:
            raise FileNotFoundError(f"{self.path}: no trajectory (run with --trajectory "
                                    "parquet or csv)")
        if path.suffix == ".parquet":
            return read_numeric(path, columns)
        return {c: v for c, v in load_trajectory(path).items() if c in columns}

    def steps(self) -> Iterator[tuple[float, int, np.ndarray, np.ndarray, np.ndarray]]:
        """steps.parquet step by step: t, contacts, cone agents, tangent points a and b."""
        return iter_step_info(self.path / "steps.parquet")


def read_run(path: str | Path) -> RunFolder:
    """The run folder at ``path``; FileNotFoundError if it holds no run."""
    p = Path(path)
    if not (p / "world.json").is_file():
        raise FileNotFoundError(f"{p}: not a run folder (no world.json)")
    return RunFolder(p)
