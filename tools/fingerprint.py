"""Fingerprints of what the simulation produces, to show that a change moved no result.

Runs every world of ``worlds/`` (default planner, no video), the paper's experiments and a
CrowdNav sweep, and prints one SHA-256 per output: metrics.json without its wall-clock
block, and the trajectory and step records as Parquet files. Two checkouts that print the
same lines produced the same bits.

    python tools/fingerprint.py -o /tmp/fp-before > before.txt
    ... change the code ...
    python tools/fingerprint.py -o /tmp/fp-after > after.txt && diff before.txt after.txt
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN_FILES = ("trajectory.parquet", "steps.parquet", "perceived.parquet", "lidar.parquet")


def digest(path: Path) -> str:
    """The SHA-256 of a file's bytes, or of a metrics file without its wall-clock block."""
    if path.name == "metrics.json":
        data = json.loads(path.read_text())
        data.pop("wall", None)
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def run_world(world: Path, out: Path) -> list[str]:
    """One world through the CLI; a line per output file."""
    dest = out / "worlds" / world.stem
    shutil.rmtree(dest, ignore_errors=True)
    cmd = [sys.executable, "-m", "apfcc2d", "run", str(world.relative_to(ROOT)), "-o",
           str(dest), "--no-video", "--quiet"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    if not (dest / "metrics.json").exists():
        return [f"{world.stem} FAILED {(r.stderr.strip().splitlines() or ['?'])[-1]}"]
    names = ["metrics.json", *RUN_FILES]
    return [f"{world.stem} {n} {digest(dest / n)}" for n in names if (dest / n).exists()]


def run_cmd(label: str, args: list[str], out: Path, files: list[str]) -> list[str]:
    """A CLI command writing into ``out / label``; a line per named file."""
    dest = out / label
    shutil.rmtree(dest, ignore_errors=True)
    subprocess.run([sys.executable, "-m", "apfcc2d", *args, "-o", str(dest)], cwd=ROOT,
                   capture_output=True, check=False)
    return [f"{label} {f} {digest(dest / f) if (dest / f).exists() else 'missing'}"
            for f in files]


def sweep_rows(path: Path) -> str:
    """results.csv without its wall-time and job-key columns, as a digest (rows sorted)."""
    if not path.exists():
        return "missing"
    rows = list(csv.reader(path.open(newline="")))
    keep = [i for i, h in enumerate(rows[0]) if "wall" not in h and h != "key"]
    text = "\n".join(sorted(",".join(r[i] for i in keep) for r in rows[1:]))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", type=Path, required=True, help="scratch folder")
    ap.add_argument("-j", type=int, default=2, help="worlds run at once (default 2)")
    ap.add_argument("--crowdnav-seeds", default="0-49", help="CrowdNav sweep seeds")
    args = ap.parse_args()
    worlds = sorted((ROOT / "worlds").glob("*.json"))
    with ThreadPoolExecutor(args.j) as pool:
        for lines in pool.map(lambda w: run_world(w, args.out), worlds):
            print("\n".join(lines), flush=True)
    paper = ["report.md"]
    print("\n".join(run_cmd("paper", ["paper"], args.out, paper)), flush=True)
    dest = args.out / "crowdnav"
    shutil.rmtree(dest, ignore_errors=True)
    subprocess.run([sys.executable, "-m", "apfcc2d", "sweep", "worlds/crowdnav_circle.json",
                    "--seeds", args.crowdnav_seeds, "-j", str(args.j), "--quiet",
                    "--planners", "apfcc,orca", "-o", str(dest)], cwd=ROOT,
                   capture_output=True, check=False)
    print(f"crowdnav results.csv {sweep_rows(dest / 'results.csv')}")


if __name__ == "__main__":
    main()
