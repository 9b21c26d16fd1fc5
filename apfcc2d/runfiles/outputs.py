"""Output files that are never half-written, and folders that never overwrite a run.

Every folder apfcc2d writes is claimed first: locked (``flock`` on the folder itself, so a
second writer is refused) and marked (``.apfcc2d-run``, a small JSON naming the kind of output, the
version and every file apfcc2d wrote there). ``--force`` replaces only a marked folder, and
removes only the files its marker lists.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from apfcc2d import __version__

MARKER = ".apfcc2d-run"
OWN = (MARKER, f"{MARKER}.part")
MARKER_DEPTH = 3  # a file up to this many folders below a marked folder is listed in it
_LOCKS: dict[str, int] = {}  # resolved folder -> the open, locked descriptor
CLAIMED: list[Path] = []  # folders claimed by this process (their .part files go on error)


def commit(tmp: Path, path: Path) -> None:
    """Move a finished temporary file to its final name and list it in the folder's marker."""
    os.replace(tmp, path)
    record_written(path)


def atomic_write_text(path: Path, text: str) -> None:
    """Write to a temporary name beside ``path``, then rename: readers see all or nothing."""
    atomic_write_bytes_from(path, lambda f: f.write(text.encode("utf-8")))


def _finite(x: Any) -> Any:
    """NaN and infinity are not JSON: write them as null."""
    if isinstance(x, float):
        return x if np.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def write_json(path: Path, doc: Any) -> None:
    atomic_write_text(path, json.dumps(_finite(doc), indent=2, allow_nan=False) + "\n")


class OutputError(ValueError):
    """An output folder that must not be used; the message says why."""


def _marker_of(path: Path) -> Path | None:
    """The marker of the nearest marked folder holding ``path`` (None: not in one)."""
    d = path.parent
    for _ in range(MARKER_DEPTH + 1):
        if (d / MARKER).is_file():
            return d / MARKER
        if d.parent == d:
            return None
        d = d.parent
    return None


def read_marker(folder: Path) -> dict[str, Any] | None:
    """A folder's marker document (None: no marker, or one apfcc2d did not write)."""
    m = folder / MARKER
    if m.is_symlink() or not m.is_file():
        return None
    try:
        doc = json.loads(m.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(doc, dict) and doc.get("apfcc2d") and isinstance(doc.get("files"), list)):
        return None
    return doc


def _write_marker(folder: Path, doc: dict[str, Any]) -> None:
    """The marker itself, atomically (it is never listed in itself)."""
    tmp = folder / f"{MARKER}.part"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(json.dumps(doc, indent=1) + "\n")
    os.replace(tmp, folder / MARKER)


def record_written(path: Path) -> None:
    """List ``path`` in the marker of the folder holding it (nothing outside marked folders)."""
    marker = _marker_of(path)
    if marker is None:
        return
    doc = read_marker(marker.parent)
    if doc is None:
        return
    rel = os.path.relpath(path, marker.parent).replace(os.sep, "/")
    if rel not in doc["files"]:
        doc["files"].append(rel)
        _write_marker(marker.parent, doc)


def written_here(path: Path) -> bool:
    """Whether the marker of the folder holding ``path`` lists it (apfcc2d wrote it)."""
    marker = _marker_of(path)
    doc = read_marker(marker.parent) if marker is not None else None
    return doc is not None and (
        os.path.relpath(path, marker.parent).replace(os.sep, "/") in doc["files"])


def _safe_rel(rel: Any) -> bool:
    """A marker entry that names a file strictly inside its folder."""
    if not isinstance(rel, str) or not rel or "\x00" in rel or "\\" in rel:
        return False
    p = PurePosixPath(rel)
    return not p.is_absolute() and ".." not in p.parts and p.name not in OWN


def _inside_without_links(folder: Path, rel: str) -> Path | None:
    """``folder/rel`` if no folder on the way is a symbolic link (None otherwise)."""
    d = folder
    for part in PurePosixPath(rel).parts[:-1]:
        d = d / part
        if d.is_symlink() or not d.is_dir():
            return None
    return d / PurePosixPath(rel).name


def _clear(folder: Path, doc: dict[str, Any]) -> None:
    """Remove the files a marker lists, and apfcc2d's temporaries, then the folders
    apfcc2d's files were in if that left them empty; nothing else."""
    dirs = set()
    for rel in doc["files"]:
        p = _inside_without_links(folder, rel) if _safe_rel(rel) else None
        if p is None:
            continue
        d = p.parent
        while d != folder and folder in d.parents:  # every folder on the way, not only the last
            dirs.add(d)
            d = d.parent
        if p.is_symlink() or p.is_file():
            p.unlink()
    for d in {folder, *dirs}:
        for tmp in d.glob(".*.part*"):
            if tmp.is_file() and not tmp.is_symlink():
                tmp.unlink()
    for d in sorted(dirs - {folder}, key=lambda d: -len(d.parts)):
        try:
            d.rmdir()  # only if empty
        except OSError:
            pass


def _is_free(folder: Path) -> bool:
    """Missing, or an empty folder (apfcc2d's own marker aside)."""
    if not folder.exists() and not folder.is_symlink():
        return True
    return folder.is_dir() and all(p.name in OWN for p in folder.iterdir())


def _protected(folder: Path, keep: tuple[Path, ...]) -> str | None:
    """Why ``folder`` must never be replaced: it holds the current folder or an input."""
    real = folder.resolve()
    for p in (Path.cwd(), *keep):
        q = p.resolve()
        if q == real or real in q.parents:
            return "it is the current folder" if p == Path.cwd() and q == real else (
                f"it holds {p}")
    return None


def _absolute_if_unnamed(p: Path) -> Path:
    """``.`` and ``..`` have no name to number: use the absolute path."""
    return Path(os.path.abspath(p)) if p.name in ("", ".", "..") else p


def lock_dir(folder: Path) -> None:
    """Lock ``folder`` for this process (OutputError if another process holds it)."""
    key = str(folder.resolve())
    if key in _LOCKS:
        return
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        os.close(fd)
        if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise OutputError(f"{folder}: another apfcc2d is writing into it; wait for it "
                              "or choose another -o") from None
        raise
    _LOCKS[key] = fd


def release_locks() -> None:
    """Unlock every folder this process locked (the end of a command)."""
    while _LOCKS:
        os.close(_LOCKS.popitem()[1])
    CLAIMED.clear()


def _claim(folder: Path, kind: str) -> Path:
    """Create, lock and mark ``folder``: the marker is the first file apfcc2d writes there."""
    folder.mkdir(parents=True, exist_ok=True)
    lock_dir(folder)
    old = read_marker(folder)
    files = [f for f in old["files"] if (folder / f).exists()] if old else []
    _write_marker(folder, {"apfcc2d": __version__, "kind": kind, "files": files})
    CLAIMED.append(folder)
    return folder


def _not_a_folder(wanted: Path) -> None:
    """-o naming a file, or a path through a file, is refused in words."""
    if wanted.is_symlink() and not wanted.exists():
        raise OutputError(f"{wanted}: a symbolic link to nothing; choose another -o")
    if wanted.exists() and not wanted.is_dir():
        raise OutputError(f"{wanted}: exists and is a file, not a folder; choose another -o")
    for parent in wanted.parents:
        if parent.exists() and not parent.is_dir():
            raise OutputError(f"{wanted}: {parent} is a file, not a folder; choose another -o")


def choose_out_dir(wanted: Path, force: bool = False, kind: str = "run",
                   keep: tuple[Path, ...] = ()) -> Path:
    """``wanted`` if it is free (or --force), else the first free ``wanted-2``, ``-3``, ...,
    claimed (created, locked, marked) for this process.

    With --force only a folder apfcc2d marked is replaced, and only the files it lists go;
    never the current folder or one holding ``keep`` (the inputs)."""
    wanted = _absolute_if_unnamed(wanted)
    _not_a_folder(wanted)
    if _is_free(wanted):
        return _claim(wanted, kind)
    if force:
        return _replace(wanted, kind, keep)
    n = 2
    while True:
        cand = wanted.with_name(f"{wanted.name}-{n}")
        if _is_free(cand) and not cand.is_symlink():
            return _claim(cand, kind)
        n += 1


def _replace(wanted: Path, kind: str, keep: tuple[Path, ...]) -> Path:
    """--force: clear an earlier apfcc2d output folder for a new one (OutputError if it is
    not one, or must be kept)."""
    if wanted.is_symlink():
        raise OutputError(f"--force: {wanted} is a symbolic link; not replacing what it "
                          "points to (name the folder itself)")
    why = _protected(wanted, keep)
    if why:
        raise OutputError(f"--force: {wanted}: {why}; not replacing it (choose another -o)")
    doc = read_marker(wanted)
    if doc is None:
        raise OutputError(f"--force: {wanted} is not an earlier apfcc2d output folder (no "
                          f"{MARKER} marker); not replacing it (choose another -o)")
    lock_dir(wanted)
    _clear(wanted, doc)
    return _claim(wanted, kind)


def claim_resumable(folder: Path, kind: str, legacy: str) -> Path:
    """A folder a command adds to (a sweep): free, or marked by apfcc2d, or an older
    apfcc2d output holding ``legacy``; claimed for this process."""
    folder = _absolute_if_unnamed(folder)
    _not_a_folder(folder)
    doc = read_marker(folder)
    if not _is_free(folder) and doc is None:
        if folder.is_symlink() or not (folder / legacy).is_file():
            raise OutputError(f"{folder}: holds files apfcc2d did not write (no {MARKER} "
                              "marker); choose another -o")
    if doc is not None and doc.get("kind") != kind:
        raise OutputError(f"{folder}: holds an apfcc2d {doc.get('kind')} output, not a "
                          f"{kind}; choose another -o")
    return _claim(folder, kind)


def remove_partials() -> None:
    """After a failure: the temporaries left in the folders this process claimed."""
    for folder in CLAIMED:
        for tmp in [*folder.glob(".*.part*"), *folder.glob("*/.*.part*"),
                    *folder.glob("*/*/.*.part*")]:
            try:
                if tmp.is_file() and not tmp.is_symlink():
                    tmp.unlink()
            except OSError:
                pass


class StepBuffer:
    """Rows of a trajectory gathered into a fixed buffer of whole steps; ``flush`` hands them
    on (a subclass formats or encodes them), so memory never grows with the run."""

    COLUMNS = ("t,body,id,kind,x,y,vx,vy,fx,fy,att_x,att_y,rep_x,rep_y,cc_x,cc_y,"
               "cones,arrived,heading,turn_rate")
    NUMERIC = 16  # x .. turn_rate

    def __init__(self, ids: list[str], kinds: list[str], chunk_rows: int = 50_000):
        self.m = len(ids)
        self.rows_per_chunk = max(self.m, chunk_rows - chunk_rows % max(self.m, 1))
        # column-major (a column per quantity): a step's rows and a flush's columns are
        # then contiguous (row-major, both were strided: 4x slower at 1000 bodies)
        self.buf = np.zeros((self.NUMERIC, self.rows_per_chunk))
        self.times = np.zeros(self.rows_per_chunk // max(self.m, 1))
        self.used = 0  # steps in buf

    def append(self, t: float, pos: np.ndarray, vel: np.ndarray, n: int, cmd: np.ndarray,
               att: np.ndarray, rep: np.ndarray, cc: np.ndarray, cones: np.ndarray,
               arrived: np.ndarray, heading: np.ndarray | None = None,
               turn_rate: np.ndarray | None = None) -> None:
        r0 = self.used * self.m
        blk = self.buf[:, r0 : r0 + self.m]
        blk[0:2], blk[2:4] = pos.T, vel.T
        blk[4:, n:] = 0.0
        blk[4:6, :n], blk[6:8, :n], blk[8:10, :n], blk[10:12, :n] = cmd.T, att.T, rep.T, cc.T
        blk[12, :n], blk[13, :n] = cones, arrived
        blk[14] = 0.0 if heading is None else heading
        blk[15] = 0.0 if turn_rate is None else turn_rate
        self.times[self.used] = t
        self.used += 1
        if (self.used + 1) * self.m > self.rows_per_chunk:
            self.flush()

    def flush(self) -> None:
        raise NotImplementedError


class TrajectoryWriter(StepBuffer):
    """trajectory.csv, streamed in chunks of steps, under a temporary name until closed.

    One row per body per recorded step: t, body index, id, kind, position, velocity, the
    command and the planner's force terms (zero for obstacles), active cones, arrived,
    heading (rad) and turn rate (rad/s) (``kinematics.HeadingTrack``).
    """

    def __init__(self, path: Path, ids: list[str], kinds: list[str], chunk_rows: int = 50_000):
        super().__init__(ids, kinds, chunk_rows)
        self.path = path
        self.tmp = path.with_name(f".{path.name}.part")
        self.f = open(self.tmp, "w", encoding="utf-8", newline="\n")
        self.f.write(self.COLUMNS + "\n")
        self.prefix = [f"{b},{i},{k}," for b, (i, k) in enumerate(zip(ids, kinds, strict=True))]

    def flush(self) -> None:
        lines = []
        for s in range(self.used):  # formatting text: one pass per row is unavoidable
            t = f"{self.times[s]:.6g},"
            blk = self.buf[:, s * self.m : (s + 1) * self.m].T
            for b in range(self.m):
                r = blk[b]
                lines.append(t + self.prefix[b] + ",".join(f"{x:.9g}" for x in r[:12])
                             + f",{int(r[12])},{int(r[13])},{r[14]:.9g},{r[15]:.9g}")
        if lines:
            self.f.write("\n".join(lines) + "\n")
        self.used = 0

    def close(self) -> None:
        self.flush()
        self.f.close()
        commit(self.tmp, self.path)


def atomic_write_bytes_from(path: Path, write) -> None:
    """Call ``write(file)`` on a temporary file beside ``path``, then rename it into place
    (on any failure the temporary goes, and an earlier file under the name stays)."""
    tmp = path.with_name(f".{path.name}.part")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    commit(tmp, path)
