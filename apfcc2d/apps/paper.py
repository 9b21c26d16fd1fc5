"""The seed paper's two experiments, run by the normal engine, with a report and figures.

Both experiments, both planners, both readings of the repulsion distance (``surface``, and
``center``: the paper's literal one). Everything in the report is computed from the runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from apfcc2d.recording.runner import run
from apfcc2d.render import plots
from apfcc2d.runfiles.outputs import atomic_write_text, write_json
from apfcc2d.runfiles.trajectory import load_trajectory, trajectory_path
from apfcc2d.world import World, load, with_params, with_planner

EXPERIMENTS = ("local_minimum", "smoothness")
PLANNERS = ("apf", "apfcc")
READINGS = ("surface", "center")
PAPER_E = {"apf": 26.4324, "apfcc": 16.6892}
FIGURES = {
    ("local_minimum", "apf"): "fig2_local_minimum_apf.png",
    ("local_minimum", "apfcc"): "fig3_local_minimum_apfcc.png",
    ("smoothness", "apf"): "fig4_smoothness_apf.png",
    ("smoothness", "apfcc"): "fig5_smoothness_apfcc.png",
}
FORCE_FIGURES = {"apf": "fig6_forces_apf.png", "apfcc": "fig7_forces_apfcc.png"}
VIDEOS = {"apf": "smoothness_apf.mp4", "apfcc": "smoothness_apfcc.mp4"}

CHOICES = [
    ("Attraction, eq. (5), far branch", "has no minus sign: it points away from the goal "
     "(a literal robot leaves from (0,-11) toward (0,-111))",
     "F_att = -d_att k (q - q_g)/|q - q_g| beyond d_att, continuous with -k (q - q_g)"),
    ("Cone force, eq. (6), sign", "mu (q_o - q_CC)/|q_o - q_CC| turns the relative velocity "
     "deeper into the cone",
     "the outward normal at the tangent point, mu (q_CC - q_o)/|q_CC - q_o|"),
    ("Repulsion distance rho, eq. (4)", "measured from the obstacle centre; with eta = 1 the "
     "push is tiny (0.009 at rho = 4)", "both readings: `center` (literal) and `surface` (gap "
     "between the robot's and the obstacle's surfaces); `surface` is the default"),
    ("Sizes", "only 'the sum of the sizes of the robot and obstacle is 4'",
     "robot radius 0.5, obstacle radius 2.5, cone margin 1.0: R = 4; the bodies are real discs "
     "in pymunk, so a path through the obstacle is stopped by a contact"),
    ("How force becomes motion", "not said", "velocity control, v = F (clipped to 5, the "
     "attraction's far magnitude), dt = 0.1, m = 1"),
    ("Which velocity enters the cone test", "the robot's velocity; a robot at rest has none",
     "the APF command clipped to max speed (the raw previous velocity makes F_CC chatter)"),
    ("Range of the cone force", "any obstacle whose cone contains w, however far",
     "only bodies within the sensing range (surface gap < d_rep = 10)"),
    ("Tie on the line of sight", "not said (the local-minimum test starts on it)",
     "keep right: the right-hand tangent point, deterministic"),
    ("Inside the enlarged disc (D <= R)", "the cone is undefined",
     "a radial push of size mu, counted as an inside event"),
    ("Accumulated force E, eq. (9)", "integral of m a + m R omega^2, sampling 0.1",
     "sum over samples of m|d|v|| + m |v| |d theta| from sampled positions, starting at rest, "
     "up to arrival (within 0.25 of the goal)"),
]


def _variant(world: World, planner: str, reading: str) -> World:
    return with_params(with_planner(world, planner), repulsion=reading)


def run_paper(out_dir: Path, worlds_dir: Path = Path("worlds"),
              progress=None) -> dict[str, Any]:
    """Run all eight combinations and write report.md, figures and the two videos."""
    worlds = {e: load(worlds_dir / f"paper_{e}.json") for e in EXPERIMENTS}
    runs_dir = out_dir / "runs"
    results: dict[tuple[str, str, str], dict[str, Any]] = {}
    for exp in EXPERIMENTS:
        home = worlds[exp].agents[0].planner.params.get("repulsion", "surface")
        for reading in READINGS:
            for planner in PLANNERS:
                name = f"{exp}-{reading}-{planner}"
                if progress:
                    progress(name)
                rdir = runs_dir / name
                video = exp == "smoothness" and reading == home
                res = run(_variant(worlds[exp], planner, reading), rdir, video=video,
                          plots=False, label=f"{exp} {planner} ({reading})")
                traj = load_trajectory(trajectory_path(rdir))
                sel = traj["body"] == 0
                results[(exp, reading, planner)] = {
                    "metrics": res.metrics, "t": traj["t"][sel],
                    "xy": np.stack([traj["x"][sel], traj["y"][sel]], axis=1),
                }
                if video:
                    (rdir / "video.mp4").replace(out_dir / VIDEOS[planner])
    files = []
    for (exp, planner), fname in FIGURES.items():
        w = worlds[exp]
        paths = {r: results[(exp, r, planner)]["xy"] for r in READINGS}
        plots.paper_paths(out_dir / fname, w, paths, planner, exp)
        files.append(fname)
    for planner, fname in FORCE_FIGURES.items():
        series = {r: (results[("smoothness", r, planner)]["t"],
                      results[("smoothness", r, planner)]["xy"]) for r in READINGS}
        plots.paper_forces(out_dir / fname, series, worlds["smoothness"].dt, planner)
        files.append(fname)
    table = _table(results)
    report = _report(table)

    atomic_write_text(out_dir / "report.md", report)
    write_json(out_dir / "paper.json", table)
    return {"table": table, "files": ["report.md", "paper.json", *files, *VIDEOS.values()]}


def _table(results) -> dict[str, Any]:
    rows = []
    for (exp, reading, planner), r in results.items():
        a = r["metrics"]["summary"]["agents"][0]
        dt = r["metrics"]["dt"]
        rows.append({
            "experiment": exp, "reading": reading, "planner": planner, "status": a["status"],
            "steps_to_goal": None if a["time_to_goal"] is None else round(a["time_to_goal"] / dt),
            "time_to_goal": a["time_to_goal"], "min_clearance": a["min_clearance"],
            "contacts": a["contacts"], "E": a["E"], "path_length": a["path_length"],
            "final_goal_distance": a["final_goal_distance"],
        })
    ratios = {}
    for reading in READINGS:
        e = {r["planner"]: r["E"] for r in rows
             if r["experiment"] == "smoothness" and r["reading"] == reading}
        ratios[reading] = {"E_apf": e["apf"], "E_apfcc": e["apfcc"],
                           "ratio": e["apf"] / e["apfcc"]}
    return {"runs": rows, "smoothness": ratios,
            "paper": {"E_apf": PAPER_E["apf"], "E_apfcc": PAPER_E["apfcc"],
                      "ratio": PAPER_E["apf"] / PAPER_E["apfcc"]}}


def _f(x, d=2):
    return "-" if x is None else (f"{x:.{d}f}" if isinstance(x, float) else str(x))


def _report(table: dict[str, Any]) -> str:
    L = _smoothness_lines(table) + _claim_lines(table) + _closing_lines()
    return "\n".join(L)


def _smoothness_lines(table: dict[str, Any]) -> list[str]:
    """The E table beside the paper's, and every run."""
    p = table["paper"]
    L = ["# The seed paper's experiments, reproduced by apfcc2d", "",
         "Start (0, -11), goal (0, 11), k = 0.5, eta = 1, d_att = 10, d_rep = 10, mu = 1, "
         "cone radius R = 4, velocity control, dt = 0.1, m = 1, through the normal pymunk "
         "engine. Regenerate with `apfcc2d paper -o DIR`.", "",
         "## Smoothness (obstacle at (-2, 1)): accumulated force E", "",
         "| reading of rho | E_APF | E_APF-CC | E_APF / E_APF-CC |", "|---|---|---|---|",
         f"| paper | {p['E_apf']:.4f} | {p['E_apfcc']:.4f} | {p['ratio']:.2f} |"]
    for reading in READINGS:
        s = table["smoothness"][reading]
        L.append(f"| {reading} | {s['E_apf']:.4f} | {s['E_apfcc']:.4f} | {s['ratio']:.2f} |")
    L += ["", "## Every run", "",
          "| experiment | reading | planner | outcome | steps to goal | min clearance | "
          "contacts | E | path length | final distance to goal |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table["runs"]:
        L.append(f"| {r['experiment']} | {r['reading']} | {r['planner']} | {r['status']} | "
                 f"{_f(r['steps_to_goal'])} | {_f(r['min_clearance'])} | {r['contacts']} | "
                 f"{_f(r['E'])} | {_f(r['path_length'])} | {_f(r['final_goal_distance'])} |")
    return L


def _claim_lines(table: dict[str, Any]) -> list[str]:
    """Each of the paper's two claims, under each reading of rho."""
    runs = {(r["experiment"], r["reading"], r["planner"]): r for r in table["runs"]}
    p = table["paper"]
    L = ["", "## What holds, and under which reading", ""]
    for reading in READINGS:
        apf = runs[("local_minimum", reading, "apf")]
        cc = runs[("local_minimum", reading, "apfcc")]
        trapped = apf["status"] != "arrived"
        escaped = cc["status"] == "arrived"
        clean = cc["contacts"] == 0
        verdict = "holds" if trapped and escaped and clean else "does not hold cleanly"
        L.append(
            f"- Local minimum, `{reading}`: APF ends `{apf['status']}` "
            f"{_f(apf['final_goal_distance'])} from the goal with {apf['contacts']} contact(s); "
            f"APF-CC ends `{cc['status']}`"
            + (f" in {cc['steps_to_goal']} steps" if escaped else "")
            + f" with {cc['contacts']} contact(s). The claim that APF-CC escapes the local "
            f"minimum {verdict} under this reading."
            + (f" The trapped APF robot does not rest: it travels {apf['path_length']:.0f} "
               "units back and forth in place (the steep repulsion with v = F at dt = 0.1 "
               "overshoots every step), which is what its E counts."
               if trapped and apf["path_length"] > 2 * 22 else ""))
    for reading in READINGS:
        s = table["smoothness"][reading]
        apf, cc = runs[("smoothness", reading, "apf")], runs[("smoothness", reading, "apfcc")]
        holds = s["ratio"] > 1.0
        L.append(
            f"- Smoothness, `{reading}`: E_APF / E_APF-CC = {s['ratio']:.2f} (paper "
            f"{p['ratio']:.2f}); APF touched the obstacle {apf['contacts']} time(s), APF-CC "
            f"{cc['contacts']}. The claim that APF-CC is smoother "
            f"{'holds' if holds else 'does not hold'} under this reading"
            + (", but only because the APF robot hits the obstacle and slides round it (a "
               "contact): the literal repulsion is too weak to keep it out. In a kinematic "
               "model without rigid bodies its path cuts through the disc, and docs/paper.md "
               "reports E_APF < E_APF-CC there: the claim does not survive a literal reading."
               if apf["contacts"] else "."))
    return L


def _closing_lines() -> list[str]:
    """Caveats, the table of the paper's errors and silences, and the files."""
    L = ["", "Absolute values of E depend on free choices (how force becomes motion, the "
          "sizes, the arrival tolerance); matching them to a few percent would prove nothing. "
          "The ratio and the outcomes are what the reproduction checks.", "",
          "## Where the paper is wrong or silent, and what apfcc2d does", "",
          "| point | the paper | apfcc2d |", "|---|---|---|"]
    for what, paper, ours in CHOICES:
        L.append(f"| {what} | {paper} | {ours} |")
    L += ["", "## Files", "",
          "- Figures 2-5 (paths, obstacle, cone circle R = 4, start, goal; solid: `surface`, "
          "dashed: `center`): " + ", ".join(f"`{v}`" for v in FIGURES.values()),
          "- Figures 6-7 (smoothness experiment, m|a|, m R omega^2 and their sum against "
          "time): " + ", ".join(f"`{v}`" for v in FORCE_FIGURES.values()),
          "- Videos of the smoothness experiment: " + ", ".join(f"`{v}`" for v in VIDEOS.values()),
          "- Every run's metrics and trajectory: `runs/<experiment>-<reading>-<planner>/`",
          "- The numbers of this report: `paper.json`", ""]
    return L

