"""Plain-text tables for the terminal: a run's per-agent summary, comparison and sweep
rows."""

from __future__ import annotations

from typing import Any


def _fmt(x: Any, digits: int = 2) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def count(n: int, noun: str) -> str:
    """``1 agent``, ``2 agents``: a count with its noun in the right number."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def format_table(headers: list[str], rows: list[list[Any]]) -> str:
    cells = [[_fmt(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h)
              for i, h in enumerate(headers)]
    line = "  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(out)


def summary_text(metrics: dict[str, Any], max_rows: int = 20) -> str:
    s = metrics["summary"]
    rows = [[a["id"], a["status"], a["time_to_goal"], a["path_length"], a["min_clearance"],
             a["contacts"], a["E"]] for a in s["agents"][:max_rows]]
    text = format_table(["agent", "status", "time [s]", "length", "min clear", "contacts", "E"],
                        rows)
    if len(s["agents"]) > max_rows:
        text += f"\n... {len(s['agents']) - max_rows} more agents in metrics.json"
    wall = metrics["wall"]
    text += (f"\n{s['arrived']}/{s['agents_total']} arrived, {s['stuck']} stuck, "
             f"{s['timeout']} timed out; contacts {s['contacts']}; "
             f"min clearance {_fmt(s['min_clearance'])}; t_end {metrics['t_end']:.2f} s "
             f"({metrics['steps']} steps, {_fmt(wall['steps_per_s'], 0)} steps/s)")
    return text
