"""Recorders: the loop hands every step to each, in order; the default ones write the files."""

import gc

import apfcc2d.recording.runner as runner
from apfcc2d.recording.runner import run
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



def test_a_large_trajectory_is_plotted_from_every_kth_step(base_doc, tmp_path, monkeypatch):
    """Beyond PLOT_ROWS the plots read every k-th step of the Parquet file (streamed); a
    CSV beyond MAX_ROWS is not plotted."""
    import numpy as np

    from apfcc2d.render import plots
    from apfcc2d.runfiles.trajectory import count_rows, every_kth_step, read_numeric

    res = run(build(base_doc), tmp_path / "r", video=False)
    path = tmp_path / "r" / "trajectory.parquet"
    rows = count_rows(path)
    m = len(build(base_doc).agents) + len(build(base_doc).obstacles)
    sub = every_kth_step(path, m, 3, plots.PLOT_COLUMNS)
    full = read_numeric(path)
    steps = np.unique(full["t"])
    assert np.array_equal(np.unique(sub["t"]), steps[::3])
    assert np.array_equal(sub["x"], full["x"][(np.arange(rows) // m) % 3 == 0])
    monkeypatch.setattr(plots, "MAX_ROWS", rows // 3)
    monkeypatch.setattr(plots, "PLOT_ROWS", rows // 3)
    read = []
    monkeypatch.setattr(plots, "every_kth_step", lambda *a: read.append(a[2]) or
                        every_kth_step(*a))
    (tmp_path / "r" / "paths.png").unlink()
    assert plots.plot_run(path, tmp_path / "r", build(base_doc)) == ["paths.png", "forces.png"]
    assert (tmp_path / "r" / "paths.png").stat().st_size > 0
    assert read == [-(-rows // (rows // 3))]  # streamed, every k-th step
    run(build(base_doc), tmp_path / "c", video=False, trajectory="csv")
    assert plots.plot_run(tmp_path / "c" / "trajectory.csv", tmp_path / "c",
                          build(base_doc)) == []
    assert res.files[-1] == "metrics.json"


def test_a_run_leaves_the_collector_as_it_found_it(base_doc, monkeypatch):
    """run freezes the objects alive when its loop starts (fewer objects for every full
    collection to walk) and collects the young generation less often, then thaws them
    and restores the threshold; a freeze made by someone else (before a fork) is kept, and
    then run freezes nothing."""
    seen: list[int] = []
    young: list[int] = []
    loop = runner.loop

    def counting(*args, **kwargs):
        seen.append(gc.get_freeze_count())
        young.append(gc.get_threshold()[0])
        return loop(*args, **kwargs)

    monkeypatch.setattr(runner, "loop", counting)
    gc.unfreeze()
    threshold = gc.get_threshold()
    run(build(base_doc))
    assert seen[0] > 0 and gc.get_freeze_count() == 0
    assert young[0] == max(threshold[0], runner.YOUNG) and gc.get_threshold() == threshold
    try:
        gc.freeze()
        before = gc.get_freeze_count()
        run(build(base_doc))
        # nothing more frozen (the world built since would be), nothing thawed (frozen
        # objects freed by their reference counts leave the count)
        assert 0 < seen[1] <= before and 0 < gc.get_freeze_count() <= before
    finally:
        gc.unfreeze()
