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


README_CROWDNAV = {  # README row: the docs/crowdnav.md row (cases, robot) it copies
    "`apfcc` (default parameters)": ("circle crossing, 5 humans, cases 0-499 (the test set)",
                                     "apfcc (default)"),
    "`apfcc`, unicycle (2 rad/s)": ("unicycle robot (2 rad/s), cases 0-499", "apfcc (default)"),
    "`apfcc`, noisy robot": ("noisy robot", "apfcc (default)"),
    "`apf`": ("circle crossing, 5 humans, cases 0-499 (the test set)", "apf"),
    "ORCA robot": ("circle crossing, 5 humans, cases 0-499 (the test set)", "ORCA robot"),
}


def test_the_readmes_crowdnav_table_is_the_last_recorded_benchmark():
    """Too costly for the suite (3000 runs): the README's CrowdNav rows must equal the
    rows tools/bench_crowdnav.py last wrote to docs/crowdnav.md, which names its commit."""
    page = (ROOT / "docs" / "crowdnav.md").read_text()
    measured = page.split("## Measured here")[1]
    assert "`python tools/bench_crowdnav.py` at commit " in measured
    recorded = {}
    for line in measured.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and " / " in cells[2]:
            recorded[(cells[0], cells[1])] = cells[2].split(" / ")
    readme = (ROOT / "README.md").read_text().split("## CrowdNav")[1].split("## ")[0]
    for line in readme.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        key = next((k for k in README_CROWDNAV if cells[0].startswith(k)), None)
        if key is None or len(cells) != 5:
            continue
        cases, robot = README_CROWDNAV[key]
        (got,) = [v for (c, r), v in recorded.items() if c.startswith(cases) and r == robot]
        assert cells[1:] == got, (key, cells[1:], got)
