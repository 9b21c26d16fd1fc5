"""Hostile input and faults (issue 21): one line naming the field, file or argument, exit 2,
no traceback, nothing that existed before lost or changed, no hang past a signal."""

import fcntl
import json
import os
from pathlib import Path

from apfcc2d.apps.cli import main

TINY = {"name": "tiny", "dt": 0.1, "duration": 1.0,
        "bounds": {"min": [-5, -5], "max": [5, 5]},
        "agents": [{"id": "a", "start": [-1, 0], "goal": [1, 0]}]}


def tiny(tmp_path: Path, **over) -> str:
    """A world that runs in a fraction of a second."""
    p = tmp_path / "tiny.json"
    p.write_text(json.dumps({**TINY, **over}))
    return str(p)


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` and its bytes (symlinks as their target)."""
    out = {}
    for dirpath, _, files in os.walk(folder):
        for f in files:
            p = Path(dirpath) / f
            out[str(p.relative_to(folder))] = (os.readlink(p).encode() if p.is_symlink()
                                               else p.read_bytes())
    return out


def refused(capsys, rc: int, *words: str) -> str:
    """Exit 2 and one line on stderr holding ``words``, no traceback."""
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, err
    return err


def run_quiet(*args: str) -> int:
    return main(["run", *args, "--no-video", "--quiet", "--trajectory", "none"])


# -- 1. --force never deletes a user's files -------------------------------------------------

def test_force_on_the_current_folder_with_a_metrics_json_deletes_nothing(tmp_path, capsys,
                                                                         monkeypatch):
    world = tiny(tmp_path)
    (tmp_path / "metrics.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "x.py").write_text("print(1)")
    before = snapshot(tmp_path)
    monkeypatch.chdir(tmp_path)
    refused(capsys, run_quiet(world, "-o", ".", "--force"), "not replacing")
    assert snapshot(tmp_path) == before


def test_force_on_a_project_with_a_report_md_deletes_nothing(tmp_path, capsys):
    proj = tmp_path / "project"
    (proj / "src").mkdir(parents=True)
    (proj / "report.md").write_text("# mine")
    (proj / "src" / "main.c").write_text("int main(){}")
    before = snapshot(proj)
    for cmd in (["run", tiny(tmp_path), "--no-video"], ["compare", tiny(tmp_path)]):
        refused(capsys, main([*cmd, "-o", str(proj), "--force", "--quiet"]), str(proj),
                "not an earlier apfcc2d output")
        assert snapshot(proj) == before


def test_force_removes_only_the_files_apfcc2d_wrote(tmp_path, capsys):
    world, out = tiny(tmp_path), tmp_path / "out"
    assert run_quiet(world, "-o", str(out)) == 0
    marker = json.loads((out / ".apfcc2d-run").read_text())
    assert marker["kind"] == "run" and "metrics.json" in marker["files"]
    (out / "mine.txt").write_text("keep me")
    (out / "data").mkdir()
    (out / "data" / "x.csv").write_text("1,2")
    (tmp_path / "outside.txt").write_text("outside")
    marker["files"] += ["../outside.txt", str(tmp_path / "outside.txt"), "data"]
    (out / ".apfcc2d-run").write_text(json.dumps(marker))
    assert run_quiet(world, "-o", str(out), "--force") == 0
    assert (out / "mine.txt").read_text() == "keep me"
    assert (out / "data" / "x.csv").read_text() == "1,2"
    assert (tmp_path / "outside.txt").read_text() == "outside"
    assert json.loads((out / "metrics.json").read_text())["world"] == "tiny"


def test_force_never_replaces_the_folder_holding_the_world(tmp_path, capsys):
    out = tmp_path / "out"
    assert run_quiet(tiny(tmp_path), "-o", str(out)) == 0
    world = out / "w.json"
    world.write_text(json.dumps(TINY))
    before = snapshot(out)
    refused(capsys, run_quiet(str(world), "-o", str(out), "--force"), "holds", "w.json")
    assert snapshot(out) == before


def test_output_that_is_a_file_or_below_one_or_a_link(tmp_path, capsys):
    world = tiny(tmp_path)
    f = tmp_path / "afile"
    f.write_text("data")
    err = refused(capsys, run_quiet(world, "-o", str(f)), "is a file")
    assert "earlier run" not in err
    refused(capsys, run_quiet(world, "-o", str(f / "sub")), "is a file")
    assert run_quiet(world, "-o", str(tmp_path / "real")) == 0
    (tmp_path / "link").symlink_to(tmp_path / "real")
    before = snapshot(tmp_path / "real")
    refused(capsys, run_quiet(world, "-o", str(tmp_path / "link"), "--force"),
            "symbolic link")
    assert snapshot(tmp_path / "real") == before
    assert f.read_text() == "data"


def test_sweep_refuses_a_folder_it_did_not_write_and_a_file(tmp_path, capsys):
    world = tiny(tmp_path)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("x")
    refused(capsys, main(["sweep", world, "-o", str(mine), "--quiet", "-j", "1"]),
            "did not write")
    assert snapshot(mine) == {"thesis.tex": b"x"}
    f = tmp_path / "f.csv"
    f.write_text("x")
    refused(capsys, main(["sweep", world, "-o", str(f), "--quiet", "-j", "1"]), "is a file")


# -- 2. two writers, one folder --------------------------------------------------------------

def test_a_second_writer_into_a_locked_folder_is_refused(tmp_path, capsys):
    world, out = tiny(tmp_path), tmp_path / "out"
    assert run_quiet(world, "-o", str(out)) == 0
    before = snapshot(out)
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)  # another apfcc2d, writing there
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        refused(capsys, run_quiet(world, "-o", str(out), "--force"), "another apfcc2d")
        assert snapshot(out) == before
        refused(capsys, main(["sweep", world, "-o", str(out), "--quiet"]), str(out))
    finally:
        os.close(fd)
    assert run_quiet(world, "-o", str(out), "--force") == 0
