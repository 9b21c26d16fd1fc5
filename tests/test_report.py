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


def test_a_sweep_report_reads_clean_sorted_rounded_and_fits_1280_px(tmp_path):
    """No debug text, numbers to 4 digits, runs sorted, plots, and no wider than a 1280 px
    window in Chromium (the page's scroll width, read from a copy with one line added)."""
    assert CHROMIUM, "headless Chromium is missing: bash tools/test-deps.sh installs it"
    out = tmp_path / "s"
    assert main(["sweep", *SMALL, "--planners", "apf,apfcc", "--seeds", "0-1", "--set",
                 "planner.mu=0.5,1", "-j", "2", "-o", str(out), "--quiet"]) == 0
    assert main(["report", str(out)]) == 0
    page = (out / "report.html").read_text()
    text = re.sub(r"<(script|style)>.*?</\1>|<[^>]+>", " ", page, flags=re.S)
    assert "readyState" not in text and "expected" not in text
    cells = re.findall(r"<td>(-?[0-9.]+)(?:e[-+]\d+)?</td>", page)
    assert cells and all(len(c.replace("-", "").replace(".", "").lstrip("0")) <= 4
                         for c in cells), [c for c in cells if len(c) > 7]
    assert page.count("data:image/png;base64,") >= 1
    runs = page.split('<table class="results">')[1].split("</table>")[0]
    keys = [tuple(re.findall(r"<td>(.*?)</td>", r)[:3]) for r in runs.split("<tr>")[2:]]
    assert keys == sorted(keys, key=lambda k: (k[0], k[1], int(k[2]))) and len(keys) == 12
    probe = tmp_path / "probe.html"
    probe.write_text(page.replace("</body>", "<script>document.body.dataset.width = "
                                  "document.documentElement.scrollWidth;</script></body>"))
    with tempfile.TemporaryDirectory() as profile:
        r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                            "--no-first-run", f"--user-data-dir={profile}",
                            "--window-size=1280,900", "--dump-dom", probe.as_uri()],
                           capture_output=True, text=True, timeout=120)
    width = int(re.search(r'data-width="(\d+)"', r.stdout).group(1))
    assert width <= 1280, width
