"""What the command line says to a newcomer: help at every level with defaults, --quiet,
every problem of a world file at once, the progress bar's end, one-line refusals, a note on
a seed sweep that cannot vary, and counts in the right number."""

import argparse
import io
import json
import subprocess
import sys

import pytest

from apfcc2d.apps import commands
from apfcc2d.apps.cli import build_parser, main
from apfcc2d.apps.sweep import seedless
from apfcc2d.world import load
from tests.conftest import BASE, WORLDS


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    p = build_parser()
    act = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return dict(act.choices)


def test_top_level_help_says_what_the_tool_is(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "simulates robots that avoid each other" in out
    assert "Command line: argument parsing" not in out
    assert "exit status" in out and "run worlds/crossing.json" in out


@pytest.mark.parametrize("name", sorted(_subparsers()))
def test_every_command_describes_itself_its_arguments_and_defaults(name):
    sub = _subparsers()[name]
    assert sub.description and len(sub.description) > 30, name
    text = sub.format_help()
    for a in sub._actions:
        assert a.help, f"{name}: {a.dest} has no help"
        shown = a.default not in (None, False, argparse.SUPPRESS) and a.option_strings
        if shown and not isinstance(a.default, bool):
            assert f"default: {a.default}" in " ".join(text.split()) or "default" in a.help, \
                (name, a.dest)


def test_defaults_that_were_hidden_are_shown():
    helps = {n: " ".join(p.format_help().split()) for n, p in _subparsers().items()}
    assert "(default: apf,apfcc)" in helps["compare"]
    assert "(default: runs/compare)" in helps["compare"]
    assert "(default: 0)" in helps["sweep"] and "(default: apfcc)" in helps["sweep"]
    assert "(default: runs/sweep)" in helps["sweep"] and "(default: runs/paper)" in helps["paper"]


def test_quiet_compare_and_sweep_print_no_table(tmp_path, capsys):
    w = str(WORLDS / "head_on.json")
    assert main(["compare", w, "--planners", "apfcc", "-o", str(tmp_path / "c"),
                 "--quiet"]) == 0
    out = capsys.readouterr()
    assert out.out.splitlines() == [f"wrote {tmp_path / 'c'}: compare.csv, compare.md"]
    assert out.err == ""
    assert main(["sweep", w, "-j", "1", "-o", str(tmp_path / "s"), "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 and lines[0].startswith("1 run in "), lines


def test_quiet_paper_prints_no_table(tmp_path, capsys, monkeypatch):
    table = {"paper": {"E_apf": 1.0, "E_apfcc": 0.5, "ratio": 2.0},
             "smoothness": {"surface": {"E_apf": 1.0, "E_apfcc": 0.5, "ratio": 2.0}}}
    monkeypatch.setattr(commands, "run_paper", lambda out, worlds, say: {"table": table,
                                                                    "files": ["report.md"]})
    args = ["paper", "--worlds", str(WORLDS), "-o", str(tmp_path / "p")]
    assert main([*args, "--quiet"]) == 0
    assert capsys.readouterr().out.splitlines() == [f"wrote {tmp_path / 'p'}: report.md"]
    assert main([*args, "--force"]) == 0
    assert "E_APF-CC" in capsys.readouterr().out


def test_validate_reports_every_error_of_a_file_in_one_pass(tmp_path, capsys):
    doc = json.loads(json.dumps(BASE))
    doc["dtt"] = 0.1
    doc["agents"][0]["radiuss"] = 0.5
    doc["agents"][1]["max_speed"] = -1
    doc["obstacles"][1]["radius"] = "big"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["validate", str(bad), str(WORLDS / "trap.json")]) == 2
    out = capsys.readouterr()
    assert out.err.splitlines() == [
        f"apfcc2d: {bad}: (top level): unknown key 'dtt' (did you mean 'dt'?)",
        f"apfcc2d: {bad}: agents[0]: unknown key 'radiuss' (did you mean 'radius'?)",
        f"apfcc2d: {bad}: agents[1].max_speed: must be > 0",
        f"apfcc2d: {bad}: obstacles[1].radius: must be a number or null",
    ]
    assert "trap.json: ok (1 agent, 25 obstacles," in out.out  # "1 agent", not "1 agents"


def test_validate_still_names_a_semantic_or_syntax_problem_in_one_line(tmp_path, capsys):
    (tmp_path / "a.json").write_text("{")
    doc = json.loads(json.dumps(BASE))
    doc["agents"][1]["start"] = doc["agents"][0]["start"]
    (tmp_path / "b.json").write_text(json.dumps(doc))
    assert main(["validate", str(tmp_path / "a.json"), str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "invalid JSON" in err[0] and "b.json: agents" in err[1], err


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_ends_at_100_percent_when_all_arrive_early(tmp_path, monkeypatch):
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["run", str(WORLDS / "head_on.json"), "-o", str(tmp_path / "r"), "--no-video",
                 "--trajectory", "none"]) == 0
    last = err.getvalue().replace("\r", "\n").strip().splitlines()[-1]
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert m["t_end"] < 0.5 * load(WORLDS / "head_on.json").duration  # ends early
    assert "100%" in last and f"{m['t_end']:.1f}/{m['t_end']:.1f} sim s" in last, last


def test_render_without_a_trajectory_prints_only_its_line(tmp_path):
    run = tmp_path / "run"
    assert main(["run", str(WORLDS / "head_on.json"), "-o", str(run), "--no-video",
                 "--trajectory", "none", "--quiet"]) == 0
    r = subprocess.run([sys.executable, "-m", "apfcc2d", "render", str(run)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.splitlines() == [f"apfcc2d: {run}: no trajectory.parquet or "
                                     "trajectory.csv (the run was made with --trajectory none)"]
    assert not list(run.glob("*.mp4*"))


def test_a_seed_sweep_of_a_world_without_randomness_says_so(tmp_path, capsys):
    fixed = str(WORLDS / "head_on.json")
    assert seedless([fixed], ["apfcc"], [0, 1], {}) == [fixed]
    assert seedless([fixed], ["apfcc"], [0], {}) == []  # one seed: nothing to say
    assert seedless([fixed], ["apfcc"], [0, 1], {"sensing": ["exact", "noisy"]}) == []
    gen = tmp_path / "gen.json"
    gen.write_text(json.dumps({**BASE, "generate": [
        {"type": "crowd", "n": 2, "radius": [0.3, 0.5], "speed": [0.5, 1.0]}]}))
    assert seedless([str(gen)], ["apfcc"], [0, 1], {}) == []
    assert main(["sweep", fixed, "--seeds", "0-1", "-j", "1", "-o", str(tmp_path / "s"),
                 "--quiet"]) == 0
    assert (f"note: {fixed} uses no randomness (no generator, no noise): its 2 seeds are 2 "
            "identical runs") in capsys.readouterr().out


def test_run_set_changes_one_run_and_world_json_records_it(tmp_path, capsys):
    """``run --set``: a world value for one run, without editing the file; planner.KEY
    reaches an agent's own planner block too; what is refused is one line, exit 2."""
    doc = {"name": "two", "dt": 0.1, "duration": 20.0, "seed": 0,
           "agents": [{"id": "a", "start": [0, 0], "goal": [6, 0]},
                      {"id": "b", "start": [6, 1], "goal": [0, 1],
                       "planner": {"type": "apfcc", "horizon": 4.0}}]}
    w = tmp_path / "two.json"
    w.write_text(json.dumps(doc))
    args = ["run", str(w), "--no-video", "--trajectory", "none", "--quiet"]
    assert main([*args, "-o", str(tmp_path / "a")]) == 0
    assert main([*args, "-o", str(tmp_path / "b"), "--set", "duration=2",
                 "--set", "planner.horizon=3"]) == 0
    capsys.readouterr()
    a, b = (json.loads((tmp_path / k / "metrics.json").read_text()) for k in "ab")
    assert a["summary"]["arrived"] == 2 and a["t_end"] > 2.0
    assert b["summary"]["arrived"] == 0 and b["t_end"] <= 2.0
    rec = json.loads((tmp_path / "b" / "world.json").read_text())
    assert rec["duration"] == 2.0
    assert [ag["planner"]["horizon"] for ag in rec["agents"]] == [3.0, 3.0]
    for bad, words in ((["--set", "dt"], ["--set", "'dt'"]),
                       (["--set", "planner.nosuch=1"], ["planner", "nosuch"]),
                       (["--set", "agents=[]"], ["--set: agents"]),
                       (["--set", "dt=Infinity"], ["--set: dt", "finite"])):
        assert main([*args, "-o", str(tmp_path / "c"), *bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and all(x in err[0] for x in words), err
        assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("argv, env, want", [
    (None, {}, ["1", "50000"]),  # the program: one BLAS thread, a large young generation
    (None, {"OPENBLAS_NUM_THREADS": "2"}, ["2", "50000"]),  # the user's own count kept
    (["planners"], {}, ["unset", "700"]),  # a caller of main(argv) keeps its own settings
])
def test_the_program_starts_with_one_blas_thread_and_few_collections(argv, env, want):
    """``apfcc2d`` as a program sets OPENBLAS_NUM_THREADS (unless set) before numpy loads
    and raises the collector's young threshold (``cli._program_start``); ``main(argv)``
    called from Python changes neither (a fresh process each)."""
    import os

    probe = ("import gc, os, sys\nsys.argv = ['apfcc2d', 'planners']\n"
             "from apfcc2d.apps.cli import main\n"
             f"main({argv!r})\nimport numpy\n"
             "print('ANSWER', os.environ.get('OPENBLAS_NUM_THREADS', 'unset'), "
             "gc.get_threshold()[0])\n")
    base = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env={**base, **env}, check=True).stdout
    (line,) = [ln for ln in out.splitlines() if ln.startswith("ANSWER ")]
    assert line.split()[1:] == want
