"""What-if sweeps: vary scenario keys over a grid or a seeded random sample and
tabulate, per point, the loop's limits (bandwidth, Ms, delay margin with the exact delay)
and the simulated run's errors.

``load_sweep("delay-v1")`` reads a shipped sweep file (``data/delay-v1.toml``), any other
string is a path; :func:`plan_sweep` validates every point before anything runs;
:func:`run_sweep` runs the points (in this process, a process pool or on a Dask cluster)
and writes the resumable CSV table and its Parquet copy.
"""

from __future__ import annotations

from hhc.sweeps.runner import (
    LIMIT_METRICS,
    RUN_METRICS,
    STEP_COLUMNS,
    SweepPlan,
    SweepRun,
    evaluate_point,
    plan_sweep,
    read_table,
    run_sweep,
)
from hhc.sweeps.schema import ParameterSpec, SweepSpec, load_sweep, parse_sweep, shipped_sweeps

__all__ = [
    "LIMIT_METRICS",
    "RUN_METRICS",
    "STEP_COLUMNS",
    "ParameterSpec",
    "SweepSpec",
    "SweepPlan",
    "SweepRun",
    "load_sweep",
    "parse_sweep",
    "shipped_sweeps",
    "plan_sweep",
    "evaluate_point",
    "run_sweep",
    "read_table",
]
