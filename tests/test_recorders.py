"""Recorders: the loop hands every step to each, in order; the default ones write the files."""

from apfcc2d.runner import run
from apfcc2d.world import build


class Collect:
    def __init__(self):
        self.started = self.closed = False
        self.steps = []

    def start(self, sim):
        self.started = True

    def record(self, step):
        self.steps.append((step.k, step.t, step.arrived.copy()))

    def close(self, complete=True):
        self.closed = complete
        return []


def test_a_custom_recorder_sees_every_step(base_doc):
    rec = Collect()
    res = run(build(base_doc), recorders=[rec])
    assert rec.started and rec.closed
    assert [k for k, _, _ in rec.steps] == list(range(res.metrics["steps"] + 1))
    assert rec.steps[-1][1] == res.metrics["t_end"]


def test_default_recorders_write_their_files(base_doc, tmp_path):
    res = run(build(base_doc), tmp_path / "r", video=False)
    assert res.files == ["world.json", "trajectory.parquet", "steps.parquet", "paths.png",
                         "forces.png", "metrics.json"]
    assert all((tmp_path / "r" / f).stat().st_size > 0 for f in res.files)
    res = run(build(base_doc), tmp_path / "c", video=False, trajectory="csv")
    assert res.files == ["world.json", "trajectory.csv", "steps.parquet", "paths.png",
                         "forces.png", "metrics.json"]
    res = run(build(base_doc), tmp_path / "n", video=False, trajectory="none")
    assert res.files == ["world.json", "metrics.json"]

