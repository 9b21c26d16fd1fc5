"""tasks.parquet: the task events of a run's agents (``agents[].task``) and pedestrians
(``obstacles[].behavior.task``), one row per event, in the order they happen (within a
step, agents before pedestrians); the columns are ``COLUMN_DOCS``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from apfcc2d.runfiles.outputs import commit
from apfcc2d.runfiles.trajectory import COMPRESSION, part_path

EVENTS = ("reached", "done")
#: tasks.parquet's columns and what they hold (docs/outputs.md is generated from this)
COLUMN_DOCS = {
    "t": "the time of the event (s)",
    "body": "the id of the agent or pedestrian",
    "kind": "`agent` (its `task`) or `pedestrian` (an obstacle's `behavior.task`)",
    "event": "`reached`: a target reached, ending a leg; `done`: the task ended",
    "index": "the target's index: its place among the points of a `waypoints` task, the "
             "draws so far less one of a `random` task",
    "x": "the target reached (m)",
    "y": "the target reached (m)",
    "leg_time": "the time from leaving the previous target, or the start, to reaching "
                "this one (s; a wait at the previous target not counted)",
}


def tasks_schema():
    """tasks.parquet's columns (pyarrow loads when the file is written or read)."""
    import pyarrow as pa

    types = {"t": pa.float64(), "body": pa.string(), "kind": pa.string(),
             "event": pa.string(), "index": pa.int64(), "x": pa.float64(),
             "y": pa.float64(), "leg_time": pa.float64()}
    return pa.schema([(k, types[k]) for k in COLUMN_DOCS])


class TaskEventsWriter:
    """Collects the (few) events as they come; writes the file once, on close. ``ids`` and
    ``kinds`` are every body's; an event's row is its body's index among them."""

    def __init__(self, path: Path, ids: list[str], kinds: list[str]) -> None:
        self.path, self.ids, self.kinds = path, np.array(ids, object), np.array(kinds, object)
        self.parts: list[tuple[float, tuple[np.ndarray, ...]]] = []

    def append(self, t: float, *events: tuple[np.ndarray, ...] | None) -> None:
        """This step's events: one tuple (row, kind 0 reached / 1 done, index, x, y, leg
        time) per source (agents, pedestrians), None where a source has none."""
        for ev in events:
            if ev is not None and len(ev[0]):
                self.parts.append((t, tuple(np.array(e) for e in ev)))

    def close(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = tasks_schema()
        cols: list[list] = [[] for _ in range(len(schema))]
        for t, (row, kind, index, x, y, leg) in self.parts:
            cols[0] += [t] * len(row)
            cols[1] += list(self.ids[row])
            cols[2] += list(self.kinds[row])
            cols[3] += [EVENTS[k] for k in kind]
            for c, v in zip(cols[4:], (index, x, y, leg), strict=True):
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

    return pq.ParquetFile(path).read().to_pylist()  # read_table: pyarrow.dataset
