"""The command line end to end: exit codes, output files, and the MP4 itself."""

import json
import re
import subprocess
import sys

import pytest

from apfcc2d.apps.cli import main
from apfcc2d.render.video import expected_frames
from tests.conftest import WORLDS, count_frames, probe


def test_run_writes_h264_video_and_metrics(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(WORLDS / "head_on.json")]) == 0
    out = tmp_path / "runs" / "head_on"
    names = {p.name for p in out.iterdir()}
    assert {"video.mp4", "metrics.json", "trajectory.parquet", "steps.parquet", "world.json",
            "paths.png", "forces.png"} <= names
    assert not [n for n in names if n.endswith(".part") or ".part." in n]
    m = json.loads((out / "metrics.json").read_text())
    assert [a["status"] for a in m["summary"]["agents"]] == ["arrived", "arrived"]
    assert m["summary"]["contacts"] == 0 and m["expect"]["ok"]
    info = probe(out / "video.mp4")
    assert re.search(r"Video: h264 .*yuv420p", info), info
    data = (out / "video.mp4").read_bytes()
    assert data.find(b"moov") < data.find(b"mdat")  # faststart: playable while downloading
    want = expected_frames(m["t_end"], 30, 1.0)
    assert m["video"]["frames"] == want
    assert count_frames(out / "video.mp4") == want
    import pyarrow.parquet as pq

    table = pq.read_table(out / "trajectory.parquet")
    assert table.column_names[:10] == ["t", "body", "id", "kind", "x", "y", "vx", "vy", "fx", "fy"]
    assert table.num_rows == 2 * (m["steps"] + 1)
    text = capsys.readouterr().out
    assert "2/2 arrived" in text and f"wrote {out.relative_to(tmp_path)}" in text


def test_second_run_never_overwrites_and_force_replaces(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    world = str(WORLDS / "head_on.json")
    assert main(["run", world, "--no-video", "--quiet"]) == 0
    first = (tmp_path / "runs/head_on/metrics.json").read_bytes()
    assert main(["run", world, "--no-video", "--quiet"]) == 0
    assert "wrote runs/head_on-2 instead" in capsys.readouterr().out
    assert (tmp_path / "runs/head_on/metrics.json").read_bytes() == first
    assert (tmp_path / "runs/head_on-2/metrics.json").exists()
    (tmp_path / "runs/head_on/stale.txt").write_text("old")
    assert main(["run", world, "--no-video", "--quiet", "--force"]) == 0
    assert (tmp_path / "runs/head_on/stale.txt").read_text() == "old"  # not apfcc2d's
    marker = json.loads((tmp_path / "runs/head_on/.apfcc2d-run").read_text())
    assert marker["kind"] == "run" and "metrics.json" in marker["files"]
    assert not (tmp_path / "runs/head_on-3").exists()


@pytest.mark.parametrize("planner,code,status", [("apf", 1, "stuck"), ("apfcc", 0, "arrived")])
def test_local_minimum_apf_stuck_apfcc_arrives(tmp_path, capsys, planner, code, status):
    out = tmp_path / planner
    rc = main(["run", str(WORLDS / "paper_local_minimum.json"), "--planner", planner,
               "-o", str(out), "--no-video"])
    assert rc == code
    m = json.loads((out / "metrics.json").read_text())
    assert m["summary"]["agents"][0]["status"] == status
    if code:
        assert "expectation failed: reach_goal" in capsys.readouterr().out


def test_bad_world_exits_2_with_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.json"
    doc = json.loads((WORLDS / "head_on.json").read_text())
    doc["agents"][0]["radius"] = 0
    bad.write_text(json.dumps(doc))
    r = subprocess.run([sys.executable, "-m", "apfcc2d", "run", str(bad)], cwd=tmp_path,
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr == f"apfcc2d: {bad}: agents[0].radius: must be > 0\n"
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("argv,fragment", [
    (["run", "missing.json"], "missing.json: (file): cannot read"),
    (["run", str(WORLDS / "head_on.json"), "--planner", "nope"], "--planner: unknown planner"),
    (["frobnicate"], "invalid choice"),
])
def test_usage_errors_exit_2(tmp_path, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    r = subprocess.run([sys.executable, "-m", "apfcc2d", *argv], capture_output=True, text=True)
    assert r.returncode == 2 and fragment in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_a_closed_pipe_is_no_traceback(tmp_path):
    """`apfcc2d schema | head -1` (more than a pipe holds): the reader leaves early."""
    import os
    import subprocess
    import sys

    r = subprocess.run(f"'{sys.executable}' -m apfcc2d schema | head -1", shell=True,
                       capture_output=True, text=True, cwd=tmp_path,
                       env={**os.environ, "PYTHONPATH": str(WORLDS.parent)})
    assert r.stdout.startswith("{") and "Traceback" not in r.stderr


def test_the_program_freezes_its_objects_before_it_ends(monkeypatch, capsys):
    """main() without arguments is the program, which ends on return: it freezes its
    objects so that the interpreter's last collection walks none of them; main(argv), a
    call from Python, leaves the collector alone."""
    import gc

    gc.unfreeze()
    assert main(["planners"]) == 0 and gc.get_freeze_count() == 0
    monkeypatch.setattr(sys, "argv", ["apfcc2d", "planners"])
    try:
        assert main() == 0 and gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()
