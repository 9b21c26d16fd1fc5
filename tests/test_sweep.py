"""Sweeps on the process pool and on Dask, resuming, failed runs, and report.html."""

import csv
import os
import shutil
import subprocess
import sys

import pytest

from apfcc2d.apps.cli import main
from apfcc2d.apps.sweep import jobs, parse_seeds, parse_sets, run_job
from tests.conftest import WORLDS

SMALL = [str(WORLDS / "paper_smoothness.json"), str(WORLDS / "head_on.json")]
VOLATILE = {"wall_s"}


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _stable(rows):
    return sorted(({k: v for k, v in r.items() if k not in VOLATILE} for r in rows),
                  key=lambda r: r["key"])


def test_parsing_of_seeds_and_sets():
    assert parse_seeds("0-3,7") == [0, 1, 2, 3, 7]
    assert parse_sets(["planner.mu=0.5,1,2"]) == {"planner.mu": [0.5, 1, 2]}
    js = jobs(SMALL[:1], ["apf", "apfcc"], [0, 1], {"planner.mu": [0.5, 2]})
    # apf has no mu: its runs are not repeated per value
    assert len(js) == 2 * 1 + 2 * 2
    assert {j["set"]["planner.mu"] for j in js if j["planner"] == "apf"} == {"n/a"}


def test_sweep_on_pool_and_dask_agree(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    args = [*SMALL, "--planners", "apf,apfcc", "--seeds", "0-1", "--set", "planner.mu=0.5,2",
            "--quiet"]
    assert main(["sweep", *args, "-j", "2", "-o", str(tmp_path / "pool")]) == 0
    assert main(["sweep", *args, "--scheduler", "local", "-o", str(tmp_path / "dask")]) == 0
    pool, dask = _rows(tmp_path / "pool/results.csv"), _rows(tmp_path / "dask/results.csv")
    assert len(pool) == 2 * (2 + 4)
    assert _stable(pool) == _stable(dask)
    assert all(r["error"] == "" for r in pool)
    for name in ("summary.csv", "summary.md", "sweep_planner_mu.png"):
        assert (tmp_path / "pool" / name).stat().st_size > 100
    summary = _rows(tmp_path / "pool/summary.csv")
    assert {(r["planner"], r["planner.mu"]) for r in summary} == {
        ("apf", "n/a"), ("apfcc", "0.5"), ("apfcc", "2")}
    apfcc = [r for r in summary if r["planner"] == "apfcc"]
    assert all(float(r["success_rate"]) == 1.0 for r in apfcc)
    assert "runs in" in capsys.readouterr().out


def test_resume_skips_finished_rows(tmp_path, capsys):
    out = tmp_path / "s"
    base = ["sweep", SMALL[0], "--planners", "apfcc", "-j", "1", "-o", str(out), "--quiet"]
    assert main([*base, "--seeds", "0-1"]) == 0
    first = {r["key"]: r for r in _rows(out / "results.csv")}
    assert main([*base, "--seeds", "0-3"]) == 0
    assert "resuming" in capsys.readouterr().out
    rows = {r["key"]: r for r in _rows(out / "results.csv")}
    assert len(rows) == 4
    for k, r in first.items():
        assert rows[k]["wall_s"] == r["wall_s"]  # not run again
    assert main([*base, "--seeds", "0-3"]) == 0
    assert "4 of 4 runs already finished" in capsys.readouterr().out


def test_a_world_with_a_map_image_sweeps_from_any_folder(tmp_path, monkeypatch):
    """The image is found beside the world file, as ``run`` finds it: the sweep's check
    of the first job read it from the working folder and refused every such world."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "s"
    assert main(["sweep", str(WORLDS / "map_office.json"), "--seeds", "0", "-j", "1",
                 "-o", str(out), "--quiet"]) == 0
    (row,) = _rows(out / "results.csv")
    assert row["error"] == "" and row["all_arrived"] == "True"


def test_a_failing_run_is_a_row_with_its_error(tmp_path):
    job = jobs(SMALL[:1], ["apfcc"], [0], {})[0]
    job["world"] = str(tmp_path / "gone.json")
    row = run_job(job)
    assert row["error"].startswith("FileNotFoundError") and row["world"] == "gone"


def test_sweep_refuses_bad_arguments(tmp_path):
    for extra, fragment in ((["--seeds", "x"], "--seeds"), (["--set", "mu"], "--set"),
                            (["--set", "planner.mu=-1"], "planner.mu: must be >= 0"),
                            (["--planners", "nope"], "--planners")):
        r = subprocess.run([sys.executable, "-m", "apfcc2d", "sweep", SMALL[0], *extra, "-o",
                            str(tmp_path / "x")], capture_output=True, text=True)
        assert r.returncode == 2 and fragment in r.stderr and "Traceback" not in r.stderr


def test_resume_keeps_rows_of_other_sweeps_and_same_named_worlds_stay_apart(tmp_path):
    out = tmp_path / "s"
    base = ["sweep", SMALL[0], "--planners", "apfcc", "-j", "1", "-o", str(out), "--quiet"]
    assert main([*base, "--seeds", "0"]) == 0
    assert main([*base, "--seeds", "1"]) == 0
    assert sorted(r["seed"] for r in _rows(out / "results.csv")) == ["0", "1"]
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    for d in (a, b):
        shutil.copy(SMALL[0], d / "w.json")
    out2 = tmp_path / "t"
    assert main(["sweep", str(a / "w.json"), str(b / "w.json"), "-j", "1", "-o", str(out2),
                 "--quiet"]) == 0
    assert len(_rows(out2 / "results.csv")) == 2
    assert main(["sweep", str(a / "w.json"), str(a / "w.json"), "-o", str(out2)]) == 2


def test_sweep_over_kinematics_and_sensing(tmp_path, capsys):
    """--kinematics and --sensing are swept dimensions with their own columns; each row
    runs its world under that model and preset."""
    out = tmp_path / "sw"
    assert main(["sweep", str(WORLDS / "head_on.json"), "--kinematics", "holonomic,unicycle",
                 "--sensing", "exact,noisy", "-o", str(out), "-j", "1"]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert sorted((r["kinematics"], r["sensing"]) for r in rows) == [
        ("holonomic", "exact"), ("holonomic", "noisy"), ("unicycle", "exact"),
        ("unicycle", "noisy")]
    # four different runs, not one repeated: arrival times may tie at a step (both
    # unicycles arrive at 13.55 s), the clearance and energy of the paths do not
    runs = {(r["kinematics"], r["sensing"]): (r["time_all_arrived"], r["min_clearance"],
                                              r["E_total"]) for r in rows}
    assert len(set(runs.values())) == 4
    capsys.readouterr()
    assert main(["sweep", str(WORLDS / "head_on.json"), "--sensing", "blurry",
                 "-o", str(tmp_path / "bad")]) == 2
    assert "--sensing: unknown blurry" in capsys.readouterr().err


def test_pool_workers_run_numba_on_one_thread(monkeypatch) -> None:
    """Each worker of a -j pool keeps numba to one thread (the pool fills the cores), but
    a NUMBA_NUM_THREADS the user set is kept."""
    from apfcc2d.apps.sweep.execute import one_thread

    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")  # recorded, so the test leaves no trace
    monkeypatch.delenv("NUMBA_NUM_THREADS")
    one_thread()
    assert os.environ["NUMBA_NUM_THREADS"] == "1"
    monkeypatch.setenv("NUMBA_NUM_THREADS", "3")
    one_thread()
    assert os.environ["NUMBA_NUM_THREADS"] == "3"
