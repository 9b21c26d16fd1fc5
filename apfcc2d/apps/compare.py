"""Run worlds with several planners and tabulate the same metrics side by side."""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import Any

from apfcc2d.recording.runner import run
from apfcc2d.runfiles.outputs import atomic_write_text
from apfcc2d.world import World, with_planner

COLUMNS = ["world", "planner", "success", "arrived", "agents", "stuck", "contacts",
           "min_clearance", "time_all_arrived", "mean_time_to_goal", "path_length", "E",
           "legs", "expect_ok"]


COLUMN_DOCS = {  # compare.csv, one row per world and planner
    "world": "the world's name",
    "planner": "the planner every agent used",
    "success": "every agent arrived and nothing ever touched (no contact)",
    "arrived": "how many agents reached their goal",
    "agents": "how many agents the world has",
    "stuck": "agents not arrived that made no progress toward their goal over the last "
             "stuck window",
    "contacts": "contact begins between an agent and anything (pymunk)",
    "min_clearance": "the smallest surface gap of any agent to any body or wall (m)",
    "time_all_arrived": "time when the last agent arrived (s); empty unless all arrived",
    "mean_time_to_goal": "mean arrival time over the agents that arrived (s)",
    "path_length": "summed path length of the agents up to their first arrival (m)",
    "E": "summed accumulated force E of the agents (the paper's eq. 9)",
    "legs": "targets the agents' tasks reached (task legs), all agents together; empty "
            "without tasks",
    "expect_ok": "the world's expect block holds (with this planner)",
}


def row(world: World, planner: str, metrics: dict[str, Any]) -> dict[str, Any]:
    s = metrics["summary"]
    return {"world": world.name, "planner": planner, "success": s["success"],
            "arrived": s["arrived"], "agents": s["agents_total"], "stuck": s["stuck"],
            "contacts": s["contacts"], "min_clearance": s["min_clearance"],
            "time_all_arrived": s["time_all_arrived"],
            "mean_time_to_goal": s["mean_time_to_goal"],
            "path_length": s["total_path_length"], "E": s["E_total"], "legs": s.get("legs"),
            "expect_ok": metrics["expect"]["ok"]}


def compare(worlds: Sequence[World], planners: Sequence[str],
            progress: Callable[[str], None] | None = None,
            skip: Collection[tuple[str, str]] = ()) -> list[dict[str, Any]]:
    """One row per world and planner, but the (world name, planner) pairs of ``skip``."""
    rows = []
    for w in worlds:
        for p in planners:
            if (w.name, p) in skip:
                continue
            if progress:
                progress(f"{w.name} / {p}")
            m = run(with_planner(w, p), None, video=False).metrics
            rows.append(row(w, p, m))
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.2f}"
    return str(v)


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in COLUMNS})
    return buf.getvalue()


def to_markdown(rows: list[dict[str, Any]]) -> str:
    head = "| " + " | ".join(COLUMNS) + " |"
    sep = "|" + "---|" * len(COLUMNS)
    body = ["| " + " | ".join(_cell(r[k]) for k in COLUMNS) + " |" for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


def write(rows: list[dict[str, Any]], out_dir: Path) -> list[str]:
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "compare.csv", to_csv(rows))
    atomic_write_text(out_dir / "compare.md", to_markdown(rows))
    return ["compare.csv", "compare.md"]
