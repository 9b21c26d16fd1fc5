"""results.csv (rewritten atomically per finished row), and the per-planner summary:
summary.csv, summary.md and plots."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from apfcc2d.apps.sweep.jobs import SweepError, _columns
from apfcc2d.runfiles.outputs import atomic_write_bytes_from, atomic_write_text


def read_results(path: Path) -> list[dict[str, str]]:
    """The rows of an earlier results.csv (SweepError if it is not one apfcc2d wrote)."""
    if not path.exists():
        return []
    if path.is_symlink() or not path.is_file():
        raise SweepError(f"{path}: not a regular file")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (UnicodeDecodeError, csv.Error) as e:
        raise SweepError(f"{path}: not a results.csv apfcc2d wrote ({e})") from None
    if rows and not {"key", "world", "planner", "seed"} <= set(rows[0]):
        raise SweepError(f"{path}: not a results.csv apfcc2d wrote (no key, world, planner "
                         "and seed columns)")
    if any(None in r or not isinstance(r.get("key"), str) for r in rows):
        raise SweepError(f"{path}: not a results.csv apfcc2d wrote (a row has the wrong "
                         "number of cells)")
    return [_upgraded(r) for r in rows]


def _upgraded(row: dict[str, str]) -> dict[str, str]:
    """A row of a results.csv written before success meant "arrived without collision"
    (apfcc2d 0.1.0 before issue 24: ``success`` meant all arrived, ``swept_collision_free``
    was CrowdNav's rule) in today's columns, so a resumed sweep summarises old and new rows
    alike."""
    if "all_arrived" in row or "success" not in row:
        return row
    row = dict(row)
    row["all_arrived"] = row["success"]
    if row["success"] != "":
        row["success"] = str(_truth(row["success"]) and _truth(row.get("collision_free")))
    row["crowdnav_collision_free"] = row.pop("swept_collision_free", "")
    return row


def write_results(path: Path, rows: list[dict[str, Any]], set_keys: list[str]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, _columns(set_keys), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in _columns(set_keys)})
    atomic_write_text(path, buf.getvalue())


def _num(rows: list[dict[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        v = r.get(key)
        if v in (None, "", "None"):
            continue
        try:
            x = float(v)
        except ValueError:
            continue
        if math.isfinite(x):
            out.append(x)
    return out


def _truth(v: Any) -> bool:
    return v is True or str(v) == "True"


def _outcome_rates(ok: list[dict[str, Any]], free_col: str, prefix: str) -> dict[str, Any]:
    """CrowdNav's three outcomes of a run under one collision rule: success (every agent
    arrived, no collision), collision (any), timeout (the rest); and the mean time of the
    successes."""
    free = [_truth(r.get(free_col)) for r in ok]
    succ = [f and _truth(r.get("all_arrived")) for r, f in zip(ok, free, strict=True)]
    k = len(ok)
    times = _num([r for r, s_ in zip(ok, succ, strict=True) if s_], "time_all_arrived")
    return {f"{prefix}success_rate": sum(succ) / k if k else None,
            f"{prefix}collision_rate": sum(not f for f in free) / k if k else None,
            f"{prefix}timeout_rate": (k - sum(succ) - sum(not f for f in free)) / k if k else None,
            f"{prefix}success_time_mean": sum(times) / len(times) if times else None}


SUMMARY_COLUMNS = {  # summary.csv, one row per planner and swept value
    "planner": "the planner",
    "KEY": "one column per swept value, as in results.csv",
    "runs": "runs in the group (seeds)",
    "errors": "runs that failed (left out of every rate and mean)",
    "success_rate": "share of runs where every agent arrived and nothing touched (pymunk's "
                    "contacts)",
    "collision_rate": "share of runs with any contact",
    "timeout_rate": "share of runs without contact in which not every agent arrived",
    "success_time_mean": "mean time_all_arrived over the successful runs (s): CrowdNav's time",
    "all_arrived_rate": "share of runs where every agent arrived, contacts or not",
    "crowdnav_success_rate": "success_rate under CrowdNav's collision rule "
                             "(crowdnav_collision_free) instead of pymunk's contacts",
    "crowdnav_collision_rate": "collision_rate under CrowdNav's rule",
    "crowdnav_timeout_rate": "timeout_rate under CrowdNav's rule",
    "crowdnav_success_time_mean": "success_time_mean under CrowdNav's rule (s)",
    "discomfort_frequency_mean": "mean of the runs' discomfort_frequency",
    "efficacy_mean": "mean of the runs' efficacy_mean (navground's efficacy)",
    "safety_violation_time_mean": "mean of the runs' safety_violation_time (s)",
    "intimate_time": "mean of the runs' intimate_time (s)",
    "personal_time": "mean of the runs' personal_time (s)",
    "social_time": "mean of the runs' social_time (s)",
    "intrusion_time_ratio": "mean of the runs' intrusion_time_ratio (CrowdNav++'s ITR)",
    "path_irregularity": "mean of the runs' path_irregularity (rad)",
    "path_efficiency": "mean of the runs' path_efficiency",
    "time_not_moving": "mean of the runs' time_not_moving (s)",
    "social_distance": "mean distance over every intrusion step of every run (m; "
                       "CrowdNav++'s SD)",
    "deadlock_rate": "share of runs with a deadlock",
    "time_all_arrived_mean": "mean time_all_arrived over the runs where all arrived (s)",
    "time_all_arrived_sd": "its standard deviation (s)",
    "min_clearance_mean": "mean of the runs' min_clearance (m)",
    "min_clearance_sd": "its standard deviation (m)",
    "E_total_mean": "mean of the runs' E_total",
    "E_total_sd": "its standard deviation",
}


def _social(ok: list[dict[str, Any]]) -> dict[str, Any]:
    """The social measures over runs (docs/social-metrics.md), as CrowdNav++'s evaluation
    pools them: ITR the mean of the runs' ratios, SD the mean over every intrusion step of
    every run; zone times, time not moving, irregularity and efficiency the runs' means;
    deadlocks the share of runs with one."""
    out: dict[str, Any] = {}
    for key in ("intimate_time", "personal_time", "social_time", "intrusion_time_ratio",
                "path_irregularity", "path_efficiency", "time_not_moving"):
        xs = _num(ok, key)
        out[key] = sum(xs) / len(xs) if xs else None
    pairs = [(float(r["social_distance"]), float(r["intrusion_steps"])) for r in ok
             if r.get("social_distance") not in (None, "", "None")
             and r.get("intrusion_steps") not in (None, "", "None")]
    n = sum(c for _, c in pairs)
    out["social_distance"] = sum(d * c for d, c in pairs) / n if n else None
    dl = _num(ok, "deadlocks")
    out["deadlock_rate"] = sum(x > 0 for x in dl) / len(dl) if dl else None
    return out


def summarize(rows: list[dict[str, Any]], set_keys: list[str]) -> list[dict[str, Any]]:
    """Per planner and swept value: the outcomes under pymunk's contacts and under
    CrowdNav's rule, the share of runs where all arrived, and mean and spread of time,
    clearance and E (the columns of docs/outputs.md)."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["planner"], *(str(r.get(k)) for k in set_keys)), []).append(r)
    out = []
    for key, rs in sorted(groups.items()):
        ok = [r for r in rs if not r.get("error")]
        row: dict[str, Any] = {"planner": key[0], **dict(zip(set_keys, key[1:], strict=True)),
                               "runs": len(rs), "errors": len(rs) - len(ok)}
        row.update(_outcome_rates(ok, "collision_free", ""))
        row["all_arrived_rate"] = (sum(_truth(r.get("all_arrived")) for r in ok) / len(ok)
                                   if ok else None)
        row.update(_outcome_rates(ok, "crowdnav_collision_free", "crowdnav_"))
        disc = _num(ok, "discomfort_frequency")
        row["discomfort_frequency_mean"] = sum(disc) / len(disc) if disc else None
        for col, name in (("efficacy_mean", "efficacy_mean"),
                          ("safety_violation_time", "safety_violation_time_mean")):
            xs = _num(ok, col)
            row[name] = sum(xs) / len(xs) if xs else None
        row.update(_social(ok))
        for col in ("time_all_arrived", "min_clearance", "E_total"):
            xs = _num(ok, col)
            mean = sum(xs) / len(xs) if xs else None
            sd = (math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1))
                  if len(xs) > 1 else (0.0 if xs else None))
            row[f"{col}_mean"], row[f"{col}_sd"] = mean, sd
        out.append(row)
    return out


def _cell(v: Any) -> str:
    if v is None or v == "":
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def write_summary(out_dir: Path, summary: list[dict[str, Any]]) -> list[str]:
    cols = list(summary[0]) if summary else ["planner"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, cols, lineterminator="\n")
    w.writeheader()
    for r in summary:
        w.writerow({k: "" if r.get(k) is None else r[k] for k in cols})
    atomic_write_text(out_dir / "summary.csv", buf.getvalue())
    md = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(_cell(r.get(k)) for k in cols) + " |" for r in summary]
    atomic_write_text(out_dir / "summary.md", "\n".join(md) + "\n")
    return ["summary.csv", "summary.md"]


PANEL_TITLES = {"success_rate": "success rate (all arrived, no contact)",
                "collision_rate": "collision rate (any contact)",
                "time_all_arrived_mean": "time all arrived [s], mean and sd",
                "min_clearance_mean": "min clearance [m], mean and sd",
                "E_total_mean": "E total, mean and sd"}


def plot_summary(out_dir: Path, summary: list[dict[str, Any]], set_keys: list[str]
                 ) -> list[str]:
    """Success, collision rate, time, clearance and E against each swept parameter."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    panels = [("success_rate", None), ("collision_rate", None),
              ("time_all_arrived_mean", "time_all_arrived_sd"),
              ("min_clearance_mean", "min_clearance_sd"), ("E_total_mean", "E_total_sd")]
    axes_keys = set_keys or [None]
    for key in axes_keys:
        fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.2))
        for ax, (col, sd) in zip(axes, panels, strict=True):
            for planner in sorted({r["planner"] for r in summary}):
                rs = [r for r in summary if r["planner"] == planner]
                if key is None:
                    xs = [planner]
                else:
                    rs = sorted(rs, key=lambda r: _sortable(r[key]))
                    xs = [str(r[key]) for r in rs]
                ys = [r[col] if r[col] is not None else math.nan for r in rs]
                err = [r[sd] if sd and r[sd] is not None else 0.0 for r in rs]
                if key is None:
                    ax.bar(xs, ys, yerr=err if sd else None, label=planner)
                else:
                    ax.errorbar(xs, ys, yerr=err if sd else None, marker="o", capsize=3,
                                label=planner)
            ax.set_title(PANEL_TITLES[col], fontsize=9)
            ax.set_xlabel(key or "planner")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        name = f"sweep_{(key or 'planners').replace('.', '_')}.png"
        atomic_write_bytes_from(out_dir / name,
                                lambda f, fig=fig: fig.savefig(f, format="png", dpi=100))
        plt.close(fig)
        names.append(name)
    return names


def _sortable(v: Any):
    try:
        return (0, float(v))
    except (TypeError, ValueError):
        return (1, str(v))
