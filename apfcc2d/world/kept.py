"""What loading a world computes from its file alone and keeps between runs: which corners
of a route graph see each other (``routes``), the polygons of an occupancy map
(``outlines``), which documents are valid (``schema``: one line each in one file, so a
sweep of many seeds adds lines, not files; the file starts afresh past ``LINES_MAX``).
Each is a pure function of the bytes it is named by, so what is read back is what
computing again would give; a missing, damaged or unwritable file only costs the
computing.

The folder is ``APFCC2D_CACHE_DIR`` (empty: nothing is kept), else
``$XDG_CACHE_HOME/apfcc2d`` or ``~/.cache/apfcc2d``.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

#: bytes past which a file of lines (``add_line``) starts afresh
LINES_MAX = 1 << 20


def cache_dir() -> Path | None:
    """The folder things are kept in (None: not kept)."""
    path = os.environ.get("APFCC2D_CACHE_DIR")
    if path is None:
        home = os.path.expanduser("~")
        base = os.environ.get("XDG_CACHE_HOME") or (
            "" if home.startswith("~") else os.path.join(home, ".cache"))  # no home: none
        path = os.path.join(base, "apfcc2d") if base else ""
    return Path(path) if path else None


def name(kind: str, *parts: bytes) -> str:
    """A file name for what ``parts`` (every input it depends on) decide."""
    h = hashlib.sha256(kind.encode())
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))
        h.update(p)
    return f"{kind}-{h.hexdigest()[:32]}"


def read(file: str) -> bytes | None:
    """The bytes kept under ``file`` (None: nothing kept, or unreadable)."""
    folder = cache_dir()
    if folder is None:
        return None
    try:
        return (folder / file).read_bytes()
    except OSError:
        return None


def keep(file: str, data: bytes) -> None:
    """``data`` under ``file``, whole (a temporary file renamed) or not at all."""
    folder = cache_dir()
    if folder is None:
        return
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, folder / file)
    except OSError:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def has_line(file: str, line: bytes) -> bool:
    """Whether ``line`` is one of the lines kept under ``file`` (whole lines only)."""
    data = read(file)
    return data is not None and (b"\n" + data).find(b"\n" + line + b"\n") >= 0


def add_line(file: str, line: bytes) -> None:
    """``line`` appended to ``file`` (one write, appended whole; a file past
    ``LINES_MAX`` bytes is started afresh), or nothing where it cannot be written."""
    folder = cache_dir()
    if folder is None:
        return
    path = folder / file
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if path.exists() and path.stat().st_size > LINES_MAX:
            path.unlink(missing_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
        try:
            os.write(fd, line + b"\n")
        finally:
            os.close(fd)
    except OSError:
        return
