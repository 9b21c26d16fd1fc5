"""Output folders and files: --force never deletes what is not a run, the old run survives a refused one, JSON holds no NaN."""

import json
import sys

from tests.conftest import WORLDS


def test_force_never_deletes_a_folder_that_is_not_a_run(tmp_path, capsys):
    from apfcc2d.apps.cli import main

    mine = tmp_path / "notes"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert main(["run", str(WORLDS / "head_on.json"), "-o", str(mine), "--force",
                 "--no-video"]) == 2
    assert (mine / "thesis.tex").read_text() == "precious"
    assert "not an earlier apfcc2d output folder" in capsys.readouterr().err


def test_force_keeps_the_old_run_when_the_new_one_is_refused(tmp_path, monkeypatch):
    from apfcc2d.apps.cli import main

    out = tmp_path / "r"
    assert main(["run", str(WORLDS / "head_on.json"), "-o", str(out), "--no-video",
                 "--quiet"]) == 0
    before = (out / "metrics.json").read_bytes()
    monkeypatch.setitem(sys.modules, "pyrvo", None)
    assert main(["run", str(WORLDS / "head_on.json"), "--planner", "orca", "-o", str(out),
                 "--force"]) == 2
    assert (out / "metrics.json").read_bytes() == before
    assert main(["compare", str(WORLDS / "head_on.json"), "--planners", "apf,orca", "-o",
                 str(tmp_path / "c")]) == 2


def test_nan_is_written_as_null(tmp_path):
    from apfcc2d.runfiles.outputs import write_json

    write_json(tmp_path / "m.json", {"a": float("nan"), "b": [1.0, float("inf")]})
    assert json.loads((tmp_path / "m.json").read_text()) == {"a": None, "b": [1.0, None]}
