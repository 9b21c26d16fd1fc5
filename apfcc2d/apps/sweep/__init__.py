"""Many runs: worlds x planners x seeds x parameter values, on local cores or a Dask cluster.

Each run is one row of results.csv, written (atomically) as soon as it finishes, so an
interrupted sweep loses nothing and a rerun into the same folder skips the rows that
finished. A run that raises is a row with its error. Videos, when asked for, come back from
the workers as bytes. ``run_sweep`` is the whole job; the CLI only parses and prints.
"""

from __future__ import annotations

from apfcc2d.apps.sweep.execute import execute
from apfcc2d.apps.sweep.jobs import (
    METRIC_COLUMNS,
    METRIC_FIELDS,
    NA,
    SweepError,
    apply,
    jobs,
    parse_robot_sets,
    parse_seeds,
    parse_sets,
    run_job,
)
from apfcc2d.apps.sweep.results import (
    plot_summary,
    read_results,
    summarize,
    write_results,
    write_summary,
)
from apfcc2d.apps.sweep.run import SweepResult, check_sweep, run_sweep, seedless

__all__ = [
    "METRIC_COLUMNS", "METRIC_FIELDS", "NA", "SweepError", "SweepResult", "apply",
    "check_sweep", "execute", "jobs", "parse_robot_sets", "parse_seeds", "parse_sets",
    "plot_summary", "read_results", "run_job", "run_sweep", "seedless", "summarize",
    "write_results", "write_summary",
]
