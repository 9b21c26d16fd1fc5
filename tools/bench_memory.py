"""Peak memory of a run against its duration: trajectory, video and metrics are streamed,
so a run ten times longer must not need much more memory.

    python tools/bench_memory.py [WORLD] [--duration 60] [--factor 10] [--no-video]

Each run is a fresh process (`apfcc2d run`, stop_when_arrived false); peak RSS is that
child's ru_maxrss.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, resource, sys
from pathlib import Path
from apfcc2d.recording.runner import run
from apfcc2d.world import build
doc = json.loads(Path(sys.argv[1]).read_text())
res = run(build(doc), Path(sys.argv[2]), video=sys.argv[3] == "1", plots=False)
video = res.metrics["video"] or {}
print(json.dumps({"peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "steps": res.metrics["steps"], "frames": video.get("frames")}))
"""


def measure(world: Path, duration: float, video: bool) -> dict:
    doc = json.loads(world.read_text())
    doc.update(duration=duration, stop_when_arrived=False)
    with tempfile.TemporaryDirectory() as d:
        wf = Path(d) / "w.json"
        wf.write_text(json.dumps(doc))
        out = subprocess.run([sys.executable, "-c", CHILD, str(wf), str(Path(d) / "out"),
                              "1" if video else "0"], capture_output=True, text=True,
                             check=True)
        size = sum(p.stat().st_size for p in (Path(d) / "out").iterdir())
    r = json.loads(out.stdout)
    r["output_mb"] = size / 2**20
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("world", nargs="?", default=str(ROOT / "worlds" / "crossing.json"))
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--factor", type=float, default=10.0)
    ap.add_argument("--no-video", action="store_true")
    a = ap.parse_args()
    short = measure(Path(a.world), a.duration, not a.no_video)
    long = measure(Path(a.world), a.duration * a.factor, not a.no_video)
    for name, r, dur in (("short", short, a.duration), ("long", long, a.duration * a.factor)):
        print(f"{name:5s} {dur:7.0f} s simulated  {r['steps']:6d} steps  frames {r['frames']}  "
              f"peak RSS {r['peak_rss_mb']:7.1f} MB  output {r['output_mb']:7.1f} MB")
    ratio = long["peak_rss_mb"] / short["peak_rss_mb"]
    print(f"peak RSS ratio long/short: {ratio:.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
