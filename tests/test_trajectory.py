"""trajectory.parquet and steps.parquet: the CSV's numbers, in row groups, valid after an
interruption; the cones and contacts each step had."""

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from apfcc2d.recording.runner import run
from apfcc2d.runfiles.outputs import TrajectoryWriter
from apfcc2d.runfiles.trajectory import (
    FLOAT32,
    PRECISION,
    ParquetTrajectoryWriter,
    as_recorded,
    iter_step_info,
    iter_steps,
    load_trajectory,
)
from apfcc2d.world import build, load
from tests.conftest import WORLDS


def _csv_lines(table: pa.Table) -> list[str]:
    """trajectory.parquet's rows formatted as TrajectoryWriter formats the CSV."""
    cols = table.to_pydict()
    names = TrajectoryWriter.COLUMNS.split(",")
    out = []
    for r in range(table.num_rows):
        v = [cols[c][r] for c in names]
        out.append(f"{v[0]:.6g},{v[1]},{v[2]},{v[3]},"
                   + ",".join(f"{x:.9g}" for x in v[4:16]) + f",{int(v[16])},{int(v[17])},"
                   + ",".join(f"{x:.9g}" for x in v[18:20]))
    return out


def test_parquet_holds_the_csv_numbers(tmp_path):
    world = load(WORLDS / "crossing.json")
    run(world, tmp_path / "p", video=False, plots=False)
    run(world, tmp_path / "c", video=False, plots=False, trajectory="csv")
    table = pq.read_table(tmp_path / "p" / "trajectory.parquet")
    assert table.column_names == TrajectoryWriter.COLUMNS.split(",")
    assert table.schema.field("id").type == pa.dictionary(pa.int32(), pa.string())
    assert table.schema.field("kind").type == pa.dictionary(pa.int8(), pa.string())
    assert all(table.schema.field(c).type == pa.float32() for c in FLOAT32)
    csv = (tmp_path / "c" / "trajectory.csv").read_text().splitlines()
    # the columns kept whole, formatted as the CSV formats them, are the CSV's text
    whole = [0, 1, 2, 3, 16, 17]  # t, body, id, kind, cones, arrived
    assert [[x.split(",")[k] for k in whole] for x in _csv_lines(table)] == \
        [[x.split(",")[k] for k in whole] for x in csv[1:]]
    p, c = load_trajectory(tmp_path / "p" / "trajectory.parquet"), \
        load_trajectory(tmp_path / "c" / "trajectory.csv")
    assert set(p) == set(c)
    for k in c:  # as numbers: the CSV's 9 significant digits (t: 6), float32's 2^-24
        rtol = 1e-5 if k == "t" else 1e-8 + (PRECISION if k in FLOAT32 else 0.0)
        assert p[k].dtype != np.float32
        assert np.allclose(p[k].astype(float), c[k], rtol=rtol, atol=1e-12), k
    assert any(not np.array_equal(p[k], c[k]) for k in FLOAT32)  # float32, not float64
    assert (tmp_path / "p" / "steps.parquet").read_bytes() == \
        (tmp_path / "c" / "steps.parquet").read_bytes()


def test_row_groups_hold_whole_steps(tmp_path):
    ids, kinds = ["a", "b", "o"], ["agent", "agent", "obstacle"]
    w = ParquetTrajectoryWriter(tmp_path / "t.parquet", ids, kinds, chunk_rows=10)
    rng = np.random.default_rng(0)
    for k in range(11):
        w.append(k * 0.1, rng.normal(size=(3, 2)), rng.normal(size=(3, 2)), 2,
                 *(rng.normal(size=(2, 2)) for _ in range(4)), np.array([k, 1]),
                 np.array([k > 5, False]))
    assert not (tmp_path / "t.parquet").exists()  # a temporary name until closed
    w.close()
    meta = pq.ParquetFile(tmp_path / "t.parquet").metadata
    assert meta.num_rows == 33 and meta.num_row_groups == 4  # steps 3, 3, 3, 2
    assert all(meta.row_group(g).num_rows % 3 == 0 for g in range(meta.num_row_groups))
    steps = list(iter_steps(tmp_path / "t.parquet", 3, ("t", "body", "id", "arrived"),
                            batch_rows=4))
    assert len(steps) == 11 and [s["t"][0] for s in steps] == pytest.approx(
        [k * 0.1 for k in range(11)])
    assert list(steps[7]["id"]) == ids and list(steps[7]["arrived"]) == [True, False, False]


class StopAt:
    """Raises KeyboardInterrupt at step k, as Ctrl-C inside the loop would."""

    def __init__(self, k):
        self.k = k

    def start(self, sim):
        pass

    def record(self, step):
        if step.k == self.k:
            raise KeyboardInterrupt

    def close(self, complete=True):
        return []


def test_an_interrupted_run_leaves_valid_parquet(base_doc, tmp_path):
    from apfcc2d.recording.recorders import default_recorders

    out = tmp_path / "r"
    out.mkdir()
    recs = [StopAt(30), *default_recorders(out, False, True, True, None, "")]
    with pytest.raises(KeyboardInterrupt) as e:
        run(build(base_doc), out, recorders=recs)
    m = e.value.result.metrics
    assert m["interrupted"] and m["steps"] == 30
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json", "steps.parquet", "trajectory.parquet", "world.json"]
    table = pq.read_table(out / "trajectory.parquet")
    assert table.num_rows == 4 * 30 and table.column("t")[-1].as_py() == m["t_end"]
    assert pq.read_table(out / "steps.parquet").num_rows == 30


class Cones:
    def __init__(self):
        self.rows = []

    def start(self, sim):
        pass

    def record(self, step):
        o = step.out
        self.rows.append((step.t, step.contacts, o.cone_i.copy(), o.cone_a.copy(),
                          o.cone_b.copy()))

    def close(self, complete=True):
        return []


def test_steps_file_holds_each_steps_contacts_and_cones(tmp_path):
    from apfcc2d.recording.recorders import StepInfo

    doc = json.loads((WORLDS / "crossing.json").read_text())
    # without the keep-right lean, whose choices leave every cone in crossing
    doc["planner"] = {**doc.get("planner", {"type": "apfcc"}), "partner_side": 0.0}
    world = build(doc)
    live, rec = Cones(), StepInfo(tmp_path)
    run(world, tmp_path, recorders=[rec, live])
    got = list(iter_step_info(tmp_path / "steps.parquet"))
    assert len(got) == len(live.rows) and sum(len(r[2]) for r in live.rows) > 0
    for (t, c, i, a, b), (t2, c2, i2, a2, b2) in zip(live.rows, got, strict=True):
        assert t == t2 and c == c2  # the tangent points as recorded (float32), exactly
        assert np.array_equal(i, i2) and np.array_equal(as_recorded(a, "cone").reshape(-1, 2), a2)
        assert np.array_equal(as_recorded(b, "cone").reshape(-1, 2), b2)
        assert np.allclose(a.reshape(-1, 2), a2, rtol=PRECISION, atol=0)


@pytest.mark.parametrize("every", [0, 3])
def test_cones_every_kth_step_or_never(tmp_path, every):
    """--cones-every K keeps the cones of steps 0, K, 2K, ... (0: none); contacts stay."""
    from apfcc2d.recording.recorders import StepInfo

    world = load(WORLDS / "crossing.json")
    live, rec = Cones(), StepInfo(tmp_path, cones_every=every)
    run(world, tmp_path, recorders=[rec, live])
    got = list(iter_step_info(tmp_path / "steps.parquet"))
    assert len(got) == len(live.rows)
    for k, ((t, c, i, _, _), (t2, c2, i2, _, _)) in enumerate(zip(live.rows, got, strict=True)):
        assert t == t2 and c == c2
        kept = every > 0 and k % every == 0
        assert np.array_equal(i2, i if kept else i[:0])
    assert sum(len(r[2]) for r in got) == (0 if every == 0 else
                                           sum(len(r[2]) for r in live.rows[::every]))
