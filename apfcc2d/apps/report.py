"""One self-contained report.html for a run folder or a sweep folder.

Everything is inside the file: tables, plots and videos as data URIs, so it can be mailed
or archived alone. A few lines of script write each video's state under it once the browser
has loaded it (ready state and duration): a reader sees at once that the video plays.
"""

from __future__ import annotations

import base64
import csv
import html
import json
from pathlib import Path
from typing import Any

from apfcc2d.runfiles.outputs import atomic_write_text


class ReportError(ValueError):
    pass


CSS = """
body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:13px}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f0f0f0}
td:first-child,th:first-child{text-align:left}
img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
video{max-width:100%;border:1px solid #ddd;display:block}
.video-status{font-size:12px;color:#555}
"""

SCRIPT = """
for (const v of document.querySelectorAll('video')) {
  const s = document.getElementById(v.id + '-status');
  const show = () => {
    s.textContent = 'readyState ' + v.readyState + ', duration ' +
      (isFinite(v.duration) ? v.duration.toFixed(3) : '?') + ' s (expected ' +
      v.dataset.expectedDuration + ' s)';
    s.dataset.readyState = v.readyState;
    s.dataset.duration = v.duration;
  };
  v.addEventListener('loadedmetadata', show);
  v.addEventListener('loadeddata', show);
  v.addEventListener('canplay', show);
  v.addEventListener('error', () => { s.textContent = 'error: ' + (v.error && v.error.code);
                                      s.dataset.error = v.error && v.error.code; });
  show();
}
"""


def _esc(x: Any) -> str:
    if x is None or x == "":
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    return html.escape(str(x))


def _table(headers: list[str], rows: list[list[Any]], cls: str = "") -> str:
    out = [f'<table class="{cls}"><tr>' + "".join(f"<th>{html.escape(h)}</th>" for h in headers)
           + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in rows]
    return "\n".join(out) + "</table>"


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}">'


def _video(path: Path, vid: str, expected: float | None) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    exp = "?" if expected is None else f"{expected:.3f}"
    return (f'<video id="{vid}" controls muted playsinline preload="auto" '
            f'data-expected-duration="{exp}" src="data:video/mp4;base64,{data}"></video>'
            f'<div class="video-status" id="{vid}-status">not loaded yet</div>')


def _page(title: str, body: list[str]) -> str:
    return ("<!doctype html><html><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
            + "\n".join(body) + f"<script>{SCRIPT}</script></body></html>\n")


def _run_body(folder: Path) -> tuple[str, list[str]]:
    m = json.loads((folder / "metrics.json").read_text())
    s = m["summary"]
    title = f"apfcc2d run: {m['world']}"
    body = [f"<h1>{html.escape(title)}</h1>",
            f"<p>{html.escape(m.get('source', ''))}: control {m['control']}, dt {m['dt']}, "
            f"seed {m['seed']}, ended by {m['ended_by']}"
            + (" (interrupted)" if m.get("interrupted") else "") + "</p>"]
    world_rows = [[k, s[k]] for k in ("agents_total", "arrived", "stuck", "timeout", "success",
                                      "contacts", "min_clearance", "time_all_arrived",
                                      "mean_time_to_goal", "total_path_length", "E_total")]
    body += ["<h2>World</h2>", _table(["metric", "value"], world_rows, "world")]
    checks = m["expect"]["checks"]
    if checks:
        body += ["<h2>Expectations</h2>",
                 _table(["key", "want", "got", "ok"],
                        [[c["key"], c["want"], c["got"], c["ok"]] for c in checks], "expect")]
    cols = ["id", "status", "time_to_goal", "path_length", "min_clearance", "contacts", "E"]
    body += ["<h2>Agents</h2>",
             _table(cols, [[a[c] for c in cols] for a in s["agents"]], "agents")]
    if (folder / "video.mp4").exists():
        v = m.get("video") or {}
        expected = v["frames"] / v["fps"] if v.get("frames") else None
        body += ["<h2>Video</h2>", _video(folder / "video.mp4", "video-0", expected)]
    if (folder / "render.mp4").exists():  # drawn afterwards by apfcc2d render
        body += ["<h2>Video (apfcc2d render)</h2>",
                 _video(folder / "render.mp4", "video-render", None)]
    for png in sorted(folder.glob("*.png")):
        body += [f"<h2>{html.escape(png.stem)}</h2>", _img(png)]
    return title, body


def _csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        r = list(csv.reader(f))
    return (r[0], r[1:]) if r else ([], [])


def _sweep_body(folder: Path) -> tuple[str, list[str]]:
    title = f"apfcc2d sweep: {folder.name}"
    body = [f"<h1>{html.escape(title)}</h1>"]
    if (folder / "summary.csv").exists():
        h, rows = _csv(folder / "summary.csv")
        body += ["<h2>Summary</h2>", _table(h, rows, "summary")]
    for png in sorted(folder.glob("*.png")):
        body += [f"<h2>{html.escape(png.stem)}</h2>", _img(png)]
    h, rows = _csv(folder / "results.csv")
    keep = [i for i, c in enumerate(h) if c != "key"]
    body += [f"<h2>Runs ({len(rows)})</h2>",
             _table([h[i] for i in keep], [[r[i] for i in keep] for r in rows], "results")]
    videos = sorted((folder / "videos").glob("*.mp4")) if (folder / "videos").exists() else []
    if videos:
        body.append("<h2>Videos</h2>")
        for k, v in enumerate(videos):
            body += [f"<h3>{html.escape(v.stem)}</h3>", _video(v, f"video-{k}", None)]
    return title, body


def write_report(folder: Path) -> Path:
    """Write folder/report.html and return its path."""
    if not folder.is_dir():
        raise ReportError(f"{folder}: not a folder")
    if (folder / "metrics.json").exists():
        try:
            title, body = _run_body(folder)
        except (KeyError, TypeError, ValueError) as e:
            raise ReportError(f"{folder}/metrics.json: not an apfcc2d run's metrics "
                              f"({type(e).__name__}: {e})") from None
    elif (folder / "results.csv").exists():
        title, body = _sweep_body(folder)
    else:
        raise ReportError(f"{folder}: neither a run folder (metrics.json) nor a sweep folder "
                          "(results.csv)")
    out = folder / "report.html"
    atomic_write_text(out, _page(title, body))
    return out
