"""The README's scenario-suite table is what the code measures: every world has its row
(tools/gen_readme_tables.py writes them), and the cheap worlds, re-run here under all
three planners, give exactly the cells printed."""

import importlib.util
import subprocess
import sys

import pytest

from apfcc2d.apps.compare import compare
from apfcc2d.world import load
from tests.conftest import ROOT, WORLDS

spec = importlib.util.spec_from_file_location("gen_readme_tables",
                                              ROOT / "tools" / "gen_readme_tables.py")
gen = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gen)

CHEAP = ["head_on", "paper_smoothness", "paper_local_minimum", "obstacle_head_on",
         "turnstile", "crowdnav_circle", "overtake"]


def test_the_table_has_a_row_for_every_world():
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "gen_readme_tables.py"),
                        "--check"])
    assert r.returncode == 0, "README world table: python tools/gen_readme_tables.py"
    assert "at commit " in (ROOT / "README.md").read_text().split(gen.END)[0][-400:]


@pytest.mark.parametrize("world", CHEAP)
def test_a_cheap_worlds_cells_reproduce(world):
    pytest.importorskip("pyrvo")
    printed = gen.readme_cells((ROOT / "README.md").read_text())[world]
    w = load(WORLDS / f"{world}.json")
    rows = {r["planner"]: r for r in compare([w], list(gen.PLANNERS))}
    assert [gen.cell(rows[p]) for p in gen.PLANNERS] == printed


def test_a_cell_says_arrivals_contacts_and_time_or_why_not():
    base = {"agents": 4, "contacts": 1, "time_all_arrived": 12.34}
    assert gen.cell({**base, "arrived": 4, "stuck": 0}) == "4/4, 1 contact, 12.3 s"
    assert gen.cell({**base, "arrived": 0, "stuck": 2, "contacts": 0}) == \
        "0/4, 0 contacts, 2 stuck, 2 timeout"


def test_the_seed_sentence_is_written_from_a_sweep_and_names_its_commit(tmp_path):
    rows = ["planner.escape,seed,contacts"] + [f"union,{k},{[0, 0, 5][k % 3]}" for k in range(6)]
    rows += [f"per_cone,{k},{k * 10}" for k in range(6)]
    (tmp_path / "r.csv").write_text("\n".join(rows) + "\n")
    s = gen.seeds_sentence(tmp_path / "r.csv", "abc1234")
    assert "clean in 4 (the others: 5, 5 contacts" in s and "clean in 1, with up to 50" in s
    text = (ROOT / "README.md").read_text()
    printed = text.split(gen.SEEDS_BEGIN)[1].split(gen.SEEDS_END)[0]
    assert "at commit " in printed and "clean in" in printed


