"""The public API is what docs/api.md says it is, and its example runs."""

from __future__ import annotations

import re

import apfcc2d
from apfcc2d.planners import contract
from tests.conftest import ROOT


def test_every_public_name_loads_and_is_documented():
    doc = (ROOT / "docs" / "api.md").read_text()
    for name in apfcc2d.__all__:
        assert getattr(apfcc2d, name) is not None
        if name != "__version__":
            assert f"`{name}" in doc, f"docs/api.md does not mention {name}"


def test_the_api_example_runs(tmp_path, monkeypatch, capsys):
    block = re.search(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S)
    monkeypatch.chdir(ROOT)
    monkeypatch.delitem(contract._REGISTRY, "my_straight", raising=False)
    try:
        exec(compile(block.group(1), "docs/api.md", "exec"), {"apfcc2d_out": tmp_path})
    finally:
        contract._REGISTRY.pop("my_straight", None)
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "head_on by hand: 2 of 2 arrived at t = 14.10 s"
    assert out[1].endswith("trajectory rows")
    assert (tmp_path / "mine" / "metrics.json").exists()
