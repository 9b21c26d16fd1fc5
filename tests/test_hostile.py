"""Hostile input and faults (issue 21): one line naming the field, file or argument, exit 2,
no traceback, nothing that existed before lost or changed, no hang past a signal."""

import base64
import errno
import fcntl
import json
import math
import os
import signal
import struct
import time
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from apfcc2d.apps.cli import main
from apfcc2d.envs.nav import NavEnv
from apfcc2d.envs.parallel import NavParallelEnv
from apfcc2d.runfiles.outputs import atomic_write_text, choose_out_dir, release_locks
from tests.conftest import cli_process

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


# -- 3. geometry that would hang or crash the physics ----------------------------------------

def validate(capsys, tmp_path: Path, doc: dict, *words: str) -> None:
    """``validate`` refuses ``doc`` in one line holding ``words``, in well under a second of
    this process's CPU time (which a busy machine does not move, as it moves wall time)."""
    p = tmp_path / "w.json"
    p.write_text(json.dumps(doc))
    t0 = time.process_time()
    refused(capsys, main(["validate", str(p)]), str(p), *words)
    assert time.process_time() - t0 < 5


def square(half: float) -> list:
    return [[-half, -half], [half, -half], [half, half], [-half, half]]


def test_huge_and_many_vertex_shapes_are_refused_before_the_physics(tmp_path, capsys):
    big = {**TINY, "bounds": None,
           "obstacles": [{"id": "p", "shape": "polygon", "position": [0, 50],
                          "vertices": square(2e5)}]}
    validate(capsys, tmp_path, big, "obstacles[0]", "too large")
    moving = {**TINY, "bounds": None,
              "obstacles": [{"id": "p", "shape": "polyline", "position": [0, 50],
                             "points": [[-3e3, 0], [3e3, 0]], "velocity": [0.1, 0]}]}
    validate(capsys, tmp_path, moving, "obstacles[0]", "a step")
    ring = [[10 * math.cos(a), 10 * math.sin(a)] for a in
            np.linspace(0, 2 * math.pi, 6000, endpoint=False)]
    many = {**TINY, "obstacles": [{"id": "p", "shape": "polygon", "position": [0, 30],
                                   "vertices": ring}], "bounds": None}
    validate(capsys, tmp_path, many, "obstacles[0].vertices", "at most")


def png_header(width: int, height: int) -> bytes:
    """A PNG's signature and IHDR chunk claiming ``width`` x ``height``, no pixels."""
    body = b"IHDR" + struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + body
            + struct.pack(">I", zlib.crc32(body)))


def test_maps_are_sized_from_the_header_and_specks_are_counted(tmp_path, capsys):
    (tmp_path / "huge.png").write_bytes(png_header(100_000, 100_000) + b"\0" * 64)
    doc = {**TINY, "bounds": None, "map": {"image": "huge.png", "resolution": 0.1}}
    validate(capsys, tmp_path, doc, "map.image", "100000 x 100000")
    img = np.full((200, 200), 255, np.uint8)
    img[2::4, 2::4] = 0  # 2500 isolated specks
    cv2.imwrite(str(tmp_path / "specks.png"), img)
    doc["map"]["image"] = "specks.png"
    doc["map"]["origin"] = [100, 100]
    validate(capsys, tmp_path, doc, "map.image", "specks")


CROWD = {**TINY, "bounds": {"min": [-300, -300], "max": [300, 300]},
         "generate": {"type": "crowd", "n": 2000, "radius": [0.1, 0.1], "clear": 0.5}}


def wait_for_sigterm_handler(p, limit: float = 60.0) -> None:
    """Until the process catches SIGTERM (its handler installed: /proc's SigCgt mask)."""
    deadline = time.time() + limit
    while time.time() < deadline and p.poll() is None:
        status = Path(f"/proc/{p.pid}/status").read_text()
        caught = int(next(x for x in status.splitlines() if x.startswith("SigCgt:")).split()[1],
                     16)
        if caught >> (signal.SIGTERM - 1) & 1:
            return
        time.sleep(0.02)


@pytest.mark.parametrize("command", ["validate", "run"])
def test_sigterm_while_the_world_is_built_ends_at_once(tmp_path, command):
    world = tmp_path / "crowd.json"
    world.write_text(json.dumps(CROWD))
    out = tmp_path / "out"
    args = [command, str(world)] + (["-o", str(out), "--no-video"] if command == "run" else [])
    p = cli_process(*args, cwd=tmp_path)
    wait_for_sigterm_handler(p)  # imported (slow on a busy machine): now it builds
    time.sleep(0.5)  # placing the crowd takes several seconds
    assert p.poll() is None
    t0 = time.perf_counter()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=10)
    assert time.perf_counter() - t0 < 2, err
    assert p.returncode == 143, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists() or [q.name for q in out.iterdir()] in ([], [".apfcc2d-run"])


# -- 4. sizes checked before allocating -------------------------------------------------------

def test_counts_are_refused_before_anything_is_made(tmp_path, capsys):
    validate(capsys, tmp_path, {**TINY, "sensing": {"latency": 1e6}}, "sensing.latency", "MB")
    rooms = {**TINY, "generate": {"type": "rooms", "rows": 100000, "cols": 100000,
                                  "size": [5, 5]}}
    validate(capsys, tmp_path, rooms, "generate[0]", "rows x cols")
    blocks = {**TINY, "generate": [{"type": "wall", "from": [0, 0], "to": [6e4, 0],
                                    "radius": 0.5, "spacing": 1.0}] * 3}
    validate(capsys, tmp_path, blocks, "generate[1]", "bodies in all")
    agents = [{"id": f"a{k}", "start": [k, 0], "goal": [k, 1]} for k in range(100_001)]
    validate(capsys, tmp_path, {**TINY, "agents": agents}, "agents", "100000 bodies")


def test_a_sweep_of_ten_million_seeds_is_refused_from_the_count(tmp_path, capsys):
    t0 = time.process_time()  # CPU time: a busy machine does not move it
    refused(capsys, main(["sweep", tiny(tmp_path), "--seeds", "0-10000000", "-o",
                          str(tmp_path / "s")]), "--seeds", "more than")
    assert time.process_time() - t0 < 2 and not (tmp_path / "s").exists()


# -- 7. silent misbehaviour ------------------------------------------------------------------

def test_a_key_given_twice_is_refused_naming_it(tmp_path, capsys):
    p = tmp_path / "w.json"
    text = json.dumps(TINY)
    p.write_text(text[:-1] + ', "agents": [{"id": "b", "start": [0, 1], "goal": [1, 1]}]}')
    refused(capsys, main(["validate", str(p)]), "agents", "twice")
    p.write_text(text.replace('"id": "a"', '"id": "a", "id": "b"'))
    refused(capsys, main(["validate", str(p)]), "id", "twice")


@pytest.mark.parametrize("bad", ["a,b", 'a"b', "a\x1b[31mred", "a\ud800", "a\nb", "a\\b"])
def test_ids_that_would_break_csv_or_the_terminal_are_refused(tmp_path, capsys, bad):
    agents = [{"id": bad, "start": [-1, 0], "goal": [1, 0]}]
    p = tmp_path / "w.json"
    p.write_text(json.dumps({**TINY, "agents": agents}))  # ensure_ascii: \ud800 survives
    err = refused(capsys, main(["validate", str(p)]), "agents[0].id")
    assert "may not hold" in err or "surrogate" in err
    assert "\x1b" not in err


def test_no_escape_from_a_file_reaches_the_terminal(tmp_path, capsys):
    p = tmp_path / "w.json"
    p.write_text(json.dumps({**TINY, "\x1b[2Jzap": 1}))
    err = refused(capsys, main(["validate", str(p)]), "unknown key")
    assert "\x1b" not in err and "\\x1b[2Jzap" in err


# -- 5. report trusts nothing ------------------------------------------------------------------

def test_report_embeds_no_link_escapes_every_string_and_checks_numbers(tmp_path, capsys):
    out = tmp_path / "out"
    assert run_quiet(tiny(tmp_path), "-o", str(out)) == 0
    secret = tmp_path / "secret.txt"
    secret.write_bytes(b"TOP-SECRET-PASSWORD")
    (out / "zz.png").symlink_to(secret)
    m = json.loads((out / "metrics.json").read_text())
    m.update(world="<script>alert(1)</script>", control="<img src=x onerror=alert(2)>",
             ended_by="</p><script>x</script>", video={"frames": 10, "fps": 0})
    m["summary"]["agents"][0]["id"] = "<b onmouseover=alert(3)>"
    (out / "metrics.json").write_text(json.dumps(m))
    (out / "video.mp4").write_bytes(b"\0" * 16)
    assert main(["report", str(out)]) == 0
    page = (out / "report.html").read_text()
    assert base64.b64encode(secret.read_bytes()).decode()[:16] not in page
    assert "<script>alert" not in page and "<img src=x" not in page and "<b on" not in page
    assert 'data-expected-duration="?"' in page
    (out / "metrics.json").unlink()
    (out / "metrics.json").symlink_to(secret)
    refused(capsys, main(["report", str(out)]), "metrics.json", "not a regular file")


def test_report_on_a_binary_results_csv_is_one_line(tmp_path, capsys):
    (tmp_path / "results.csv").write_bytes(b"\x89PNG\0\xff\xfe" * 100)
    refused(capsys, main(["report", str(tmp_path)]), "results.csv")
    assert not (tmp_path / "report.html").exists()


# -- 8. the Gymnasium env checks its arguments up front ---------------------------------------

def test_the_env_checks_agent_k_and_actions_before_the_physics():
    doc = {**TINY, "agents": [{"id": "a", "start": [-1, 0], "goal": [1, 0]},
                              {"id": "b", "start": [-1, 2], "goal": [1, 2]}]}
    for agent, exc in ((99, ValueError), (-1, ValueError), (True, TypeError),
                       (1.7, TypeError), ("zz", ValueError), (None, TypeError)):
        with pytest.raises(exc, match="agent"):
            NavEnv(doc, agent=agent)
    for k, exc in ((-1, ValueError), (2.5, TypeError), (False, TypeError),
                   (10**12, ValueError)):
        with pytest.raises(exc, match="k"):
            NavEnv(doc, k=k)
    env = NavEnv(doc, agent=1)
    env.reset(seed=0)
    for bad, exc in (([float("nan"), 0], ValueError), ([1, 2, 3], ValueError),
                     ("go", TypeError), ([[1, 2], [3, 4]], ValueError),
                     (["a", "b"], TypeError), ([np.inf, 0], ValueError)):
        with pytest.raises(exc, match="action"):
            env.step(bad)
    obs, r, term, trunc, info = env.step(np.zeros(2))  # still usable
    assert np.isfinite(obs).all() and info["t"] > 0


def test_the_parallel_env_names_the_agent_of_a_bad_action():
    doc = {**TINY, "agents": [{"id": "a", "start": [-1, 0], "goal": [1, 0]},
                              {"id": "b", "start": [-1, 2], "goal": [1, 2]}]}
    env = NavParallelEnv(doc)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for agent 'b'"):
        env.step({"a": np.zeros(2)})
    with pytest.raises(ValueError, match=r"actions\['b'\]"):
        env.step({"a": np.zeros(2), "b": [np.nan, 0.0]})
    obs, *_ = env.step({"a": np.zeros(2), "b": np.zeros(2)})
    assert set(obs) == {"a", "b"}


# -- 6. one line where a traceback was ----------------------------------------------------------

def test_a_name_too_long_and_a_full_disk_are_one_line(tmp_path, capsys, monkeypatch):
    world = tiny(tmp_path)
    refused(capsys, run_quiet(world, "-o", str(tmp_path / ("x" * 300))), "too long")
    out = tmp_path / "full"

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("apfcc2d.runfiles.outputs.os.fsync", full)
    refused(capsys, main(["run", world, "-o", str(out), "--quiet", "--no-video"]),
            str(out), "No space left")
    assert not [p for p in out.rglob("*") if ".part" in p.name]


def test_render_of_broken_run_files_is_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", tiny(tmp_path), "-o", str(out), "--no-video", "--quiet"]) == 0
    refused(capsys, main(["render", str(out), "--speed", "nan"]), "--speed", "finite")
    refused(capsys, main(["render", str(out), "-o", str(tmp_path / "no" / "v.mp4")]),
            "does not exist")
    traj = out / "trajectory.parquet"
    traj.write_bytes(traj.read_bytes()[: traj.stat().st_size // 2])
    refused(capsys, main(["render", str(out)]), str(out))
    world = out / "world.json"
    world.write_text(world.read_text()[:40])
    refused(capsys, main(["render", str(out)]), "world.json")
    assert not [p for p in out.iterdir() if ".part" in p.name or p.suffix == ".mp4"]


def test_sweep_on_a_binary_or_foreign_results_csv_is_one_line(tmp_path, capsys):
    world = tiny(tmp_path)
    for name, data in (("bin", b"\x00\xff\xfe garbage \x00" * 50),
                       ("foreign", b"name,score\nann,3\n")):
        out = tmp_path / name
        out.mkdir()
        (out / "results.csv").write_bytes(data)
        refused(capsys, main(["sweep", world, "-o", str(out), "--quiet", "-j", "1"]),
                "results.csv")
        assert (out / "results.csv").read_bytes() == data
        assert [p.name for p in out.iterdir()] == ["results.csv"]


def test_sigterm_stops_a_sweep_at_once_with_its_finished_rows(tmp_path):
    world = tiny(tmp_path, duration=20.0)
    out = tmp_path / "s"
    p = cli_process("sweep", world, "--seeds", "0-400", "-j", "2", "-o", str(out), "--quiet",
                    cwd=tmp_path)
    deadline = time.time() + 30
    while not (out / "results.csv").exists() and time.time() < deadline:
        time.sleep(0.05)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=20)
    assert time.perf_counter() - t0 < 2 and p.returncode == 143, err
    assert "Traceback" not in err
    rows = (out / "results.csv").read_text().splitlines()
    assert 1 < len(rows) < 402 and not [q for q in out.iterdir() if ".part" in q.name]


@pytest.mark.parametrize("where", ["description", "map"])
def test_a_lone_surrogate_anywhere_is_one_line(tmp_path, capsys, where):
    doc = ({**TINY, "description": "x\ud800"} if where == "description" else
           {**TINY, "map": {"image": "m\udc00.png", "resolution": 0.1}})
    p = tmp_path / "w.json"
    p.write_text(json.dumps(doc))
    refused(capsys, run_quiet(str(p), "-o", str(tmp_path / "out")), where, "surrogate")
    assert not (tmp_path / "out").exists()


def test_a_world_file_that_never_ends_is_read_only_to_the_limit(capsys):
    refused(capsys, main(["validate", "/dev/zero"]), "/dev/zero", "larger than")


def test_force_clears_nested_outputs_but_keeps_what_was_added(tmp_path):
    out = choose_out_dir(tmp_path / "paper", kind="paper")
    (out / "runs" / "a").mkdir(parents=True)
    atomic_write_text(out / "runs" / "a" / "metrics.json", "{}")
    atomic_write_text(out / "report.md", "# r")
    (out / "runs" / "b").mkdir()
    (out / "runs" / "b" / "mine.txt").write_text("mine")
    (out / "runs" / "a" / ".metrics.json.part").write_text("half")
    release_locks()
    assert choose_out_dir(out, force=True, kind="paper") == out
    release_locks()
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == [
        ".apfcc2d-run", "runs", "runs/b", "runs/b/mine.txt"]


def test_a_folder_that_cannot_be_made_is_one_line(tmp_path, capsys, monkeypatch):
    def refuse(self, *a, **k):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)  # a read-only parent (the tests run as root)
    out = tmp_path / "ro" / "out"
    refused(capsys, run_quiet(tiny(tmp_path), "-o", str(out)), str(out), "Permission denied")


def test_render_never_replaces_a_file_apfcc2d_did_not_write(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", tiny(tmp_path), "-o", str(out), "--no-video", "--quiet"]) == 0
    mine = tmp_path / "holiday.mp4"
    mine.write_bytes(b"my video")
    refused(capsys, main(["render", str(out), "-o", str(mine), "--quiet"]), "did not write")
    assert mine.read_bytes() == b"my video"
