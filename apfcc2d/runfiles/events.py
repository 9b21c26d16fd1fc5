"""tasks.parquet: the task events of a run's agents, one row per event (``t``, ``agent``,
``event`` "reached" or "done", ``index`` of the target, its ``x``, ``y``, and
``leg_time``, the time from leaving the previous target, or the start, to reaching it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from apfcc2d.runfiles.outputs import commit
from apfcc2d.runfiles.trajectory import COMPRESSION, part_path

EVENTS = ("reached", "done")


def tasks_schema():
    """tasks.parquet's columns (pyarrow loads when the file is written or read)."""
    import pyarrow as pa

    return pa.schema([("t", pa.float64()), ("agent", pa.string()), ("event", pa.string()),
                      ("index", pa.int64()), ("x", pa.float64()), ("y", pa.float64()),
                      ("leg_time", pa.float64())])


class TaskEventsWriter:
    """Collects the (few) events as they come; writes the file once, on close."""

    def __init__(self, path: Path, ids: list[str]) -> None:
        self.path, self.ids = path, np.array(ids, object)
        self.parts: list[tuple[float, tuple[np.ndarray, ...]]] = []

    def append(self, t: float, events: tuple[np.ndarray, ...] | None) -> None:
        if events is not None and len(events[0]):
            self.parts.append((t, tuple(np.array(e) for e in events)))

    def close(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = tasks_schema()
        cols: list[list] = [[] for _ in range(7)]
        for t, (row, kind, index, x, y, leg) in self.parts:
            cols[0] += [t] * len(row)
            cols[1] += list(self.ids[row])
            cols[2] += [EVENTS[k] for k in kind]
            for c, v in zip(cols[3:], (index, x, y, leg), strict=True):
                c += v.tolist()
        table = pa.Table.from_arrays([pa.array(c, type=f.type) for c, f in
                                      zip(cols, schema, strict=True)],
                                     schema=schema)
        tmp = part_path(self.path)
        pq.write_table(table, tmp, compression=COMPRESSION)
        commit(tmp, self.path)


def read_task_events(path: Path) -> list[dict]:
    """tasks.parquet as a list of rows (dicts)."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()
