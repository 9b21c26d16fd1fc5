"""apfcc2d render: a video drawn afterwards from a run folder, with the live frame code."""

import json

import cv2
import numpy as np
import pytest

from apfcc2d.apps.cli import main
from apfcc2d.render.video import expected_frames

# Under contact the parked agent's planner command reaches ~1e9, whose force arrow's pixel
# overflows int32 in FrameDrawer.px (the live video draws the same): a warning, not a failure.
pytestmark = pytest.mark.filterwarnings("ignore:invalid value encountered in cast")

# contacts (a fast obstacle onto a slow parked agent), cones, forces, trails, a static body
DOC = {"name": "rr", "dt": 0.05, "duration": 8, "bounds": {"min": [-8, -8], "max": [8, 8]},
       "agents": [{"id": "a", "start": [-6, 0], "goal": [6, 0]},
                  {"id": "b", "start": [6, 1], "goal": [-6, 1]},
                  {"id": "c", "start": [0, 4], "goal": [0, 4.1], "max_speed": 0.2}],
       "obstacles": [{"id": "o", "position": [0, -6], "radius": 0.8, "velocity": [0, 3],
                      "bounce": True},
                     {"id": "s", "position": [3, -3], "radius": 1.0}],
       "render": {"width": 480, "height": 360, "fps": 20, "show_cones": True,
                  "show_forces": True, "trail_seconds": 3}}


def frames(path):
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(f)
    cap.release()
    return out


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("render")
    (d / "w.json").write_text(json.dumps(DOC))
    assert main(["run", str(d / "w.json"), "-o", str(d / "run"), "--quiet"]) == 0
    m = json.loads((d / "run" / "metrics.json").read_text())
    assert m["summary"]["contacts"] > 0  # the status line's counter changes during the run
    return d / "run", m


def test_rerender_with_the_worlds_options_is_the_live_video(live_run, tmp_path):
    run_dir, m = live_run
    out = tmp_path / "again.mp4"
    assert main(["render", str(run_dir), "-o", str(out), "--quiet"]) == 0
    live, again = frames(run_dir / "video.mp4"), frames(out)
    assert len(live) == len(again) == m["video"]["frames"] == expected_frames(m["t_end"], 20, 1)
    for k, (a, b) in enumerate(zip(live, again, strict=True)):
        assert np.array_equal(a, b), f"frame {k} differs"


def test_render_at_other_options(live_run, tmp_path):
    run_dir, m = live_run
    cones, bare = tmp_path / "cones.mp4", tmp_path / "bare.mp4"
    common = ["--width", "321", "--height", "240", "--fps", "10", "--speed", "2", "--quiet"]
    assert main(["render", str(run_dir), "-o", str(cones), "--show-cones", *common]) == 0
    assert main(["render", str(run_dir), "-o", str(bare), "--no-cones", "--no-forces",
                 "--no-trails", *common]) == 0
    a, b = frames(cones), frames(bare)
    assert len(a) == len(b) == expected_frames(m["t_end"], 10, 2)
    assert a[0].shape == (240, 322, 3)  # even width for yuv420p
    assert any(not np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert (run_dir / "world.json").is_file() and not (run_dir / "render.mp4").exists()
    assert main(["render", str(run_dir), "--quiet"]) == 0  # default: RUN_DIR/render.mp4
    assert len(frames(run_dir / "render.mp4")) == len(frames(run_dir / "video.mp4"))
    (run_dir / "render.mp4").unlink()


def test_render_a_no_video_csv_run(tmp_path):
    (tmp_path / "w.json").write_text(json.dumps(DOC))
    run_dir = tmp_path / "run"
    assert main(["run", str(tmp_path / "w.json"), "-o", str(run_dir), "--no-video",
                 "--trajectory", "csv", "--quiet"]) == 0
    assert not (run_dir / "video.mp4").exists()
    assert main(["render", str(run_dir), "--fps", "5", "--quiet"]) == 0
    m = json.loads((run_dir / "metrics.json").read_text())
    assert len(frames(run_dir / "render.mp4")) == expected_frames(m["t_end"], 5, 1)


def test_render_refuses_what_it_cannot_draw(tmp_path, capsys):
    (tmp_path / "w.json").write_text(json.dumps(DOC))
    run_dir = tmp_path / "run"
    assert main(["run", str(tmp_path / "w.json"), "-o", str(run_dir), "--no-video",
                 "--trajectory", "none", "--quiet"]) == 0
    assert main(["render", str(run_dir)]) == 2
    assert "--trajectory none" in capsys.readouterr().err
    assert main(["render", str(tmp_path / "w.json")]) == 2
    assert main(["render", str(run_dir), "--width", "3"]) == 2
    assert "render.width" in capsys.readouterr().err
    assert not (run_dir / "render.mp4").exists()


SENSING_DOC = {**DOC, "name": "rs", "duration": 4,
               "sensing": {"fov": 200, "position_noise": 0.05, "velocity": "estimated",
                           "latency": 0.1, "occlusion": True},
               "lidar": {"beams": 24, "range": 6.0, "noise": 0.02},
               "agents": [dict(a, kinematics={"type": "unicycle"}) if a["id"] == "a" else a
                          for a in DOC["agents"]],
               "render": {**DOC["render"], "show_sensing": True}}


def test_rerender_draws_the_recorded_sensing_as_the_live_video(tmp_path):
    """Fields of view, perceived bodies and lidar rays come back from perceived.parquet
    and lidar.parquet: the re-render equals the live frames."""
    (tmp_path / "w.json").write_text(json.dumps(SENSING_DOC))
    assert main(["run", str(tmp_path / "w.json"), "-o", str(tmp_path / "run"), "--quiet"]) == 0
    run_dir = tmp_path / "run"
    assert (run_dir / "perceived.parquet").is_file() and (run_dir / "lidar.parquet").is_file()
    out = tmp_path / "again.mp4"
    assert main(["render", str(run_dir), "-o", str(out), "--quiet"]) == 0
    live, again = frames(run_dir / "video.mp4"), frames(out)
    assert len(live) == len(again) > 0
    for k, (a, b) in enumerate(zip(live, again, strict=True)):
        assert np.array_equal(a, b), f"frame {k} differs"
    plain = tmp_path / "plain.mp4"
    assert main(["render", str(run_dir), "-o", str(plain), "--quiet", "--no-sensing"]) == 0
    assert not all(np.array_equal(a, b) for a, b in zip(live, frames(plain), strict=True))


def test_every_frame_has_a_legend_of_the_worlds_kinds_and_a_scale_bar():
    from apfcc2d.render.frame import FrameDrawer, _nice_length
    from apfcc2d.world import build, load
    from tests.conftest import WORLDS

    assert [_nice_length(x) for x in (0.7, 1.0, 3.9, 7.0, 18.0)] == [0.5, 1.0, 2.0, 5.0, 10.0]
    walkers = FrameDrawer(load(WORLDS / "pedestrians_corridor.json"), 1280, 720)
    assert walkers.legend == ["robot", "goal", "obstacle", "pedestrian"]
    d = FrameDrawer(build(DOC), 480, 360)
    assert d.legend == ["robot", "goal", "obstacle", "moving obstacle"]
    band = d.base[:52, 240:]  # too narrow for one line: the legend's own line, drawn
    assert (band != band[0, 0]).any()
