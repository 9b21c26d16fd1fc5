"""Success is defined once: every agent arrived and nothing touched (as CrowdNav counts it),
in metrics.json, compare, results.csv and summary.csv; arriving alone is ``all_arrived``;
every column of the tables written is documented (docs/outputs.md, generated)."""

import csv
import json

from apfcc2d.apps.cli import main
from apfcc2d.apps.compare import COLUMN_DOCS, COLUMNS
from apfcc2d.apps.sweep import summarize
from apfcc2d.apps.sweep.jobs import RESULT_COLUMNS
from apfcc2d.apps.sweep.results import SUMMARY_COLUMNS
from apfcc2d.metrics import keys
from tests.conftest import WORLDS

CROWDNAV = str(WORLDS / "crowdnav_circle.json")  # case 0: apf arrives through contacts


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_a_run_that_arrives_through_contacts_is_no_success(tmp_path, capsys):
    assert main(["run", CROWDNAV, "--planner", "apf", "-o", str(tmp_path / "r"), "--no-video",
                 "--trajectory", "none", "--quiet"]) == 1  # expects no contact
    doc = json.loads((tmp_path / "r" / "metrics.json").read_text())
    s = doc["summary"]
    # every key of metrics.json is declared (and so in docs/outputs.md), and no more
    assert set(doc) == set(keys.DOCUMENT) - {"pedestrian_wall_gap"}
    assert set(s) == set(keys.SUMMARY)
    assert all(set(a) == set(keys.AGENT) for a in s["agents"])
    assert s["all_arrived"] and s["arrived"] == 1 and s["contacts"] > 0
    assert s["success"] is False and s["collision_free"] is False
    assert main(["compare", CROWDNAV, "--planners", "apf,apfcc", "-o", str(tmp_path / "c"),
                 "--quiet"]) == 0
    rows = {r["planner"]: r for r in _rows(tmp_path / "c" / "compare.csv")}
    assert (rows["apf"]["success"], rows["apf"]["arrived"]) == ("False", "1")
    assert rows["apfcc"]["success"] == "True"


def test_the_sweep_summary_counts_a_collision_as_no_success():
    base = {"planner": "apf", "error": "", "time_all_arrived": "9.0"}
    rows = [{**base, "all_arrived": "True", "collision_free": "False",
             "crowdnav_collision_free": "False", "success": "False"},
            {**base, "all_arrived": "True", "collision_free": "True",
             "crowdnav_collision_free": "True", "success": "True"},
            {**base, "all_arrived": "False", "collision_free": "True",
             "crowdnav_collision_free": "True", "success": "False", "time_all_arrived": ""}]
    (row,) = summarize(rows, [])
    assert row["success_rate"] == 1 / 3 and row["collision_rate"] == 1 / 3
    assert row["timeout_rate"] == 1 / 3 and row["all_arrived_rate"] == 2 / 3
    assert row["success_time_mean"] == 9.0 and row["crowdnav_success_rate"] == 1 / 3


def test_every_column_written_is_documented_and_old_results_resume(tmp_path):
    out = tmp_path / "s"
    args = ["sweep", str(WORLDS / "head_on.json"), "--planners", "apf,apfcc", "--set",
            "planner.mu=1", "-j", "1", "-o", str(out), "--quiet"]
    assert main(args) == 0
    for name, docs in (("results.csv", RESULT_COLUMNS), ("summary.csv", SUMMARY_COLUMNS)):
        header = next(csv.reader(open(out / name, newline="")))
        assert [h if h != "planner.mu" else "KEY" for h in header] == list(docs), name
    assert list(COLUMN_DOCS) == COLUMNS
    new_summary = (out / "summary.csv").read_text()
    # a results.csv of before: success meant all arrived, CrowdNav's rule was swept_...
    old = _rows(out / "results.csv")
    for r in old:
        r["success"] = r.pop("all_arrived")
        r["swept_collision_free"] = r.pop("crowdnav_collision_free")
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(old[0]))
        w.writeheader()
        w.writerows(old)
    assert main(args) == 0  # resumes: every run finished, summarised in today's columns
    assert (out / "summary.csv").read_text() == new_summary
