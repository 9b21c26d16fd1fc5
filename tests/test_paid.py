"""What a user pays, as behaviour (the times themselves are tools/bench_paid.py's): what
start-up imports, numba only once it pays, the compile notice, an unwritable numba cache,
and the cones recorded every k-th step."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from apfcc2d import fastpath
from tests.conftest import ROOT, WORLDS

HEAVY = ("matplotlib", "pyarrow", "shapely", "scipy", "numba", "cv2")
#: what --help and a usage error must not load either: they only parse
PARSING = (*HEAVY, "numpy", "pymunk", "jsonschema", "apfcc2d.apps.commands")
PROBE = f"""
import json, sys
from apfcc2d.apps.cli import main
try:
    main(sys.argv[1:])
finally:
    print("LOADED", json.dumps(sorted({{m.split(".")[0] for m in sys.modules}} & {set(HEAVY)!r})))
"""


def loaded(args: list[str], env: dict | None = None) -> tuple[list[str], str]:
    """The heavy packages a CLI command imported, in a fresh process, and its stderr."""
    r = subprocess.run([sys.executable, "-c", PROBE, *args], cwd=ROOT, capture_output=True,
                       text=True, env=env, check=False)
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("LOADED ")]
    return json.loads(line[len("LOADED "):]), r.stderr


def _numba_probe(code: str) -> list[str]:
    """What ``code`` prints, run in a fresh process with ``APFCC2D_NUMBA=1`` (the suite
    has imported and loaded modules a probe must see unloaded)."""
    env = {**__import__("os").environ, "APFCC2D_NUMBA": "1"}
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, env=env, check=True).stdout.split()


def test_help_and_a_plain_run_import_only_what_they_use(tmp_path):
    """--help imports none of the heavy packages; a run of a world without walls, shapes,
    trajectory or video none either (numba stays out until it pays); the default
    recording brings pyarrow and matplotlib, which it uses (OpenCV only with video)."""
    assert loaded(["--help"])[0] == []
    run = ["run", str(WORLDS / "head_on.json"), "--no-video", "-o", str(tmp_path / "a"),
           "--quiet"]
    assert loaded([*run, "--trajectory", "none"])[0] == []
    assert loaded([*run, "--force"])[0] == ["matplotlib", "pyarrow"]


def test_a_second_run_of_builtins_reads_no_installed_package(tmp_path):
    """A world that names only built-in planners and behaviours is checked without the
    plugins' scan of every installed package (``importlib.metadata``) and, once found
    valid, without jsonschema: a second run imports neither."""
    probe = ("import json, sys\nfrom apfcc2d.apps.cli import main\nmain(sys.argv[1:])\n"
             "print('LOADED', json.dumps(sorted(m for m in sys.modules if m in "
             "('importlib.metadata', 'jsonschema'))))")
    env = {**__import__("os").environ, "APFCC2D_CACHE_DIR": str(tmp_path / "cache")}
    run = ["run", str(WORLDS / "crossing.json"), "--no-video", "--trajectory", "none",
           "--quiet", "--force", "-o", str(tmp_path / "a")]
    seen = []
    for _ in range(2):
        r = subprocess.run([sys.executable, "-c", probe, *run], cwd=ROOT, capture_output=True,
                           text=True, env=env, check=False)
        assert r.returncode == 0, r.stderr
        (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("LOADED ")]
        seen.append(json.loads(line[len("LOADED "):]))
    assert "jsonschema" in seen[0] and seen[1] == []


def test_help_and_a_usage_error_load_only_the_parser():
    """``apfcc2d --help``, a command's --help and a mistyped option parse and stop: the
    commands' module (numpy, pymunk, OpenCV, the schema) is never loaded for them."""
    probe = ("import json, sys\nfrom apfcc2d.apps.cli import main\ntry:\n    main(sys.argv[1:])"
             "\nfinally:\n    print('LOADED', json.dumps(sorted(m for m in sys.modules if m in "
             f"{set(PARSING)!r})))")
    for args in (["--help"], ["run", "--help"], ["sweep", "--help"], ["run", "--no-such"]):
        r = subprocess.run([sys.executable, "-c", probe, *args], cwd=ROOT, capture_output=True,
                           text=True, check=False)
        (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("LOADED ")]
        assert json.loads(line[len("LOADED "):]) == [], args
        assert r.returncode == (2 if "--no-such" in args else 0), (args, r.stderr)


def test_numba_pays_only_above_its_floor_and_after_numpys_spend(monkeypatch):
    monkeypatch.setitem(fastpath._spent, "s", 0.0)
    monkeypatch.setattr(fastpath, "_clock", {"step": 0, "first": None, "left": None})
    monkeypatch.setattr(fastpath, "_sites", {})
    monkeypatch.setattr(fastpath, "_paid", set())
    monkeypatch.delenv("APFCC2D_NUMBA", raising=False)
    assert not fastpath.pays(10_000, 64)  # numpy has spent nothing yet
    fastpath.charge(fastpath.LOAD_S)
    assert fastpath.pays(64, 64) and not fastpath.pays(63, 64)
    monkeypatch.setenv("APFCC2D_NUMBA", "0")
    assert not fastpath.pays(10_000, 64) and not fastpath.numba_allowed()
    monkeypatch.setenv("APFCC2D_NUMBA", "1")
    monkeypatch.setitem(fastpath._spent, "s", 0.0)
    assert fastpath.pays(1, 64)  # wherever installed, whatever the work


def test_numpys_time_is_charged_in_cpu_time_so_a_busy_machine_does_not_load_numba(
        monkeypatch):
    """A call that waits (as one descheduled on a busy machine does) charges numpy nothing
    for the wait; one that computes charges its work."""
    import time

    monkeypatch.setitem(fastpath._spent, "s", 0.0)
    monkeypatch.setattr(fastpath, "_clock", {"step": 0, "first": None, "left": None})
    monkeypatch.setattr(fastpath, "_sites", {})
    fastpath.timed(time.sleep, 0.3)
    assert fastpath._spent["s"] < 0.05
    x = np.random.default_rng(0).random(200_000)
    t0 = time.thread_time()
    for _ in range(40):
        np.sort(x)
    work = time.thread_time() - t0
    fastpath.timed(lambda: [np.sort(x) for _ in range(40)])
    assert fastpath._spent["s"] > 0.3 * work


def _fresh(monkeypatch) -> None:
    monkeypatch.delenv("APFCC2D_NUMBA", raising=False)
    monkeypatch.setitem(fastpath._spent, "s", 0.0)
    monkeypatch.setattr(fastpath, "_clock", {"step": 0, "first": None, "left": None})
    monkeypatch.setattr(fastpath, "_sites", {})
    monkeypatch.setattr(fastpath, "_paid", set())
    monkeypatch.setattr(fastpath, "_chosen", {})


def test_numba_waits_for_a_run_whose_steps_left_cannot_pay_its_load_back(monkeypatch):
    _fresh(monkeypatch)
    for _ in range(100):  # 100 steps of numpy above the floor, twice LOAD_S in all
        fastpath.horizon(25)
        fastpath.charge(fastpath.LOAD_S / 50)
        fastpath.charge(fastpath.LOAD_S / 1000, "grid")  # another site, little work
    assert not fastpath.pays(10_000, 64)  # 25 more such steps cannot save the load
    fastpath.horizon(80)  # under EARLY x LOAD_S of saving from both sites' recent steps
    assert not fastpath.pays(10_000, 64, "grid")  # nor the little work's, numba not in
    assert fastpath.pays(10_000, 64)  # 80 more can
    fastpath.horizon(10)  # numba is in: the little work's own kernel alone is left to load
    assert fastpath.pays(10_000, 64, "grid") == (
        fastpath.SAVED * fastpath.LOAD_S / 1000 * 10 >= fastpath.KERNEL_S)
    fastpath.horizon(1)
    assert fastpath.pays(10_000, 64)  # once loaded, a site keeps numba to the end
    assert not fastpath.pays(63, 64)  # above its floor
    fastpath.new_run()
    assert fastpath.pays(10_000, 64)  # no run says how long it has left: spend alone


def test_a_site_whose_recent_steps_predict_a_large_saving_loads_numba_early(monkeypatch):
    """A crowd closing in: its recent steps, over the steps left, predict EARLY times the
    saving that pays numba's load, so numba loads before numpy has spent LOAD_S; light
    work, too few steps seen or no steps-left estimate keep the spend rule."""
    _fresh(monkeypatch)
    per_step = fastpath.LOAD_S / 100  # 10 such steps spend far less than LOAD_S
    for k in range(12):
        fastpath.horizon(1000)
        if k == 2:
            assert not fastpath.pays(10_000, 64)  # too few steps seen to predict
        fastpath.charge(per_step)
        fastpath.charge(per_step / 20, "light")
    assert fastpath._spent["s"] < fastpath.LOAD_S
    assert fastpath.pays(10_000, 64)  # about 0.75 x 1000 x per_step: well over 3 x LOAD_S
    assert fastpath.chosen() == {"": (12, pytest.approx(12 * per_step))}
    monkeypatch.setattr(fastpath, "_paid", set())
    monkeypatch.setattr(fastpath, "_sites", {"light": fastpath._sites["light"]})
    assert not fastpath.pays(10_000, 64, "light")  # alone, a twentieth of that cannot
    fastpath.new_run()
    assert not fastpath.pays(10_000, 64)  # steps left unknown: the spend rule alone


@pytest.mark.parametrize("sites", [("",), ("", "grid")])
def test_the_sites_recent_steps_together_load_numba_early(monkeypatch, sites):
    """One load serves every call site: a site too light to load numba early on its own
    does with a second as light beside it; after the first site chose numba the second
    pays only its own kernel's load (KERNEL_S) and takes it at once."""
    _fresh(monkeypatch)
    need = fastpath.EARLY * fastpath.LOAD_S / (fastpath.SAVED * 1000)  # s a step, summed
    for _ in range(20):  # the moving averages settle
        fastpath.horizon(1000)
        for site in sites:
            fastpath.charge(0.6 * need, site)
    assert fastpath._spent["s"] < fastpath.LOAD_S
    assert fastpath.pays(10_000, 64) == (len(sites) == 2)  # 0.6 of the saving, or 1.2
    assert fastpath.pays(10_000, 64, "grid") == (len(sites) == 2)
    assert set(fastpath.chosen()) == ({"", "grid"} if len(sites) == 2 else set())


def test_the_steps_left_are_the_duration_or_the_slowest_way_to_a_goal():
    from apfcc2d.sim.simulation import Simulation
    from apfcc2d.world import build

    doc = {"name": "t", "dt": 0.1, "duration": 100, "control": "velocity",
           "agents": [{"id": "a", "start": [0, 0], "goal": [10, 0], "max_speed": 2.0},
                      {"id": "b", "start": [0, 5], "goal": [3, 5], "max_speed": 1.0}]}
    sim = Simulation(build(doc))
    assert sim._steps_left(np.array([10.0, 3.0])) == 51  # a: 10 m at 2 m/s, 5 s
    sim.arrived[:] = True
    assert sim._steps_left(np.array([0.0, 0.0])) == 0
    sim = Simulation(build({**doc, "stop_when_arrived": False}))
    assert sim._steps_left(np.array([10.0, 3.0])) == sim.world.steps


def test_the_first_compile_of_a_kernel_says_so_once(capsys, monkeypatch):
    numba = pytest.importorskip("numba")
    monkeypatch.setattr(fastpath, "_said", set())
    fastpath.compile_notice()
    made = {}
    for k in (1, 2):  # two functions of an apfcc2d module, compiled on first call
        exec(f"def f{k}(x):\n    return x + {k}\n", {"__name__": "apfcc2d.probe"}, made)
        assert numba.njit(made[f"f{k}"])(1) == 1 + k
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("apfcc2d: compiling the numba kernels once")


def test_an_unwritable_numba_cache_is_said_once_and_the_run_is_the_same(tmp_path):
    pytest.importorskip("numba")
    blocker = tmp_path / "file"
    blocker.write_text("")  # a folder under a file cannot be made, even by root
    base = {k: v for k, v in __import__("os").environ.items()}
    runs = {}
    for label, extra in (("plain", {}), ("unwritable", {"NUMBA_CACHE_DIR": str(blocker / "c")})):
        out = tmp_path / label
        env = {**base, "APFCC2D_NUMBA": "1", **extra}
        got, err = loaded(["run", str(WORLDS / "circle_8.json"), "--no-video", "--trajectory",
                           "none", "-o", str(out), "--quiet"], env)
        assert "numba" in got
        runs[label] = (json.loads((out / "metrics.json").read_text()), err)
    notes = [ln for ln in runs["unwritable"][1].splitlines() if "not writable" in ln]
    assert len(notes) == 1 and "NUMBA_CACHE_DIR" in notes[0]
    assert "not writable" not in runs["plain"][1]
    strip = [{k: v for k, v in m.items() if k != "wall"} for m, _ in runs.values()]
    assert strip[0] == strip[1]


def test_numba_loads_without_scipy_linalg_and_its_linear_algebra_still_works():
    """A kernel loaded through ``fastpath`` leaves ``scipy.linalg`` unimported (numba only
    checks that scipy's BLAS and LAPACK extensions import; ``_blas_alone`` loads them by
    their files), and a numba function calling BLAS (np.dot) and LAPACK (inv) still runs
    (a fresh process: the suite imports scipy.linalg elsewhere)."""
    pytest.importorskip("numba")
    probe = ("import sys, numpy as np\nfrom apfcc2d import fastpath\n"
             "assert fastpath.kernel('apfcc2d.sim.neighbour_grid', '_pairs') is not None\n"
             "import numba\nf = numba.njit(lambda a: np.dot(a, np.linalg.inv(a)))\n"
             "ok = bool(np.allclose(f(np.array([[2.0, 1.0], [1.0, 3.0]])), np.eye(2)))\n"
             "print('scipy.linalg' in sys.modules, ok)\n")
    assert _numba_probe(probe) == ["False", "True"]


def test_cones_every_refuses_a_negative_count(capsys):
    from apfcc2d.apps.cli import main

    with pytest.raises(SystemExit) as e:
        main(["run", str(WORLDS / "head_on.json"), "--cones-every", "-1"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cones-every" in err[0] and "whole number >= 0" in err[0]


def test_the_paid_section_of_the_benchmarks_page_is_its_recorded_output():
    """docs/benchmarks.md's section from tools/bench_paid.py --write is the rendering of the
    raw results beside it, which name their commit (or neither exists yet)."""
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_paid

    page = (ROOT / "docs" / "benchmarks.md").read_text()
    if not bench_paid.RAW.exists():
        assert bench_paid.START not in page
        return
    raw = json.loads(bench_paid.RAW.read_text())
    section = page[page.index(bench_paid.START): page.index(bench_paid.END) +
                   len(bench_paid.END)]
    assert section == bench_paid.markdown(raw)
    assert f"at commit {raw['commit']}" in section


def test_the_palette_is_opencvs_hsv_conversion_within_a_unit():
    """The agents' colours, computed in numpy so that plots need no OpenCV, are OpenCV's
    HSV to BGR conversion of the same hues within 1 of 255, and successive ids differ."""
    import cv2

    from apfcc2d.render.frame import palette

    n = 500
    hue = (np.arange(n) * 0.618033988749895 % 1.0 * 180).astype(np.uint8)
    hsv = np.stack([hue, np.full(n, 200, np.uint8), np.full(n, 210, np.uint8)], axis=1)
    ref = cv2.cvtColor(hsv[None], cv2.COLOR_HSV2BGR)[0].astype(int)
    assert np.abs(palette(n) - ref).max() <= 1
    assert (np.abs(np.diff(palette(n), axis=0)).sum(axis=1) > 30).all()


def test_cached_kernels_load_without_numbas_registries_and_compiling_still_works():
    """A kernel loaded from numba's cache through ``fastpath`` leaves numba's typing and
    lowering registries unloaded (``_quick_loads``: the load does not refresh the target
    context), gives the numpy path's answer, and a function numba must compile afterwards
    still compiles (the compiler refreshes the contexts itself); a fresh process."""
    pytest.importorskip("numba")
    probe = ("import sys, numpy as np\nfrom apfcc2d import fastpath\n"
             "f = fastpath.kernel('apfcc2d.sim.neighbour_grid', '_pairs')\n"
             "from apfcc2d.sim.neighbour_grid import grid_pairs\nfrom apfcc2d.sim import "
             "neighbours\nq = np.random.default_rng(1).uniform(0, 20, (60, 2))\n"
             "a = grid_pairs(q[:40], q, 3.0)\nprint('numba.np.polynomial.polynomial_functions' in sys.modules)\n"
             "b = neighbours.dense_pairs(q[:40], q, 3.0)\n"
             "same = all(np.array_equal(x, y) for x, y in zip(a, b))\n"
             "import numba\ng = numba.njit(lambda v: np.sort(v)[::-1].cumsum())\n"
             "print(same, g(np.array([1.0, 3.0, 2.0])).tolist() == [3.0, 5.0, 6.0])\n")
    assert _numba_probe(probe) == ["False", "True", "True"]
