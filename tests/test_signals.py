"""A signal ends a run cleanly: exit 130/143, valid files, metrics say so."""

import json
import signal
import time

import pyarrow.parquet as pq
import pytest

from apfcc2d.render.video import expected_frames
from tests.conftest import WORLDS, cli_process, count_frames, probe


@pytest.mark.parametrize("sig,code,fmt", [(signal.SIGINT, 130, "parquet"),
                                          (signal.SIGTERM, 143, "parquet"),
                                          (signal.SIGINT, 130, "csv")])
def test_a_signal_stops_the_run_cleanly(tmp_path, sig, code, fmt):
    out = tmp_path / "out"
    p = cli_process("run", str(WORLDS / "circle_32.json"), "-o", str(out), "--trajectory", fmt,
                    cwd=tmp_path)
    deadline = time.time() + 60
    while not (out / ".video.part.mp4").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)  # let some frames reach the encoder
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert f"interrupted by signal {int(sig)}" in err and "Traceback" not in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True and m["signal"] == int(sig)
    assert 0 < m["t_end"] < 90
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [".apfcc2d-run"]
    frames = expected_frames(m["t_end"], 30, 1.0)
    assert m["video"]["frames"] == frames
    assert "h264" in probe(out / "video.mp4")
    assert count_frames(out / "video.mp4") == frames
    steps = pq.read_table(out / "steps.parquet")  # a valid file: its footer was written
    assert steps.num_rows == m["steps"] + 1 and steps.column("t")[-1].as_py() == m["t_end"]
    if fmt == "csv":
        rows = (out / "trajectory.csv").read_text().splitlines()
        assert len(rows) == 1 + 32 * (m["steps"] + 1)
        assert rows[-1].startswith(f"{m['t_end']:.6g},")
    else:
        table = pq.read_table(out / "trajectory.parquet")
        assert table.num_rows == 32 * (m["steps"] + 1)
        assert table.column("t")[-1].as_py() == m["t_end"]
        assert pq.ParquetFile(out / "trajectory.parquet").metadata.num_row_groups >= 1
