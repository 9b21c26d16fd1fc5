"""Sweeps on the process pool and on Dask, resuming, failed runs, and report.html."""

import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from apfcc2d.cli import main
from apfcc2d.sweep import jobs, parse_seeds, parse_sets, run_job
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


def test_report_for_a_run_and_a_sweep(tmp_path):
    run_dir = tmp_path / "run"
    assert main(["run", str(WORLDS / "head_on.json"), "-o", str(run_dir), "--quiet"]) == 0
    assert main(["report", str(run_dir)]) == 0
    page = (run_dir / "report.html").read_text()
    assert '<table class="agents">' in page and "data:video/mp4;base64," in page
    assert page.count("data:image/png;base64,") == 2
    sweep_dir = tmp_path / "sweep"
    assert main(["sweep", SMALL[0], "--seeds", "0-1", "-j", "1", "--video", "-o",
                 str(sweep_dir), "--quiet"]) == 0
    assert len(list((sweep_dir / "videos").glob("*.mp4"))) == 2
    assert main(["report", str(sweep_dir)]) == 0
    page = (sweep_dir / "report.html").read_text()
    assert '<table class="results">' in page and page.count("<video") == 2
    assert main(["report", str(tmp_path)]) == 2


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(not CHROMIUM and os.environ.get("CI") != "true",
                    reason="headless Chromium is not installed (CI installs it)")
def test_report_video_plays_in_a_real_browser(tmp_path):
    assert CHROMIUM, "CI must install Chromium (Debian package chromium)"
    run_dir = tmp_path / "run"
    assert main(["run", str(WORLDS / "head_on.json"), "-o", str(run_dir), "--quiet"]) == 0
    assert main(["report", str(run_dir)]) == 0
    m = json.loads((run_dir / "metrics.json").read_text())
    expected = m["video"]["frames"] / m["video"]["fps"]
    with tempfile.TemporaryDirectory() as profile:
        r = subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", "--virtual-time-budget=20000",
             "--dump-dom", (run_dir / "report.html").as_uri()],
            capture_output=True, text=True, timeout=120)
    dom = r.stdout
    assert "<title>apfcc2d run: head_on</title>" in dom, r.stderr[-2000:]
    assert '<table class="agents">' in dom
    status = re.search(r'id="video-0-status"[^>]*>', dom).group(0)
    ready = int(re.search(r'data-ready-state="(\d+)"', status).group(1))
    duration = float(re.search(r'data-duration="([0-9.]+)"', status).group(1))
    assert ready >= 2, status
    assert duration == pytest.approx(expected, abs=0.05)
    assert Path(run_dir / "report.html").stat().st_size > 10000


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
