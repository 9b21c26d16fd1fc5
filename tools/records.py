"""The docs' measured blocks: each tool keeps its raw output as a record and writes its block
of a page from that record alone, so a test can check the page against the record.

A record is ``docs/records/<name>.json``: the command that measured, the commit it measured,
the date, the machine's load average before and after, and the tool's raw results. The
block is the text between ``<!-- NAME -->`` and ``<!-- /NAME -->`` of its page: a line that
names the command, commit, date and load, then what the tool's ``section(record)`` makes of
the results. tests/test_doc_records.py checks every block listed in ``BLOCKS`` against its
record (the measurement itself may be costly; the check is not).
"""

from __future__ import annotations

import datetime
import json
import os
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "docs" / "records"

#: block name -> (page, the tool whose ``section`` renders it)
BLOCKS: dict[str, tuple[str, str]] = {
    "variants": ("docs/benchmarks.md", "tools/suite_variants.py"),
    "seeds_exact": ("docs/benchmarks.md", "tools/seed_robustness.py"),
    "seeds_noisy": ("docs/benchmarks.md", "tools/seed_robustness.py"),
    "seeds_unicycle": ("docs/benchmarks.md", "tools/seed_robustness.py"),
    "crowdnav": ("docs/crowdnav.md", "tools/bench_crowdnav.py"),
    "crowdnav_readme": ("README.md", "tools/bench_crowdnav.py"),
    "crowdnav_pp": ("docs/crowdnav.md", "tools/bench_crowdnav.py"),
    "unicycle_bound": ("docs/crowdnav.md", "tools/unicycle_bound.py"),
    "navground": ("docs/navground.md", "tools/bench_navground.py"),
}
#: a block drawn from another block's record (one measurement, two pages)
RECORD_OF: dict[str, str] = {"crowdnav_readme": "crowdnav"}


def record_name(name: str) -> str:
    """The record a block is made from: its own, or the one ``RECORD_OF`` names."""
    return RECORD_OF.get(name, name)


def section_of(tool: Any, name: str) -> Callable[[dict[str, Any]], str]:
    """The tool's renderer of block ``name``: ``SECTIONS[name]`` where the tool renders
    several blocks, else its ``section``."""
    return getattr(tool, "SECTIONS", {}).get(name) or tool.section


def commit() -> str:
    """HEAD's short hash, with ``+dirty`` when the tree has uncommitted changes to code."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=False).stdout.strip()

    head = git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--", "apfcc2d", "tools", "worlds")
    return head + ("+dirty" if dirty else "")


def load() -> float:
    """The one-minute load average (how busy the 2 cores were)."""
    return round(os.getloadavg()[0], 2)


def start(command: str) -> dict[str, Any]:
    """A record's head, taken before measuring."""
    return {"command": command, "commit": commit(),
            "date": datetime.date.today().isoformat(), "load_before": load()}


def header(rec: dict[str, Any]) -> str:
    """The block's first line: what measured it, where and when."""
    return (f"`{rec['command']}` at commit {rec['commit']} ({rec['date']}; load average "
            f"{rec['load_before']:g} before, {rec['load_after']:g} after, on 2 cores):")


def block(text: str, name: str) -> str | None:
    """The text between a page's ``<!-- name -->`` markers, without the line breaks that
    frame it (None if the page has no such block)."""
    begin, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    if begin not in text or end not in text.split(begin, 1)[1]:
        return None
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def body(rec: dict[str, Any], section: Callable[[dict[str, Any]], str]) -> str:
    """The block a record makes: its header, a blank line, the tool's section."""
    return f"{header(rec)}\n\n{section(rec)}"


def write(name: str, rec: dict[str, Any], section: Callable[[dict[str, Any]], str],
          also: dict[str, Callable[[dict[str, Any]], str]] | None = None) -> None:
    """Finish ``rec`` (load after), keep it, and put its block into its page (and the
    blocks ``also`` names, drawn from the same record, into theirs)."""
    rec = {**rec, "load_after": load()}
    FOLDER.mkdir(parents=True, exist_ok=True)
    (FOLDER / f"{name}.json").write_text(json.dumps(rec, indent=1) + "\n")
    for other, fn in {name: section, **(also or {})}.items():
        _put(other, rec, fn)


def _put(name: str, rec: dict[str, Any], section: Callable[[dict[str, Any]], str]) -> None:
    """Replace block ``name`` of its page by what ``rec`` makes."""
    page = ROOT / BLOCKS[name][0]
    text = page.read_text()
    if block(text, name) is None:
        raise SystemExit(f"{page.name} has no <!-- {name} --> block to write")
    head, rest = text.split(f"<!-- {name} -->", 1)
    tail = rest.split(f"<!-- /{name} -->", 1)[1]
    page.write_text(f"{head}<!-- {name} -->\n{body(rec, section)}\n<!-- /{name} -->{tail}")
    print(f"wrote {page.relative_to(ROOT)} ({name}) from docs/records/{record_name(name)}.json")
