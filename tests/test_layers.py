"""The house keeps its shape: the layer rule of docs/architecture.md holds for every
module's imports, nothing imports in a circle, no two modules share a name, and every
docstring example in the package runs."""

from __future__ import annotations

import ast
import doctest
import importlib
import pkgutil
import re
import sys
from pathlib import Path

import apfcc2d
from tests.conftest import ROOT

PKG = ROOT / "apfcc2d"


def layers() -> dict[str, int]:
    """Top-level package (or module) -> its layer, from the table in docs/architecture.md."""
    out = {}
    for line in (ROOT / "docs" / "architecture.md").read_text().splitlines():
        m = re.match(r"\|\s*(\d+)\s*\|([^|]+)\|", line)
        if m:
            for name in re.findall(r"`(\w+)`", m.group(2)):
                out[name] = int(m.group(1))
    return out


def modules() -> dict[str, Path]:
    found = {}
    for p in PKG.rglob("*.py"):
        parts = p.relative_to(ROOT).with_suffix("").parts
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return found


def imports(path: Path, mods: dict[str, Path]) -> list[tuple[str, bool, int]]:
    """(module imported, inside a function?, line) for every import of the file."""
    tree = ast.parse(path.read_text())
    inner = {id(n) for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
             for n in ast.walk(f)}
    out = []
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            base = node.module or ""
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                     for a in node.names]
        out += [(n, id(node) in inner, node.lineno) for n in names]
    return out


def layer_of(module: str, table: dict[str, int]) -> int | None:
    """The module's layer; the package's root is layer 0 (its body imports nothing of
    apfcc2d: every public name loads on first use), so anything may read its version."""
    parts = module.split(".")
    return table.get(parts[1]) if len(parts) > 1 else 0


def test_every_package_has_a_layer():
    table, mods = layers(), modules()
    assert table, "docs/architecture.md has no layer table"
    tops = {m.split(".")[1] for m in mods if m.count(".") >= 1} - {"__main__"}
    assert tops <= set(table), f"packages without a layer: {sorted(tops - set(table))}"
    assert not set(table) - tops, f"layers naming no package: {sorted(set(table) - tops)}"


#: the standard library's modules that load as third-party ones do, where first used: a
#: run that names no plugin never reads them (``importlib.metadata``: email's parser,
#: zipfile and csv come with it, about 30 ms of start-up)
SLOW_STDLIB = {"importlib.metadata"}


def test_no_upward_import_and_only_third_party_inside_functions():
    table, mods = layers(), modules()
    bad = []
    for mod, path in mods.items():
        own = layer_of(mod, table)
        for target, inner, line in imports(path, mods):
            where = f"{path.relative_to(ROOT)}:{line} imports {target}"
            top = target.split(".")[0]
            if inner and (top == "apfcc2d" or top in sys.stdlib_module_names) \
                    and target not in SLOW_STDLIB:
                bad.append(f"{where} inside a function")
            if top != "apfcc2d" or own in (None, 0):
                continue
            theirs = layer_of(target, table)
            if theirs is None or theirs > own:
                bad.append(f"{where}: layer {own} may not import layer {theirs}")
    assert not bad, "\n".join(bad)


def test_the_root_imports_nothing_of_its_own_when_imported():
    assert not [t for t, _, _ in imports(PKG / "__init__.py", modules()) if t.startswith("apfcc2d")]


def test_no_import_cycle():
    mods = modules()
    graph = {m: {t for t, _, _ in imports(p, mods) if t in mods and t != m}
             for m, p in mods.items()}
    state: dict[str, int] = {}

    def visit(m: str, trail: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(trail[trail.index(t):] + [t]))
            if t not in state:
                visit(t, trail + [t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_no_two_modules_share_a_name():
    names: dict[str, list[str]] = {}
    for p in PKG.rglob("*.py"):
        if p.stem not in ("__init__", "__main__"):
            names.setdefault(p.stem, []).append(str(p.relative_to(ROOT)))
    assert not {k: v for k, v in names.items() if len(v) > 1}


def test_every_docstring_example_in_the_package_runs():
    tried = 0
    for info in pkgutil.walk_packages(apfcc2d.__path__, "apfcc2d."):
        if info.name == "apfcc2d.__main__":
            continue
        result = doctest.testmod(importlib.import_module(info.name), verbose=False)
        assert result.failed == 0, info.name
        tried += result.attempted
    result = doctest.testmod(apfcc2d)
    assert result.failed == 0
    assert tried > 10 and result.attempted > 0


def test_no_function_runs_past_sixty_lines():
    """Short functions: none over 60 lines, but numba kernels (one compiled loop whose
    splitting would only move its locals into arguments)."""
    long = []
    for p in PKG.rglob("*.py"):
        for f in ast.walk(ast.parse(p.read_text())):
            if not isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            jit = any("njit" in ast.unparse(d) or "jit" in ast.unparse(d).split("(")[0]
                      for d in f.decorator_list)
            if f.end_lineno - f.lineno + 1 > 60 and not jit:
                long.append(f"{p.relative_to(ROOT)}:{f.lineno} {f.name}")
    assert not long, long
