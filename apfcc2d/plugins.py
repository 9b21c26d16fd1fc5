"""Planners and pedestrian behaviours from other installed packages, found through entry
points (as pytest finds its plugins): groups ``apfcc2d.planners`` and ``apfcc2d.behaviors``.

A package declares, in its pyproject.toml,

    [project.entry-points."apfcc2d.planners"]
    straight = "mypkg:straight"

and ``straight`` is then a planner name everywhere (world files, ``--planner``, ``sweep``,
``compare``). The object named is loaded on first need. Importing it may register the
name itself (``register_planner("straight", ...)``); otherwise a callable is registered
under the entry point's name by the registry's ``adopt`` hook. A plugin that fails to load
is named in one line on stderr and left out; the built-ins and the other plugins still work.

>>> sorted(load_group("apfcc2d.no_such_group", {}, lambda name, obj: None))
[]
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from importlib.metadata import EntryPoints

#: group -> {name: the one-line reason it was not loaded}
BROKEN: dict[str, dict[str, str]] = {}
_LOADED: set[str] = set()
#: every installed package's entry points, read once a process (the planners' and the
#: behaviours' groups both select from it: each read opens every distribution's metadata)
_INSTALLED: list[EntryPoints] = []
#: while set (``registered_only``), ``names`` lists the registry without loading plugins
_DEFER: list[bool] = []


def entry_points(**select: Any) -> EntryPoints:
    """``importlib.metadata.entry_points``, imported when first read: the module and its
    imports (email's parser, zipfile, csv) cost a run that names no plugin about 30 ms."""
    from importlib.metadata import entry_points as read

    return read(**select)


@contextmanager
def registered_only() -> Iterator[None]:
    """``names`` lists only what is registered now, loading no plugin: a world file that
    names built-ins alone is valid whatever the plugins add (each adds names and their
    parameters, never a rule), so its check need not read every installed package."""
    _DEFER.append(True)
    try:
        yield
    finally:
        _DEFER.pop()


def _entry_points(group: str) -> EntryPoints:
    """The group's entry points, as ``entry_points(group=group)`` gives them."""
    if not _INSTALLED:
        _INSTALLED.append(entry_points())
    return _INSTALLED[0].select(group=group)


def load_group(group: str, registry: Mapping[str, Any],
               adopt: Callable[[str, Any], None]) -> list[str]:
    """Load the group's entry points once per process; returns the names loaded now."""
    if group in _LOADED:
        return []
    _LOADED.add(group)
    done = []
    for ep in _entry_points(group):
        if ep.name in registry:
            continue  # a built-in or an earlier plugin keeps its name
        try:
            obj = ep.load()
            if ep.name not in registry:
                adopt(ep.name, obj)
        except Exception as e:  # a broken plugin must not stop the others
            why = f"{type(e).__name__}: {e}".splitlines()[0]
            BROKEN.setdefault(group, {})[ep.name] = why
            sys.stderr.write(f"apfcc2d: plugin {ep.name!r} ({group} = {ep.value}) not "
                             f"loaded: {why}\n")
            continue
        done.append(ep.name)
    return done


def broken_note(group: str, name: str) -> str:
    """`` (plugin ... failed: ...)`` for an unknown name that is a broken plugin, else ""."""
    why = BROKEN.get(group, {}).get(name)
    return f" (its plugin failed to load: {why})" if why else ""


def lookup(group: str, registry: Mapping[str, Any], adopt: Callable[[str, Any], None],
           name: str, kind: str) -> Any:
    """``registry[name]``, loading the group's plugins first if it is missing; a KeyError
    naming the known entries (and a broken plugin of that name) otherwise."""
    if name not in registry:
        load_group(group, registry, adopt)
    try:
        return registry[name]
    except KeyError:
        raise KeyError(f"unknown {kind} {name!r}; known: {', '.join(sorted(registry))}"
                       f"{broken_note(group, name)}") from None


def names(group: str, registry: Mapping[str, Any], adopt: Callable[[str, Any], None]
          ) -> list[str]:
    """Every registered name, the group's plugins loaded (unless ``registered_only``)."""
    if not _DEFER:
        load_group(group, registry, adopt)
    return sorted(registry)
