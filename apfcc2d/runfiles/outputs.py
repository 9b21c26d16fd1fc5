"""Output files that are never half-written, and folders that never overwrite a run."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np


def atomic_write_text(path: Path, text: str) -> None:
    """Write to a temporary name beside ``path``, then rename: readers see all or nothing."""
    tmp = path.with_name(f".{path.name}.part")
    with open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _finite(x: Any) -> Any:
    """NaN and infinity are not JSON: write them as null."""
    if isinstance(x, float):
        return x if np.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def write_json(path: Path, doc: Any) -> None:
    atomic_write_text(path, json.dumps(_finite(doc), indent=2, allow_nan=False) + "\n")


class OutputError(ValueError):
    """An output folder that must not be used; the message says why."""


# Files only apfcc2d writes: a folder holding one of them is an earlier apfcc2d output.
MARKERS = ("metrics.json", "results.csv", "compare.csv", "report.md")


def choose_out_dir(wanted: Path, force: bool = False) -> Path:
    """``wanted`` if it is free (or --force), else the first free ``wanted-2``, ``-3``, ...

    With --force an earlier apfcc2d output folder is replaced as a whole, never mixed with
    new files; a folder that holds anything else is never deleted.
    """
    if not wanted.exists() or (wanted.is_dir() and not any(wanted.iterdir())):
        return wanted
    if force:
        if not wanted.is_dir() or not any((wanted / m).is_file() for m in MARKERS):
            raise OutputError(f"--force: {wanted} is not an earlier apfcc2d output folder; "
                              "not replacing it")
        shutil.rmtree(wanted)
        return wanted
    n = 2
    while True:
        cand = wanted.with_name(f"{wanted.name}-{n}")
        if not cand.exists():
            return cand
        n += 1


class StepBuffer:
    """Rows of a trajectory gathered into a fixed buffer of whole steps; ``flush`` hands them
    on (a subclass formats or encodes them), so memory never grows with the run."""

    COLUMNS = ("t,body,id,kind,x,y,vx,vy,fx,fy,att_x,att_y,rep_x,rep_y,cc_x,cc_y,"
               "cones,arrived,heading,turn_rate")
    NUMERIC = 16  # x .. turn_rate

    def __init__(self, ids: list[str], kinds: list[str], chunk_rows: int = 50_000):
        self.m = len(ids)
        self.rows_per_chunk = max(self.m, chunk_rows - chunk_rows % max(self.m, 1))
        self.buf = np.zeros((self.rows_per_chunk, self.NUMERIC))
        self.times = np.zeros(self.rows_per_chunk // max(self.m, 1))
        self.used = 0  # steps in buf

    def append(self, t: float, pos: np.ndarray, vel: np.ndarray, n: int, cmd: np.ndarray,
               att: np.ndarray, rep: np.ndarray, cc: np.ndarray, cones: np.ndarray,
               arrived: np.ndarray, heading: np.ndarray | None = None,
               turn_rate: np.ndarray | None = None) -> None:
        r0 = self.used * self.m
        blk = self.buf[r0 : r0 + self.m]
        blk[:, 0:2], blk[:, 2:4] = pos, vel
        blk[n:, 4:] = 0.0
        blk[:n, 4:6], blk[:n, 6:8], blk[:n, 8:10], blk[:n, 10:12] = cmd, att, rep, cc
        blk[:n, 12], blk[:n, 13] = cones, arrived
        blk[:, 14] = 0.0 if heading is None else heading
        blk[:, 15] = 0.0 if turn_rate is None else turn_rate
        self.times[self.used] = t
        self.used += 1
        if (self.used + 1) * self.m > self.rows_per_chunk:
            self.flush()

    def flush(self) -> None:
        raise NotImplementedError


class TrajectoryWriter(StepBuffer):
    """trajectory.csv, streamed in chunks of steps, under a temporary name until closed.

    One row per body per recorded step: t, body index, id, kind, position, velocity, the
    command and the planner's force terms (zero for obstacles), active cones, arrived,
    heading (rad) and turn rate (rad/s) (``kinematics.HeadingTrack``).
    """

    def __init__(self, path: Path, ids: list[str], kinds: list[str], chunk_rows: int = 50_000):
        super().__init__(ids, kinds, chunk_rows)
        self.path = path
        self.tmp = path.with_name(f".{path.name}.part")
        self.f = open(self.tmp, "w", encoding="utf-8", newline="\n")
        self.f.write(self.COLUMNS + "\n")
        self.prefix = [f"{b},{i},{k}," for b, (i, k) in enumerate(zip(ids, kinds, strict=True))]

    def flush(self) -> None:
        lines = []
        for s in range(self.used):  # formatting text: one pass per row is unavoidable
            t = f"{self.times[s]:.6g},"
            blk = self.buf[s * self.m : (s + 1) * self.m]
            for b in range(self.m):
                r = blk[b]
                lines.append(t + self.prefix[b] + ",".join(f"{x:.9g}" for x in r[:12])
                             + f",{int(r[12])},{int(r[13])},{r[14]:.9g},{r[15]:.9g}")
        if lines:
            self.f.write("\n".join(lines) + "\n")
        self.used = 0

    def close(self) -> None:
        self.flush()
        self.f.close()
        os.replace(self.tmp, self.path)


def atomic_write_bytes_from(path: Path, write) -> None:
    """Call ``write(file)`` on a temporary file beside ``path``, then rename it into place."""
    tmp = path.with_name(f".{path.name}.part")
    with open(tmp, "wb") as f:
        write(f)
    os.replace(tmp, path)
