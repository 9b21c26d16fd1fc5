"""One self-contained report.html for a run folder or a sweep folder.

Everything is inside the file: tables, plots and videos as data URIs, so it can be mailed
or archived alone. Numbers are rounded to 4 significant digits, a sweep's runs are sorted
by world, planner, seed and values, and the page fits a 1280 px window. A few lines of
script record each video's state on its element once the browser has loaded it (ready
state and duration, as data attributes the tests read); a reader sees words only when a
video cannot play.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
from pathlib import Path
from typing import Any

from apfcc2d.apps.view import ViewError, write_view
from apfcc2d.runfiles.outputs import atomic_write_text, written_here


class ReportError(ValueError):
    pass


CSS = """
body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:12px}
th,td{border:1px solid #ccc;padding:3px 6px;text-align:right}th{background:#f0f0f0}
th{max-width:6.5em;overflow-wrap:break-word;vertical-align:bottom}
.scroll{max-width:100%;overflow-x:auto}
td:first-child,th:first-child{text-align:left}
img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
video{max-width:100%;border:1px solid #ddd;display:block}
.video-status{font-size:12px;color:#555}
"""

SCRIPT = """
for (const v of document.querySelectorAll('video')) {
  const s = document.getElementById(v.id + '-status');
  const show = () => {
    s.dataset.readyState = v.readyState;
    s.dataset.duration = v.duration;
  };
  v.addEventListener('loadedmetadata', show);
  v.addEventListener('loadeddata', show);
  v.addEventListener('canplay', show);
  v.addEventListener('error', () => { s.textContent = 'this browser cannot play the video ' +
                                      '(media error ' + (v.error && v.error.code) + ')';
                                      s.dataset.error = v.error && v.error.code; });
  show();
}
"""


def regular(folder: Path, name: str) -> Path | None:
    """``folder/name`` if it is a regular file really inside ``folder`` (no symbolic link
    anywhere on the way); None otherwise: a report embeds nothing from elsewhere."""
    p = folder / name
    if p.is_symlink() or not p.is_file():
        return None
    return p if p.resolve().parent == folder.resolve() else None


def _files(folder: Path, pattern: str) -> list[Path]:
    """The regular files of ``folder`` matching ``pattern``, sorted (links left out)."""
    if folder.is_symlink() or not folder.is_dir():
        return []
    return [p for p in sorted(folder.glob(pattern)) if regular(folder, p.name)]


def _duration(v: Any) -> float | None:
    """A video's expected duration from metrics.json, if its numbers make sense."""
    if not isinstance(v, dict):
        return None
    frames, fps = v.get("frames"), v.get("fps")
    ok = (isinstance(frames, int) and not isinstance(frames, bool) and frames > 0
          and isinstance(fps, (int, float)) and not isinstance(fps, bool)
          and math.isfinite(fps) and fps > 0)
    return frames / fps if ok else None


def _number(x: Any) -> float | None:
    """A float, or a CSV cell that holds one (not an int, a bool or text)."""
    if isinstance(x, float):
        return x
    if isinstance(x, str) and any(c in x for c in ".eE") and x.strip() not in ("", "-"):
        try:
            return float(x)
        except ValueError:
            return None
    return None


def _esc(x: Any) -> str:
    """A cell as HTML: empty as '-', numbers to 4 significant digits (a CSV's
    10.681818181818182 reads 10.68), text escaped."""
    if x is None or x == "":
        return "-"
    v = _number(x)
    if v is not None and math.isfinite(v):
        return f"{v:.4g}"
    return html.escape(str(x))


def _table(headers: list[str], rows: list[list[Any]], cls: str = "") -> str:
    """A table that scrolls inside its own box if it is still wider than the page."""
    out = [f'<div class="scroll"><table class="{cls}"><tr>'
           + "".join(f"<th>{html.escape(h.replace('_', ' '))}</th>" for h in headers)
           + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in rows]
    return "\n".join(out) + "</table></div>"


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}">'


def _video(path: Path, vid: str, expected: float | None) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    exp = "?" if expected is None else f"{expected:.3f}"
    return (f'<video id="{vid}" controls muted playsinline preload="auto" '
            f'data-expected-duration="{exp}" src="data:video/mp4;base64,{data}"></video>'
            f'<div class="video-status" id="{vid}-status"></div>')


def _page(title: str, body: list[str]) -> str:
    return ("<!doctype html><html><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
            + "\n".join(body) + f"<script>{SCRIPT}</script></body></html>\n")


WORLD_ROWS = (("agents_total", "agents"), ("arrived", "arrived"), ("stuck", "stuck"),
              ("timeout", "timed out"), ("all_arrived", "all arrived"),
              ("contacts", "contacts"), ("success", "success (all arrived, no contact)"),
              ("min_clearance", "min clearance [m]"),
              ("time_all_arrived", "time all arrived [s]"),
              ("mean_time_to_goal", "mean time to goal [s]"),
              ("total_path_length", "total path length [m]"), ("E_total", "E total"))


def _run_body(folder: Path) -> tuple[str, list[str]]:
    m = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    s = m["summary"]
    title = f"apfcc2d run: {m['world']}"
    body = [f"<h1>{html.escape(title)}</h1>",
            f"<p>{_esc(m.get('source', ''))}: control {_esc(m['control'])}, dt "
            f"{_esc(m['dt'])}, seed {_esc(m['seed'])}, ended by {_esc(m['ended_by'])}"
            + (" (interrupted)" if m.get("interrupted") is True else "") + "</p>"]
    world_rows = [[label, s.get(k)] for k, label in WORLD_ROWS]
    body += ["<h2>World</h2>", _table(["metric", "value"], world_rows, "world")]
    social = s.get("social")  # older run folders have none
    if isinstance(social, dict) and social:
        body += ["<h2>Social (docs/social-metrics.md)</h2>",
                 _table(["metric", "value"], [[k, v] for k, v in social.items()], "social")]
    checks = m["expect"]["checks"]
    if checks:
        body += ["<h2>Expectations</h2>",
                 _table(["key", "want", "got", "ok"],
                        [[c["key"], c["want"], c["got"], c["ok"]] for c in checks], "expect")]
    cols = ["id", "status", "time_to_goal", "path_length", "min_clearance", "contacts", "E"]
    heads = ["id", "status", "time to goal [s]", "path length [m]", "min clearance [m]",
             "contacts", "E"]
    body += ["<h2>Agents</h2>",
             _table(heads, [[a[c] for c in cols] for a in s["agents"]], "agents")]
    body += _viewer(folder)
    if regular(folder, "video.mp4"):
        body += ["<h2>Video</h2>",
                 _video(folder / "video.mp4", "video-0", _duration(m.get("video")))]
    if regular(folder, "render.mp4"):  # drawn afterwards by apfcc2d render
        body += ["<h2>Video (apfcc2d render)</h2>",
                 _video(folder / "render.mp4", "video-render", None)]
    for png in _files(folder, "*.png"):
        body += [f"<h2>{html.escape(png.stem)}</h2>", _img(png)]
    return title, body


def _viewer(folder: Path) -> list[str]:
    """A link to the run's viewer page, written beside the report (apfcc2d view), or why
    there is none."""
    page = folder / "view.html"
    why = None
    if (page.exists() or page.is_symlink()) and not written_here(page):
        why = "view.html here was not written by apfcc2d; not replacing it"
    else:
        try:
            write_view(folder, page)
        except ViewError as e:
            why = str(e)
        except (ValueError, KeyError, IndexError, OSError) as e:  # a foreign or cut file
            why = f"cannot read the run's files ({type(e).__name__}: {e})"
    if why is not None:
        return ["<h2>Viewer</h2>", f'<p class="no-viewer">no viewer: {html.escape(why)}</p>']
    return ["<h2>Viewer</h2>",
            '<p><a id="viewer-link" href="view.html">view.html</a>: the run replayed in the '
            "browser (play, scrub, step; click a body for its speed, goal, cones, APF terms "
            "and command, and its clearance and speed over time).</p>"]


def _csv(path: Path) -> tuple[list[str], list[list[str]]]:
    """A CSV file's header and rows, every row as long as the header (ReportError if it is
    not a text CSV)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            r = list(csv.reader(f))
    except (UnicodeDecodeError, csv.Error) as e:
        raise ReportError(f"{path}: not a CSV file apfcc2d wrote ({e})") from None
    if not r:
        return [], []
    width = len(r[0])
    return r[0], [(row + [""] * width)[:width] for row in r[1:]]


def _sort_key(cell: str) -> tuple[int, float, str]:
    """Numbers in numeric order (seed 2 before 10), text after them."""
    try:
        return (0, float(cell), "")
    except ValueError:
        return (1, 0.0, cell)


def _sorted_runs(header: list[str], rows: list[list[str]]) -> list[list[str]]:
    """A sweep's runs by world, planner, seed, then the swept values (results.csv keeps
    them in the order they finished)."""
    first = [c for c in ("world", "planner", "seed") if c in header]
    cols = [header.index(c) for c in first]
    ends = {"success", "all_arrived"}
    swept = []
    for i in range(header.index("seed") + 1 if "seed" in header else 0, len(header)):
        if header[i] in ends:
            break
        swept.append(i)
    return sorted(rows, key=lambda r: [_sort_key(r[i]) for i in cols + swept])


def _sweep_body(folder: Path) -> tuple[str, list[str]]:
    title = f"apfcc2d sweep: {folder.name}"
    body = [f"<h1>{html.escape(title)}</h1>"]
    if regular(folder, "summary.csv"):
        h, rows = _csv(folder / "summary.csv")
        body += ["<h2>Summary</h2>", _table(h, rows, "summary")]
    for png in _files(folder, "*.png"):
        body += [f"<h2>{html.escape(png.stem)}</h2>", _img(png)]
    h, rows = _csv(folder / "results.csv")
    rows = _sorted_runs(h, rows)
    # the run's identity and bookkeeping stay in results.csv; an error column only if any
    keep = [i for i, c in enumerate(h) if c not in ("key", "video", "wall_s", "steps")
            and (c != "error" or any(r[i] for r in rows))]
    body += [f"<h2>Runs ({len(rows)})</h2>",
             _table([h[i] for i in keep], [[r[i] for i in keep] for r in rows], "results")]
    videos = _files(folder / "videos", "*.mp4")
    if videos:
        body.append("<h2>Videos</h2>")
        for k, v in enumerate(videos):
            body += [f"<h3>{html.escape(v.stem)}</h3>", _video(v, f"video-{k}", None)]
    return title, body


def write_report(folder: Path) -> Path:
    """Write folder/report.html and return its path."""
    if not folder.is_dir():
        raise ReportError(f"{folder}: not a folder")
    for name in ("metrics.json", "results.csv"):
        p = folder / name
        if (p.exists() or p.is_symlink()) and regular(folder, name) is None:
            raise ReportError(f"{p}: not a regular file in the folder (a link or a device); "
                              "not reading it")
    if (folder / "metrics.json").exists():
        try:
            title, body = _run_body(folder)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as e:
            raise ReportError(f"{folder}/metrics.json: not an apfcc2d run's metrics "
                              f"({type(e).__name__}: {e})") from None
    elif (folder / "results.csv").exists():
        try:
            title, body = _sweep_body(folder)
        except (KeyError, TypeError, IndexError) as e:
            raise ReportError(f"{folder}/results.csv: not an apfcc2d sweep's results "
                              f"({type(e).__name__}: {e})") from None
    else:
        raise ReportError(f"{folder}: neither a run folder (metrics.json) nor a sweep folder "
                          "(results.csv)")
    out = folder / "report.html"
    atomic_write_text(out, _page(title, body))
    return out
