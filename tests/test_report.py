"""apfcc2d report: one self-contained page, and its video plays in a real browser."""

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from apfcc2d.apps.cli import main
from tests.conftest import WORLDS


def test_report_refuses_a_foreign_metrics_file(tmp_path):
    from apfcc2d.apps.cli import main

    (tmp_path / "metrics.json").write_text("{}")
    assert main(["report", str(tmp_path)]) == 2


SMALL = [str(WORLDS / "paper_smoothness.json"), str(WORLDS / "head_on.json")]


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


def test_report_video_plays_in_a_real_browser(tmp_path):
    assert CHROMIUM, "headless Chromium is missing: bash tools/test-deps.sh installs it"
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
