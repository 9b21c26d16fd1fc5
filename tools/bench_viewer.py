"""How fast ``apfcc2d view`` opens and draws the Circle-1000 run in Chromium.

Makes the RVO2 Circle ring of ``tools/bench_cli.py`` (1000 agents, dt 0.25, run until all
arrive, ``apfcc2d run --no-video``) unless ``--run-dir`` names one, writes its view.html,
and opens it ``--repeat`` times in Debian's headless Chromium through Playwright, each in
a fresh context: the open time is the page's own ``viewer-ready`` mark (navigation start
to the first frame drawn, data decoded). Then it times drawing: frames across the run with
trails and cones on, with agent 0 selected (its plot and panel drawn too).

The machine's load average is printed and recorded beside the numbers: on a shared
machine the times are what it gave under that load, not an idle machine's.

    python tools/bench_viewer.py [-n 1000] [--run-dir DIR] [--repeat 5] [--write]

``--write`` records the result in docs/bench_viewer.json (naming the commit measured) and
rewrites the viewer section of docs/benchmarks.md from it (tests/test_view.py checks that
the page equals the record).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
RECORD = ROOT / "docs" / "bench_viewer.json"
PAGE = ROOT / "docs" / "benchmarks.md"
BEGIN, END = "<!-- viewer -->", "<!-- /viewer -->"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--no-first-run", "--disable-sync"]


def make_run(n: int, folder: Path) -> Path:
    """The ring of n agents run to the end without video (bench_cli's world)."""
    from bench_cli import world

    path = folder / f"circle_{n}.json"
    path.write_text(json.dumps(world(n, 0.25, 4000)))
    out = folder / "run"
    subprocess.run([sys.executable, "-m", "apfcc2d", "run", str(path), "--no-video", "-o",
                    str(out), "--quiet"], check=True, cwd=ROOT)
    return out


DRAW_JS = """async () => {
  const V = window.viewer, F = V.meta.times.length, times = [];
  document.getElementById('t-trails').checked = true;
  document.getElementById('t-cones').checked = true;
  V.select(0);
  for (let k = 0; k < 60; k++) {
    const t0 = performance.now();
    V.seek(Math.floor(k * (F - 1) / 59));
    times.push(performance.now() - t0);
  }
  return times;
}"""


def measure(page_path: Path, repeat: int) -> dict:
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    opens, draws = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=ARGS)
        for _ in range(repeat):
            ctx = browser.new_context(viewport={"width": 1280, "height": 1000})
            page = ctx.new_page()
            page.goto(page_path.as_uri())
            page.wait_for_function("window.viewer.ready === true", timeout=120_000)
            opens.append(page.evaluate(
                "performance.getEntriesByName('viewer-ready')[0].startTime"))
            draws += page.evaluate(DRAW_JS)
            ctx.close()
        version = browser.version
        browser.close()
    return {"open_ms": [round(x) for x in opens], "open_ms_median": round(statistics.median(opens)),
            "draw_ms_median": round(statistics.median(draws), 1),
            "draw_ms_p90": round(sorted(draws)[int(0.9 * len(draws))], 1),
            "chromium": version}


def commit() -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip() or "unknown"


def section(rec: dict) -> str:
    """The viewer section of docs/benchmarks.md, from a record."""
    return (f"{BEGIN}\n`python tools/bench_viewer.py --write` at commit {rec['commit']} "
            f"(Chromium {rec['chromium']}, headless, through Playwright), the machine under "
            f"load (load average {rec['load'][0]:.1f} before, {rec['load'][1]:.1f} after, on "
            f"2 cores): `apfcc2d view` of the Circle ring of {rec['agents']} agents "
            f"({rec['steps']} steps) wrote a page of {rec['page_mb']:.1f} MB in "
            f"{rec['build_s']:.1f} s, keeping one step in {rec['stride']} "
            f"({rec['frames']} frames). Opened {len(rec['open_ms'])} times, it was ready "
            f"(data decoded, first frame drawn) in a median of {rec['open_ms_median']} ms "
            f"(each: {', '.join(map(str, rec['open_ms']))} ms). A frame with trails, cones and "
            f"a selected agent draws in {rec['draw_ms_median']} ms (median; 90th percentile "
            f"{rec['draw_ms_p90']} ms).\n{END}")


def write(rec: dict) -> None:
    RECORD.write_text(json.dumps(rec, indent=1) + "\n")
    text = PAGE.read_text()
    block = section(rec)
    if BEGIN in text:
        head, rest = text.split(BEGIN, 1)
        text = head + block + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n## The viewer\n\n" + block + "\n"
    PAGE.write_text(text)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000, help="agents on the ring")
    ap.add_argument("--run-dir", help="an existing run folder of the ring (else one is made)")
    ap.add_argument("--repeat", type=int, default=5, help="page opens")
    ap.add_argument("--write", action="store_true",
                    help="record in docs/bench_viewer.json and docs/benchmarks.md")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        run_dir = Path(a.run_dir) if a.run_dir else make_run(a.n, Path(d))
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        out = Path(d) / "view.html"
        subprocess.run([sys.executable, "-m", "apfcc2d", "view", str(run_dir), "-o", str(out),
                        "--quiet"], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        build = time.perf_counter() - t0
        meta = json.loads(out.read_text().split('id="meta">', 1)[1].split("</script>", 1)[0])
        got = measure(out, a.repeat)
        rec = {"commit": commit(), "agents": meta["n"], "steps": meta["steps"],
               "stride": meta["stride"], "frames": len(meta["times"]),
               "page_mb": round(out.stat().st_size / 1e6, 1), "build_s": round(build, 1),
               **got, "load": [round(load0, 1), round(os.getloadavg()[0], 1)]}
    print(json.dumps(rec, indent=1))
    print(section(rec))
    if a.write:
        write(rec)
    return 0


if __name__ == "__main__":
    sys.exit(main())
