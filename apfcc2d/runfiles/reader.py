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

from apfcc2d.runfiles.sensed import iter_lidar, iter_perceived
from apfcc2d.runfiles.trajectory import (
    NUMERIC,
    count_rows,
    every_kth_step,
    is_parquet,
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

    def _trajectory_file(self) -> Path:
        path = trajectory_path(self.path)
        if path is None:
            raise FileNotFoundError(f"{self.path}: no trajectory (run with --trajectory "
                                    "parquet or csv)")
        return path

    def trajectory(self, columns: tuple[str, ...] = NUMERIC, every: int = 1,
                   m: int = 0) -> dict[str, np.ndarray]:
        """The trajectory's numeric columns by name, one row per body and step; with
        ``every`` k > 1, only every k-th step (of ``m`` bodies), read group by group so a
        long run's whole trajectory is never in memory."""
        path = self._trajectory_file()
        if every > 1 and is_parquet(path):
            names = set(self.columns())
            return every_kth_step(path, m, every, tuple(c for c in columns if c in names))
        if path.suffix == ".parquet":
            got = read_numeric(path, columns)
        else:
            got = {c: v for c, v in load_trajectory(path).items() if c in columns}
        if every > 1:
            keep = (np.arange(len(next(iter(got.values())))) // m) % every == 0
            got = {c: v[keep] for c, v in got.items()}
        return got

    def columns(self) -> list[str]:
        """The trajectory's column names (older runs lack some)."""
        import pyarrow.parquet as pq

        path = self._trajectory_file()
        if is_parquet(path):
            return list(pq.ParquetFile(path).schema_arrow.names)
        return path.open().readline().strip().split(",")

    def rows(self) -> int:
        """Rows of the trajectory (bodies x steps), from a Parquet footer without reading."""
        return count_rows(self._trajectory_file())

    def perceived(self) -> Iterator[tuple[float, tuple]] | None:
        """perceived.parquet step by step (None: the run's robots did not sense)."""
        p = self.path / "perceived.parquet"
        return iter_perceived(p) if p.is_file() else None

    def lidar(self, n: int) -> Iterator[tuple[float, np.ndarray]] | None:
        """lidar.parquet step by step, (n, beams) ranges (None: no lidar recorded)."""
        p = self.path / "lidar.parquet"
        return iter_lidar(p, n) if p.is_file() else None

    def steps(self) -> Iterator[tuple[float, int, np.ndarray, np.ndarray, np.ndarray]]:
        """steps.parquet step by step: t, contacts, cone agents, tangent points a and b."""
        return iter_step_info(self.path / "steps.parquet")


def read_run(path: str | Path) -> RunFolder:
    """The run folder at ``path``; FileNotFoundError if it holds no run."""
    p = Path(path)
    if not (p / "world.json").is_file():
        raise FileNotFoundError(f"{p}: not a run folder (no world.json)")
    return RunFolder(p)
