"""What the robots sensed, on disk: perceived.parquet (one row per step: the agents'
perceived bodies as list columns ``agent``, ``x``, ``y``) beside lidar.parquet, and reading
both back step by step, so that ``apfcc2d render`` draws fields of view, perceived bodies
and lidar rays (``render.show_sensing``) exactly as the live video did.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from apfcc2d.runfiles.outputs import commit
from apfcc2d.runfiles.trajectory import COMPRESSION, part_path


def perceived_schema():
    """perceived.parquet's columns (pyarrow loads when a file is written or read)."""
    import pyarrow as pa

    return pa.schema([("t", pa.float64()), ("agent", pa.list_(pa.int32())),
                      ("x", pa.list_(pa.float64())), ("y", pa.list_(pa.float64())),
                      ("view", pa.list_(pa.float64()))])


class PerceivedWriter:
    """perceived.parquet, written in row groups of ``chunk_steps`` steps, renamed into
    place on close (an interrupted run leaves no half file under the name)."""

    def __init__(self, path: Path, chunk_steps: int = 2048) -> None:
        import pyarrow.parquet as pq

        self.path, self.tmp = path, part_path(path)
        self.schema = perceived_schema()
        self.writer = pq.ParquetWriter(self.tmp, self.schema, compression=COMPRESSION)
        self.chunk_steps = chunk_steps
        self.t: list[float] = []
        self.agent: list[np.ndarray] = []
        self.q: list[np.ndarray] = []
        self.view: list[np.ndarray] = []

    def append(self, t: float, agent: np.ndarray, q: np.ndarray, view: np.ndarray) -> None:
        self.t.append(t)
        self.agent.append(np.asarray(agent, np.int32))
        self.q.append(np.asarray(q, float).reshape(-1, 2))
        self.view.append(np.asarray(view, float))
        if len(self.t) >= self.chunk_steps:
            self.flush()

    def flush(self) -> None:
        import pyarrow as pa

        if not self.t:
            return
        off = pa.array(np.r_[0, np.cumsum([len(a) for a in self.agent])].astype(np.int32))
        q = np.concatenate(self.q)

        def lists(v: np.ndarray) -> pa.ListArray:
            return pa.ListArray.from_arrays(off, pa.array(np.ascontiguousarray(v)))

        n = len(self.view[0])
        view = pa.ListArray.from_arrays(pa.array((np.arange(len(self.t) + 1) * n)
                                                 .astype(np.int32)),
                                        pa.array(np.concatenate(self.view)))
        cols = [pa.array(np.array(self.t, float)), lists(np.concatenate(self.agent)),
                lists(q[:, 0]), lists(q[:, 1]), view]
        self.writer.write_table(pa.Table.from_arrays(cols, schema=self.schema))
        self.t, self.agent, self.q, self.view = [], [], [], []

    def close(self) -> None:
        self.flush()
        self.writer.close()
        commit(self.tmp, self.path)


def iter_perceived(path: Path) -> Iterator[tuple[float, tuple]]:
    """perceived.parquet step by step: t and ((agents (k,), perceived positions (k, 2)),
    where each sensor points (n,))."""
    import pyarrow.parquet as pq

    for batch in pq.ParquetFile(path).iter_batches(batch_size=4096):
        t = batch.column("t").to_numpy()
        cols = {c: batch.column(c) for c in ("agent", "x", "y")}
        off = cols["agent"].offsets.to_numpy()
        flat = {c: v.flatten().to_numpy() for c, v in cols.items()}
        view = batch.column("view")
        n = len(view[0]) if len(view) else 0
        views = view.flatten().to_numpy().reshape(len(t), n)
        for s in range(len(t)):
            sl = slice(off[s] - off[0], off[s + 1] - off[0])
            yield float(t[s]), ((flat["agent"][sl].astype(np.intp),
                                 np.stack([flat["x"][sl], flat["y"][sl]], axis=1)), views[s])


def iter_lidar(path: Path, n: int) -> Iterator[tuple[float, np.ndarray]]:
    """lidar.parquet step by step: t and the (n, beams) ranges."""
    import pyarrow.parquet as pq

    for batch in pq.ParquetFile(path).iter_batches(batch_size=4096 * n):
        t = batch.column("t").to_numpy()
        ranges = batch.column("ranges")
        beams = len(ranges[0]) if len(ranges) else 0
        flat = ranges.flatten().to_numpy().reshape(len(t), beams)
        for s in range(0, len(t), n):
            yield float(t[s]), flat[s:s + n]


def lidar_schema():
    """lidar.parquet's columns (pyarrow loads when a file is written or read)."""
    import pyarrow as pa

    return pa.schema([("t", pa.float64()), ("agent", pa.int32()),
                      ("ranges", pa.list_(pa.float64()))])


class LidarWriter:
    """lidar.parquet: one row per agent per step, ``t``, ``agent``, ``ranges`` (list)."""

    def __init__(self, path: Path, chunk_steps: int = 2048):
        import pyarrow.parquet as pq

        self.schema = lidar_schema()
        self.path, self.tmp = path, part_path(path)
        self.writer = pq.ParquetWriter(self.tmp, self.schema, compression=COMPRESSION)
        self.chunk_steps = chunk_steps
        self.t: list[float] = []
        self.scans: list[np.ndarray] = []

    def append(self, t: float, ranges: np.ndarray) -> None:
        self.t.append(t)
        self.scans.append(np.asarray(ranges, float))
        if len(self.t) >= self.chunk_steps:
            self.flush()

    def flush(self) -> None:
        import pyarrow as pa

        if not self.t:
            return
        n, b = self.scans[0].shape
        flat = np.concatenate([s.ravel() for s in self.scans])
        offsets = pa.array((np.arange(len(self.t) * n + 1) * b).astype(np.int32))
        cols = [pa.array(np.repeat(np.array(self.t, float), n)),
                pa.array(np.tile(np.arange(n, dtype=np.int32), len(self.t))),
                pa.ListArray.from_arrays(offsets, pa.array(flat))]
        self.writer.write_table(pa.Table.from_arrays(cols, schema=self.schema))
        self.t, self.scans = [], []

    def close(self) -> None:
        self.flush()
        self.writer.close()
        commit(self.tmp, self.path)
