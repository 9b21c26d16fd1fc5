"""``fastpath.cached``: whether numba's cache holds a kernel, from its files alone, and
the union escape's floor that follows from it (a small world never compiles)."""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from pathlib import Path

import pytest

from apfcc2d import fastpath
from apfcc2d.planners.escape import union

MODULE = "apfcc2d.planners.escape.numba_path"


def index_file(cache: Path, name: str) -> Path:
    """Where numba, told ``NUMBA_CACHE_DIR=cache``, keeps ``MODULE.name``'s index."""
    src = Path(importlib.util.find_spec(MODULE).origin).resolve()
    folder = str(src.parent)
    sub = f"{src.parent.name}_{hashlib.sha1(folder.encode()).hexdigest()}"
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}"
    return cache / sub / f"{src.stem}.{name}-482.{tag}.nbi"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed (the [fast] extra)")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    fastpath.cached.cache_clear()
    yield tmp_path
    fastpath.cached.cache_clear()


def test_an_index_newer_than_the_source_is_cached(cache: Path) -> None:
    f = index_file(cache, "_choose_serial")
    f.parent.mkdir(parents=True)
    f.write_bytes(b"")
    assert fastpath.cached(MODULE, "_choose_serial")
    assert not fastpath.cached(MODULE, "_choose")  # another kernel's index is not there


def test_an_index_older_than_the_source_is_not(cache: Path) -> None:
    f = index_file(cache, "_choose_serial")
    f.parent.mkdir(parents=True)
    f.write_bytes(b"")
    src = importlib.util.find_spec(MODULE).origin
    old = os.stat(src).st_mtime - 100
    os.utime(f, (old, old))
    assert not fastpath.cached(MODULE, "_choose_serial")


def test_the_union_floor_follows_the_cache(cache: Path, monkeypatch) -> None:
    """An empty cache keeps the floor at NUMBA_PAIRS (a compile is never paid for a
    small step); with the kernel cached any step's work counts; numpy forced: the floor."""
    monkeypatch.delenv("APFCC2D_NUMBA", raising=False)
    assert union._floor() == union.NUMBA_PAIRS
    f = index_file(cache, "_choose_serial")
    f.parent.mkdir(parents=True)
    f.write_bytes(b"")
    fastpath.cached.cache_clear()
    assert union._floor() == union.WARM_PAIRS < union.NUMBA_PAIRS
    monkeypatch.setenv("APFCC2D_NUMBA", "0")
    assert union._floor() == union.NUMBA_PAIRS
