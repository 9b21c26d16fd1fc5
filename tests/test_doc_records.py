"""The docs' measured blocks equal the records their tools last kept (``tools/records.py``),
each record names the commit it measured, and docs/benchmarks.md prints no figure outside
a tool's block."""

from __future__ import annotations

import importlib.util
import json
import re
import sys

import pytest

from tests.conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import records  # noqa: E402

# a measured figure: a number with a unit of time, size, rate or share
FIGURE = re.compile(r"\b\d+(?:[.,]\d+)?\s*(?:ms|s|MB|GB|KB|%|x|frames/s|steps/s)(?![\w/])")


def tool(path: str):
    name = path.replace("/", "_").removesuffix(".py")
    spec = importlib.util.spec_from_file_location(name, ROOT / path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # a tool's dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", sorted(records.BLOCKS))
def test_each_block_is_its_tools_record(name):
    page, path = records.BLOCKS[name]
    rec = json.loads((records.FOLDER / f"{records.record_name(name)}.json").read_text())
    assert re.fullmatch(r"[0-9a-f]{7,40}", rec["commit"]), rec["commit"]
    section = records.section_of(tool(path), name)
    assert records.block((ROOT / page).read_text(), name) == records.body(rec, section)


def test_a_changed_record_no_longer_matches_its_block():
    name = sorted(records.BLOCKS)[0]
    page, path = records.BLOCKS[name]
    rec = json.loads((records.FOLDER / f"{name}.json").read_text())
    rec["load_after"] = rec["load_after"] + 1.0
    assert records.block((ROOT / page).read_text(), name) != records.body(rec, tool(path).section)


def outside_blocks(text: str) -> str:
    """A page without its measured blocks, code blocks and code spans."""
    text = re.sub(r"<!-- (\w+) -->.*?<!-- /\1 -->", "", text, flags=re.S)
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return re.sub(r"`[^`]*`", "", text)


def test_the_benchmark_page_prints_no_figure_outside_a_tools_block():
    text = outside_blocks((ROOT / "docs" / "benchmarks.md").read_text())
    assert FIGURE.findall(text) == []
    assert FIGURE.findall(outside_blocks("took 12.3 s, <!-- a -->4.5 s<!-- /a -->")) == ["12.3 s"]
