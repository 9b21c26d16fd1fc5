"""Many runs: worlds x planners x seeds x parameter values, on local cores or a Dask cluster.

Each run is one row of results.csv, written (atomically) as soon as it finishes, so an
interrupted sweep loses nothing and a rerun into the same folder skips the rows that
finished. A run that raises is a row with its error. Videos, when asked for, come back from
the workers as bytes.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import multiprocessing
import tempfile
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from .outputs import atomic_write_bytes_from, atomic_write_text

METRIC_COLUMNS = ["success", "arrived", "agents_total", "stuck", "timeout", "contacts",
                  "collision_free", "min_clearance", "time_all_arrived", "mean_time_to_goal",
                  "total_path_length", "E_total", "steps", "t_end"]


class SweepError(ValueError):
    """Bad sweep arguments; the message names the option."""


def parse_seeds(text: str) -> list[int]:
    """'0-99', '3', '1,4,7' or '0-4,10' to a sorted list of seeds."""
    seeds: set[int] = set()
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                if b < a:
                    raise ValueError
                seeds.update(range(a, b + 1))
            elif part:
                seeds.add(int(part))
    except ValueError:
        raise SweepError(f"--seeds: {text!r} is not like 0-99 or 1,2,5") from None
    if not seeds or min(seeds) < 0:
        raise SweepError(f"--seeds: {text!r} names no seed >= 0")
    return sorted(seeds)


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_sets(items: Iterable[str]) -> dict[str, list[Any]]:
    """['planner.mu=0.5,1,2', 'dt=0.05,0.1'] to {'planner.mu': [0.5, 1, 2], ...}."""
    out: dict[str, list[Any]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key or not values.strip() or "" in key.split("."):
            raise SweepError(f"--set: {item!r} is not like planner.mu=0.5,1,2")
        if key.split(".")[0] in ("seed", "name", "agents", "obstacles", "generate"):
            raise SweepError(f"--set: {key} cannot be swept this way")
        vals = [_value(v.strip()) for v in values.split(",")]
        for v in vals:
            if isinstance(v, float) and not math.isfinite(v):
                raise SweepError(f"--set: {key}: {v} is not a finite number")
        out[key] = vals
    return out


NA = "n/a"


def jobs(worlds: list[str], planners: list[str], seeds: list[int],
         sets: dict[str, list[Any]], video: bool = False) -> list[dict[str, Any]]:
    """The cross product. A swept planner parameter applies to the planners that have it;
    for the others its column says n/a and the run is not repeated."""
    from .planners import get_planner

    out = []
    for p in planners:
        params = get_planner(p).params
        own = {k: v if not k.startswith("planner.") or k.split(".", 1)[1] in params else [NA]
               for k, v in sets.items()}
        for w, s, combo in itertools.product(worlds, seeds, itertools.product(*own.values())):
            values = dict(zip(own, combo, strict=True))
            key = json.dumps([str(Path(w).resolve()), p, s, values], sort_keys=True)
            out.append({"world": w, "planner": p, "seed": s, "set": values, "key": key,
                        "video": video})
    return out


def apply(doc: dict[str, Any], planner: str, seed: int, values: dict[str, Any]
          ) -> dict[str, Any]:
    """A world document with the job's planner, seed and swept values set."""
    doc = json.loads(json.dumps(doc))
    doc["seed"] = seed
    doc["planner"] = {**({} if doc.get("planner", {}).get("type", "apfcc") != planner
                         else doc.get("planner", {})), "type": planner}
    for agent in doc.get("agents", []):
        agent.pop("planner", None)  # one planner per run: the swept one
    for key, v in values.items():
        if v == NA:
            continue
        if key.startswith("planner."):
            doc["planner"][key.split(".", 1)[1]] = v
        else:
            node = doc
            parts = key.split(".")
            for part in parts[:-1]:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise SweepError(f"--set: {key}: {part} is not an object in the world")
            node[parts[-1]] = v
    return doc


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """One run, in a worker. Never raises: an error becomes the row's ``error``."""
    from .runner import run
    from .world import build

    row: dict[str, Any] = {"world": Path(job["world"]).stem, "planner": job["planner"],
                           "seed": job["seed"], **job["set"], "key": job["key"]}
    t0 = time.perf_counter()
    try:
        doc = json.loads(Path(job["world"]).read_text()) if isinstance(job["world"], str) \
            else job["world"]
        world = build(apply(doc, job["planner"], job["seed"], job["set"]), job["world"])
        if job.get("video"):
            with tempfile.TemporaryDirectory() as d:
                res = run(world, Path(d), video=True, trajectory=False, plots=False)
                v = Path(d) / "video.mp4"
                row["_video"] = v.read_bytes() if v.exists() else None
        else:
            res = run(world, None, video=False)
        m = res.metrics
        row.update({k: m["summary"].get(k, m.get(k)) for k in METRIC_COLUMNS})
        row["expect_ok"] = m["expect"]["ok"]
        row["error"] = ""
    except Exception as e:  # a failed run is a row, never a lost sweep
        row["error"] = f"{type(e).__name__}: {e}".replace("\n", " ")
    row["wall_s"] = time.perf_counter() - t0
    return row


METRIC_FIELDS = {"world", "planner", "seed", *METRIC_COLUMNS, "expect_ok", "error", "wall_s",
                 "key", "video"}


def _columns(set_keys: list[str]) -> list[str]:
    return ["world", "planner", "seed", *set_keys, *METRIC_COLUMNS, "expect_ok", "error",
            "wall_s", "video", "key"]


def read_results(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def write_results(path: Path, rows: list[dict[str, Any]], set_keys: list[str]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, _columns(set_keys), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in _columns(set_keys)})
    atomic_write_text(path, buf.getvalue())


def execute(todo: list[dict[str, Any]], workers: int, scheduler: str | None,
            on_row: Callable[[dict[str, Any]], None]) -> None:
    """Run jobs on a process pool (spawn) or a Dask cluster; call on_row as rows finish."""
    if not todo:
        return
    if scheduler:
        _execute_dask(todo, scheduler, on_row)
        return
    if workers == 1:
        for job in todo:
            on_row(run_job(job))
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(run_job, job) for job in todo]
        for fut in as_completed(futures):
            on_row(fut.result())


def _execute_dask(todo, scheduler: str, on_row) -> None:
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise SweepError("--scheduler: Dask is not installed: pip install "
                         "'apfcc2d[dask]'") from None
    cluster = None
    if scheduler == "local":  # an in-process cluster: threads, for tests and laptops
        cluster = LocalCluster(processes=False, n_workers=1, threads_per_worker=2,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except OSError as e:
            raise SweepError(f"--scheduler: cannot reach {scheduler}: {e}") from None
        _upload_package(client)
    try:
        futures = client.map(run_job, todo, pure=False)
        for fut in dask_completed(futures):
            on_row(fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _upload_package(client) -> None:
    """Ship this apfcc2d to a remote cluster's workers (they need its dependencies)."""
    import shutil

    import apfcc2d

    pkg = Path(apfcc2d.__file__).parent
    with tempfile.TemporaryDirectory() as d:
        base = shutil.make_archive(str(Path(d) / "apfcc2d"), "zip", pkg.parent, pkg.name)
        client.upload_file(base)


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


def summarize(rows: list[dict[str, Any]], set_keys: list[str]) -> list[dict[str, Any]]:
    """Per planner and swept value: success and collision rate, mean and spread."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["planner"], *(str(r.get(k)) for k in set_keys)), []).append(r)
    out = []
    for key, rs in sorted(groups.items()):
        ok = [r for r in rs if not r.get("error")]
        row: dict[str, Any] = {"planner": key[0], **dict(zip(set_keys, key[1:], strict=True)),
                               "runs": len(rs), "errors": len(rs) - len(ok)}
        row["success_rate"] = sum(_truth(r["success"]) for r in ok) / len(ok) if ok else None
        row["collision_rate"] = (sum(not _truth(r["collision_free"]) for r in ok) / len(ok)
                                 if ok else None)
        for name, col in (("time", "time_all_arrived"), ("clearance", "min_clearance"),
                          ("E", "E_total")):
            xs = _num(ok, col)
            mean = sum(xs) / len(xs) if xs else None
            sd = (math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1))
                  if len(xs) > 1 else (0.0 if xs else None))
            row[f"{name}_mean"], row[f"{name}_sd"] = mean, sd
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


def plot_summary(out_dir: Path, summary: list[dict[str, Any]], set_keys: list[str]
                 ) -> list[str]:
    """Success, collision rate, time, clearance and E against each swept parameter."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    panels = [("success_rate", None), ("collision_rate", None), ("time_mean", "time_sd"),
              ("clearance_mean", "clearance_sd"), ("E_mean", "E_sd")]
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
            ax.set_title(col.replace("_", " "), fontsize=9)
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
