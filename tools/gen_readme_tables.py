"""Write the README's scenario-suite table from what the code measures now.

Runs ``apfcc2d compare worlds/*.json --planners apfcc,apf,orca`` (no video) and writes the
table between the README's ``<!-- world-table -->`` markers, with the commit it measured.
``tests/test_readme.py`` re-runs the cheap worlds and fails when a cell no longer matches.

    python tools/gen_readme_tables.py          # measure and rewrite the table
    python tools/gen_readme_tables.py --check  # exit 1 if the table's rows are not every world
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BEGIN, END = "<!-- world-table -->", "<!-- /world-table -->"
PLANNERS = ("apfcc", "apf", "orca")
HEADER = ["| world | what it tests | APF-CC (default) | APF | ORCA (pyrvo) |",
          "|---|---|---|---|---|"]
LABELS = {  # world: what it tests, in a few words (the world files say it at length)
    "crossing": "4 robots crossing at the centre, 3 moving obstacles",
    "head_on": "exact head-on swap",
    "circle_8": "antipodal swap, exactly symmetric",
    "circle_16": "antipodal swap, exactly symmetric",
    "circle_32": "antipodal swap, exactly symmetric",
    "circle_8_jitter": "the same, starts jittered",
    "circle_16_jitter": "the same, starts jittered",
    "circle_32_jitter": "the same, starts jittered",
    "junction": "four streams of four cross a junction",
    "corridor": "corridor walled by static obstacles, oncoming obstacles",
    "overtake": "slow obstacle ahead on the robot's line",
    "obstacle_head_on": "a moving obstacle head-on on the robot's line",
    "crowd": "4 robots across 24 bouncing obstacles",
    "patrols": "waypoint patrols across two routes",
    "goals_close": "goals 1.4 apart: parked agents beside others' goals",
    "trap": "a U-shaped trap opening toward the robot",
    "office": "2 x 3 rooms on a corridor, doors 2.4 m, 5 robots by visibility routes, a cart",
    "map_office": "the same office read from `maps/office.png`",
    "warehouse": "aisles of shelves, carts crossing, 4 robots by routes",
    "turnstile": "a 6 m bar turning between a robot and its goal",
    "door_crowd": "8 robots through one 2.4 m door from both sides",
    "trap_route": "`trap` with `\"route\": \"visibility\"`",
    "paper_local_minimum": "the paper's local-minimum experiment",
    "paper_smoothness": "the paper's smoothness experiment",
    "corner_goals": "4 robots park in corners while obstacles bounce through a small walled "
                    "room",
    "crowdnav_circle": "CrowdNav's circle-crossing case 0: 5 ORCA humans blind to the robot",
    "pillars_ring": "16 robots swap around 4 static pillars",
    "wall_squeeze": "two streams of 6 pass in a corridor 5 wide whose walls are the bounds",
    "pedestrians_corridor": "six ORCA pedestrians that see the walls and the robot walk "
                            "against it in a 6 m corridor",
}


def _n(k: int, noun: str) -> str:
    return f"{k} {noun}{'' if k == 1 else 's'}"


def cell(r: dict[str, Any]) -> str:
    """One world under one planner: arrivals, contacts, and the time all arrived or why
    not (from a compare.csv row)."""
    arrived, agents, stuck = int(r["arrived"]), int(r["agents"]), int(r["stuck"])
    out = f"{arrived}/{agents}, {_n(int(r['contacts']), 'contact')}"
    if arrived == agents:
        return f"{out}, {float(r['time_all_arrived']):.1f} s"
    timeout = agents - arrived - stuck
    return out + (f", {stuck} stuck" if stuck else "") + (f", {timeout} timeout"
                                                          if timeout else "")


def rows_of(compare_csv: Path) -> dict[str, dict[str, str]]:
    """compare.csv's cells by world, then planner."""
    out: dict[str, dict[str, str]] = {}
    with open(compare_csv, newline="") as f:
        for r in csv.DictReader(f):
            out.setdefault(r["world"], {})[r["planner"]] = cell(r)
    return out


def table(cells: dict[str, dict[str, str]], commit: str) -> str:
    """The markdown table, in the README's world order, naming the commit measured."""
    lines = [BEGIN, *HEADER]
    for w, label in LABELS.items():
        lines.append(f"| `{w}` | {label} | " + " | ".join(cells[w][p] for p in PLANNERS) + " |")
    lines += ["", f"(`python tools/gen_readme_tables.py` at commit {commit}: `apfcc2d compare "
              "worlds/*.json --planners apfcc,apf,orca`; times are when the last agent "
              "arrived.)", END]
    return "\n".join(lines)


def readme_cells(text: str) -> dict[str, list[str]]:
    """The README table's cells by world (APF-CC, APF, ORCA)."""
    body = text.split(BEGIN, 1)[1].split(END, 1)[0]
    out = {}
    for line in body.splitlines():
        parts = [p.strip() for p in line.strip().strip("|").split("|")]
        if len(parts) == 5 and parts[0].startswith("`"):
            out[parts[0].strip("`")] = parts[2:]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check the table covers "
                    "every world of worlds/")
    a = ap.parse_args()
    worlds = sorted((ROOT / "worlds").glob("*.json"))
    if a.check:
        got = set(readme_cells(README.read_text()))
        return 0 if got == {w.stem for w in worlds} == set(LABELS) else 1
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip() or "unknown"
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, "-m", "apfcc2d", "compare", *map(str, worlds),
                        "--planners", ",".join(PLANNERS), "-o", f"{d}/c", "--quiet"],
                       cwd=ROOT, check=True)
        cells = rows_of(Path(d) / "c" / "compare.csv")
    text = README.read_text()
    head, rest = text.split(BEGIN, 1)
    README.write_text(head + table(cells, commit) + rest.split(END, 1)[1])
    print(table(cells, commit))
    return 0


if __name__ == "__main__":
    sys.exit(main())
