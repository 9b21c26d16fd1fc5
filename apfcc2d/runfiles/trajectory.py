"""The recorded run in columns: trajectory.parquet and steps.parquet, and reading a run
folder's trajectory back (Parquet or CSV) for plots and re-rendering.

- ``trajectory.parquet``: the columns of trajectory.csv (``outputs.StepBuffer.COLUMNS``),
  one row per body per step, ``t`` float64, the other floats float32 (``FLOAT32``),
  ``body`` and ``cones`` int32, ``arrived`` bool, ``id`` and ``kind`` dictionary-encoded
  strings, one row group per buffer of whole steps (about 50k rows), written as the run
  goes. Readers give every float back as float64.
- ``steps.parquet``: one row per step: ``t``, ``contacts`` (contact begin events so far, as
  the video's status line shows them) and the active collision cones as list columns
  (``cone_agent``, ``cone_ax``, ``cone_ay``, ``cone_bx``, ``cone_by``: the agent and the two
  tangent points, float32, as the live video draws them), every step or every k-th
  (``apfcc2d run --cones-every K``), and navground's per-step records, one list entry
  per agent: ``efficacy`` (speed toward the target over max_speed),
  ``safety_violation`` (m into the safety margin) and ``deadlocked``
  (``RunMetrics.update_records``).

Both are written under a temporary name and renamed when closed; closing (also after a
signal or Ctrl-C) writes the Parquet footer, so a file with its final name is always valid.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from apfcc2d.runfiles.outputs import StepBuffer, commit

COMPRESSION = "zstd"
# Floats as byte streams (each byte of a float beside the same byte of its neighbours):
# zstd then finds the repeated exponents, about 15% smaller and 2.5x cheaper to write than
# dictionary attempts on floats (tools/bench_trajectory.py).
FLOATS = ("x", "y", "vx", "vy", "fx", "fy", "att_x", "att_y", "rep_x", "rep_y", "cc_x",
          "cc_y")
TURNS = ("heading", "turn_rate")  # after arrived (older runs' files lack them)
NUMERIC = ("t", "body", *FLOATS, "cones", "arrived", *TURNS)  # every column but id and kind
# Columns recorded as float32 (the rest of the floats as float64): a float32 keeps 24
# significant bits, a relative error of at most 2^-24 (6e-8: 0.05 mm at 800 m, 1e-7 N in
# a force of 2). The simulation runs in float64 and metrics.json is computed from it; the
# live video draws what is recorded (``as_recorded``), so a video drawn again from the
# files is the same.
FLOAT32 = (*FLOATS, *TURNS)
CONE_FLOAT32 = True  # steps.parquet's tangent points as float32 too
PRECISION = 2.0 ** -24
# each column of trajectory.parquet, in order, as docs/outputs.md shows it (gen_docs)
COLUMN_DOCS = {
    "t": "simulated time (s), float64", "body": "body index (agents first), int32",
    "id": "the body's id (dictionary-encoded)",
    "kind": "`agent` or `obstacle` (dictionary-encoded)",
    "x, y": "position (m)", "vx, vy": "velocity (m/s)",
    "fx, fy": "the planner's command (0 for obstacles)",
    "att_x, att_y, rep_x, rep_y, cc_x, cc_y": "its attraction, repulsion and collision-cone "
    "terms", "cones": "the agent's active collision cones, int32",
    "arrived": "the agent has arrived, bool", "heading": "heading (rad)",
    "turn_rate": "turn rate (rad/s)"}


def _float(c: str):
    import pyarrow as pa

    return pa.float32() if c in FLOAT32 else pa.float64()


def schema():
    """trajectory.parquet's columns (pyarrow loads when a file is written or read)."""
    import pyarrow as pa

    return pa.schema(
        [("t", pa.float64()), ("body", pa.int32()),
         ("id", pa.dictionary(pa.int32(), pa.string())),
         ("kind", pa.dictionary(pa.int8(), pa.string())),
         *[(c, _float(c)) for c in FLOATS], ("cones", pa.int32()), ("arrived", pa.bool_()),
         *[(c, _float(c)) for c in TURNS]])


def steps_schema():
    """steps.parquet's columns."""
    import pyarrow as pa

    f = pa.float32() if CONE_FLOAT32 else pa.float64()
    return pa.schema(
        [("t", pa.float64()), ("contacts", pa.int64()), ("cone_agent", pa.list_(pa.int32())),
         *[(c, pa.list_(f)) for c in ("cone_ax", "cone_ay", "cone_bx", "cone_by")],
         ("efficacy", pa.list_(pa.float64())), ("safety_violation", pa.list_(pa.float64())),
         ("deadlocked", pa.list_(pa.bool_()))])


def as_recorded(values: np.ndarray | None, column: str) -> np.ndarray | None:
    """``values`` as the files hold them (float32 columns rounded), back as float64: what
    the live video draws, so that a video drawn again from the files is the same."""
    if values is None or (column not in FLOAT32 and column != "cone"):
        return values
    if column == "cone" and not CONE_FLOAT32:
        return values
    return np.asarray(values, np.float64).astype(np.float32).astype(np.float64)


def part_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.part")


class ParquetTrajectoryWriter(StepBuffer):
    """trajectory.parquet: the CSV's rows, one row group per buffer of whole steps."""

    def __init__(self, path: Path, ids: list[str], kinds: list[str], chunk_rows: int = 50_000):
        import pyarrow as pa
        import pyarrow.parquet as pq

        super().__init__(ids, kinds, chunk_rows)
        self.path, self.tmp = path, part_path(path)
        self.schema = schema()
        self.writer = pq.ParquetWriter(self.tmp, self.schema, compression=COMPRESSION,
                                       use_dictionary=["id", "kind"],
                                       use_byte_stream_split=["t", *FLOATS, *TURNS])
        id_dict = pa.array(list(ids), pa.string())
        kind_names = sorted(set(kinds))
        kind_dict = pa.array(kind_names, pa.string())
        self.body = np.arange(self.m, dtype=np.int32)
        self.kind_idx = np.array([kind_names.index(k) for k in kinds], np.int8)
        self.id_dict, self.kind_dict = id_dict, kind_dict

    def flush(self) -> None:
        import pyarrow as pa

        rows = self.used * self.m
        if rows == 0:
            return
        b = self.buf[:, :rows]
        body = np.tile(self.body, self.used)
        cols = [pa.array(np.repeat(self.times[: self.used], self.m)), pa.array(body),
                pa.DictionaryArray.from_arrays(pa.array(body), self.id_dict),
                pa.DictionaryArray.from_arrays(pa.array(np.tile(self.kind_idx, self.used)),
                                               self.kind_dict)]
        def col(k: int, name: str) -> pa.Array:
            return pa.array(b[k].astype(np.float32) if name in FLOAT32 else b[k])

        cols += [col(k, c) for k, c in enumerate(FLOATS)]
        cols += [pa.array(b[12].astype(np.int32)), pa.array(b[13] != 0)]
        cols += [col(14, TURNS[0]), col(15, TURNS[1])]
        self.writer.write_table(pa.Table.from_arrays(cols, schema=self.schema),
                                row_group_size=rows)
        self.used = 0

    def close(self) -> None:
        self.flush()
        self.writer.close()
        commit(self.tmp, self.path)


class StepsWriter:
    """steps.parquet: per step, the contacts so far and the active cones (list columns)."""

    def __init__(self, path: Path, chunk_steps: int = 4096, chunk_cones: int = 50_000):
        import pyarrow.parquet as pq

        self.path, self.tmp = path, part_path(path)
        self.schema = steps_schema()
        self.writer = pq.ParquetWriter(
            self.tmp, self.schema, compression=COMPRESSION, use_dictionary=False,
            use_byte_stream_split=["t", "cone_ax", "cone_ay", "cone_bx", "cone_by"])
        self.chunk_steps, self.chunk_cones = chunk_steps, chunk_cones
        self._reset()

    def _reset(self) -> None:
        self.t: list[float] = []
        self.contacts: list[int] = []
        self.cone_i: list[np.ndarray] = []
        self.cone_a: list[np.ndarray] = []
        self.cone_b: list[np.ndarray] = []
        self.records: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.cones = 0

    def append(self, t: float, contacts: int, cone_i: np.ndarray, cone_a: np.ndarray,
               cone_b: np.ndarray, records: tuple | None = None) -> None:
        """``records``: (efficacy, safety violation, deadlocked), each (n,); None: empty."""
        z = np.zeros(0)
        eff, viol, dead = (z, z, z.astype(bool)) if records is None or records[0] is None \
            else records
        self.records.append((np.asarray(eff, float), np.asarray(viol, float),
                             np.asarray(dead, bool)))
        self.t.append(t)
        self.contacts.append(int(contacts))
        self.cone_i.append(np.asarray(cone_i, np.int32))
        self.cone_a.append(np.asarray(cone_a, float).reshape(-1, 2))
        self.cone_b.append(np.asarray(cone_b, float).reshape(-1, 2))
        self.cones += len(cone_i)
        if len(self.t) >= self.chunk_steps or self.cones >= self.chunk_cones:
            self.flush()

    def flush(self) -> None:
        import pyarrow as pa

        if not self.t:
            return
        offsets = pa.array(np.concatenate([[0], np.cumsum([len(c) for c in self.cone_i])])
                           .astype(np.int32))
        f = np.float32 if CONE_FLOAT32 else np.float64
        a, b = np.concatenate(self.cone_a).astype(f), np.concatenate(self.cone_b).astype(f)

        def lists(values: np.ndarray) -> pa.ListArray:
            return pa.ListArray.from_arrays(offsets, pa.array(np.ascontiguousarray(values)))

        cols = [pa.array(np.array(self.t, float)), pa.array(np.array(self.contacts, np.int64)),
                lists(np.concatenate(self.cone_i)), lists(a[:, 0]), lists(a[:, 1]),
                lists(b[:, 0]), lists(b[:, 1])]
        per = pa.array(np.concatenate([[0], np.cumsum([len(r[0]) for r in self.records])])
                       .astype(np.int32))
        for k in range(3):
            vals = np.concatenate([r[k] for r in self.records])
            cols.append(pa.ListArray.from_arrays(per, pa.array(vals)))
        self.writer.write_table(pa.Table.from_arrays(cols, schema=self.schema))
        self._reset()

    def close(self) -> None:
        self.flush()
        self.writer.close()
        commit(self.tmp, self.path)


# -- reading ----------------------------------------------------------------------------------

TRAJECTORY_NAMES = ("trajectory.parquet", "trajectory.csv")


def trajectory_path(run_dir: Path) -> Path | None:
    """A run folder's trajectory: trajectory.parquet, else trajectory.csv, else None."""
    for name in TRAJECTORY_NAMES:
        if (Path(run_dir) / name).is_file():
            return Path(run_dir) / name
    return None


def is_parquet(path: Path) -> bool:
    return Path(path).suffix == ".parquet"


def count_rows(path: Path) -> int:
    """Data rows of a trajectory file (Parquet: from its footer, without reading it)."""
    import pyarrow.parquet as pq

    if is_parquet(path):
        return pq.ParquetFile(path).metadata.num_rows
    with open(path) as f:
        return sum(1 for _ in f) - 1


def read_numeric(path: Path, columns: tuple[str, ...] = NUMERIC) -> dict[str, np.ndarray]:
    """The named columns of trajectory.parquet as numpy arrays (columns an older file
    lacks are left out), floats as float64."""
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(path)  # not pq.read_table: it imports pyarrow.dataset (0.12 s)
    names = set(pf.schema_arrow.names)
    columns = tuple(c for c in columns if c in names)
    table = pf.read(columns=list(columns))
    return {c: _wide(table.column(c).to_numpy()) for c in columns}


def _wide(a: np.ndarray) -> np.ndarray:
    """float32 columns back as float64 (the recorded values, exactly)."""
    return a.astype(np.float64) if a.dtype == np.float32 else a


def iter_steps(path: Path, m: int, columns: tuple[str, ...],
               batch_rows: int = 50_000) -> Iterator[dict[str, np.ndarray]]:
    """A trajectory step by step: for each step, each named column as an (m,) array (rows
    of one step are m consecutive rows, bodies in order). Parquet streams by batches; a
    CSV is read whole (it is the format for small runs)."""
    if not is_parquet(path):
        tr = load_trajectory(path)
        steps = len(tr["t"]) // m
        for s in range(steps):
            yield {c: tr[c][s * m : (s + 1) * m] for c in columns}
        return
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(path)
    carry: dict[str, np.ndarray] | None = None
    for batch in pf.iter_batches(batch_size=max(m, batch_rows - batch_rows % m),
                                 columns=list(columns)):
        cols = {c: _wide(batch.column(c).to_numpy(zero_copy_only=False)) for c in columns}
        if carry is not None:
            cols = {c: np.concatenate([carry[c], cols[c]]) for c in columns}
        whole = len(cols[columns[0]]) // m
        for s in range(whole):
            yield {c: cols[c][s * m : (s + 1) * m] for c in columns}
        carry = {c: cols[c][whole * m :] for c in columns}
    if carry is not None and len(carry[columns[0]]):
        raise ValueError(f"{path}: {len(carry[columns[0]])} rows left over: not whole steps "
                         f"of {m} bodies")


def iter_step_info(path: Path) -> Iterator[tuple[float, int, np.ndarray, np.ndarray,
                                                 np.ndarray]]:
    """steps.parquet row by row: t, contacts, cone agents (k,), tangent points a, b (k, 2)."""
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(path)
    for batch in pf.iter_batches(batch_size=4096):
        t = batch.column("t").to_numpy()
        contacts = batch.column("contacts").to_numpy()
        lists = {c: batch.column(c) for c in ("cone_agent", "cone_ax", "cone_ay", "cone_bx",
                                              "cone_by")}
        off = lists["cone_agent"].offsets.to_numpy()
        flat = {c: _wide(v.flatten().to_numpy()) for c, v in lists.items()}
        for s in range(len(t)):
            sl = slice(off[s] - off[0], off[s + 1] - off[0])
            yield (float(t[s]), int(contacts[s]), flat["cone_agent"][sl].astype(np.intp),
                   np.stack([flat["cone_ax"][sl], flat["cone_ay"][sl]], axis=1),
                   np.stack([flat["cone_bx"][sl], flat["cone_by"][sl]], axis=1))


def load_trajectory(path: Path) -> dict[str, np.ndarray]:
    """The numeric columns of trajectory.parquet or trajectory.csv, by name (id and kind
    left out)."""
    if is_parquet(path):
        return read_numeric(path)
    cols = Path(path).open().readline().strip().split(",")
    use = [i for i, c in enumerate(cols) if c not in ("id", "kind")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=use, ndmin=2)
    return {cols[c]: data[:, k] for k, c in enumerate(use)}


def every_kth_step(path: Path, m: int, k: int, columns: tuple[str, ...]) -> dict[str, np.ndarray]:
    """``columns`` of every k-th step of trajectory.parquet (m rows a step), read row
    group by row group: memory holds one group and the kept rows (``iter_batches`` held
    twice as much here)."""
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(path, pre_buffer=False)
    parts: dict[str, list[np.ndarray]] = {c: [] for c in columns}
    at = 0
    for g in range(pf.num_row_groups):
        group = pf.read_row_group(g, columns=list(columns))
        keep = ((at + np.arange(group.num_rows)) // m) % k == 0
        at += group.num_rows
        for c in columns:
            parts[c].append(_wide(group.column(c).to_numpy()[keep]))
    return {c: np.concatenate(v) for c, v in parts.items()}
