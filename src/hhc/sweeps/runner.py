"""Running a what-if sweep: every point's limits and simulation metrics, resumably.

Each point is the sweep's scenario case with the point's keys set on top (the ``--set``
mechanism, so a swept key wins over the case's own). Per point:

- **limits** of the feedback loop on the case's linear plant with the exact delay: for a
  named design :meth:`hhc.controllers.design.Design.figures`, for gains
  :func:`hhc.analysis.limits.analyze_loop` (``stable``, ``bandwidth_hz`` at |S| = 0 dB,
  ``bandwidth_3db_hz`` at |S| = -3 dB, ``ms``, ``delay_margin_s``);
- **simulation** of the case (:func:`hhc.scenarios.run_scenario`): ``rms_error_m``,
  ``max_error_m``, ``share_outside_band``, ``strikes``, ``diverged``, ``diverged_at_s``,
  ``peak_cylinder_velocity_m_s``;
- **step** of the run: ``dt_s`` (s, the integration step; with ``dt_s = "auto"`` the one
  chosen for the point) and ``tol_m`` (m, the tolerance it was chosen for; empty for a
  fixed step). A sweep that sweeps ``dt_s`` or ``tol_m`` itself has that column once, the
  swept one.

Rows go to ``DIR/<name>.csv`` as each point finishes, one ``write`` and ``flush`` per row,
so a killed sweep leaves whole rows only (an incomplete last line is dropped on resume).
A restart skips the finished point indices; the final table is always read back from the
CSV and sorted by point index, so a resumed sweep, an uninterrupted one and one run on a
Dask cluster give the same table (every noise source is seeded by the scenario). The
table is also written as ``DIR/<name>.parquet``.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
from collections.abc import Callable, Iterator
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from hhc.errors import InputError
from hhc.io import decode_text
from hhc.params.io import machine_from_mapping
from hhc.scenarios import load_scenario
from hhc.scenarios.case import Case, build_case
from hhc.scenarios.runner import run_case
from hhc.scenarios.schema import Scenario
from hhc.sweeps.schema import SweepSpec
from hhc.sweeps.store import (
    append_row,
    check_fingerprint,
    fingerprint,
    sweep_lock,
    write_fingerprint,
)
from hhc.sweeps.workers import worker_pool

__all__ = [
    "LIMIT_METRICS",
    "RUN_METRICS",
    "STEP_COLUMNS",
    "SweepPlan",
    "SweepRun",
    "plan_sweep",
    "evaluate_point",
    "run_sweep",
    "read_table",
]

#: Columns of the loop analysis, in table order.
LIMIT_METRICS = ("stable", "bandwidth_hz", "bandwidth_3db_hz", "ms", "delay_margin_s")
#: Columns of the simulated run (keys of :meth:`hhc.scenarios.runner.CaseResult.summary`).
RUN_METRICS = (
    "rms_error_m",
    "max_error_m",
    "share_outside_band",
    "strikes",
    "diverged",
    "diverged_at_s",
    "peak_cylinder_velocity_m_s",
)

#: Columns of the run's integration step: ``dt_s`` (s, chosen per point with ``dt_s =
#: "auto"``) and ``tol_m`` (m, the tolerance it was chosen for; empty for a fixed step).
STEP_COLUMNS = ("dt_s", "tol_m")

#: Called with (points finished, points in the sweep) after every point.
Progress = Callable[[int, int], None]


@dataclass(frozen=True, eq=False)
class SweepPlan:
    """A validated sweep: the scenario, the case and every point's swept keys."""

    spec: SweepSpec
    source: str
    scenario: Scenario
    scenario_source: str
    case: str
    points: tuple[dict[str, Any], ...]

    @property
    def fixed_overrides(self) -> dict[str, Any]:
        """Keys every point sets besides the swept ones (the sweep's ``set`` table and controller design)."""
        return _fixed(self.spec)

    def overrides(self, index: int) -> dict[str, Any]:
        """All keys point ``index`` sets on top of the case."""
        return {**self.fixed_overrides, **self.points[index]}

    @property
    def step_columns(self) -> list[str]:
        """The step columns of :data:`STEP_COLUMNS` that are not swept keys (a swept
        ``dt_s`` or ``tol_m`` is its parameter's column)."""
        return [c for c in STEP_COLUMNS if c not in self.spec.paths]

    @property
    def metric_columns(self) -> list[str]:
        """What each point's evaluation adds to its swept keys: limits, run metrics, step."""
        return [*LIMIT_METRICS, *RUN_METRICS, *self.step_columns]

    @property
    def columns(self) -> list[str]:
        """The table's columns: point index, swept keys, limits, run metrics, step."""
        return ["point", *self.spec.paths, *self.metric_columns]


def plan_sweep(
    spec: SweepSpec, source: str = "sweep file", confirmed: bool = False, workers: int = 2
) -> SweepPlan:
    """Resolve the scenario and case and validate every point before anything runs.

    The sweep's size is checked first, before any point is made
    (:func:`hhc.resources.check_sweep_size`: more than 1e5 points need ``confirmed``, more
    than 5e6 are refused, each with the size and the estimated time on ``workers``). Each
    parameter is then checked alone on the scenario (an unknown key path fails here with
    the scenario's own message), then every point's keys on the case, machine keys
    included. Raises :class:`InputError`.
    """
    scenario, scenario_source = load_scenario(spec.scenario)
    if scenario.experiment != "time":
        raise InputError(
            f"{source}: scenario = {spec.scenario!r} is a {scenario.experiment!r} experiment; "
            "expected a time experiment (the sweep reads the run's error metrics)"
        )
    fixed = _fixed(spec)
    from hhc.resources import AUTO_STEP_RUNS, check_sweep_size

    try:
        _, base = scenario.case_spec(scenario_source, fixed, spec.case)
        steps = base.duration_s / base.dt_s if base.experiment == "time" else 0.0
        steps *= AUTO_STEP_RUNS if base.dt_auto else 1.0  # the step search's runs
    except InputError:
        steps = 0.0  # the checks below name the bad key
    check_sweep_size(source, spec.n_points, steps, workers, confirmed)
    points = spec.points()
    if spec.fixed:  # together: machine keys can depend on each other (I_h on m_h)
        try:
            checked, label = load_scenario(spec.scenario, spec.fixed)
            machine_from_mapping(checked.machine, source=f"{label}: [machine]")
        except InputError as err:
            raise InputError(f"{source}: key 'set' {sorted(spec.fixed)}: {err}") from None
    for i, p in enumerate(spec.parameters):
        first = points[0][p.path]
        try:
            checked, label = load_scenario(spec.scenario, {**spec.fixed, p.path: first})
            machine_from_mapping(checked.machine, source=f"{label}: [machine]")
        except InputError as err:
            raise InputError(f"{source}: key 'parameters.{i}.path' = {p.path!r}: {err}") from None
    case, _ = scenario.case_spec(scenario_source, fixed, spec.case)
    for index, point in enumerate(points):
        try:
            _, case_spec = scenario.case_spec(scenario_source, {**fixed, **point}, case)
            machine_from_mapping(case_spec.machine, source=f"{scenario_source}: [machine]")
        except InputError as err:
            raise InputError(f"{source}: point {index} {point}: {err}") from None
    return SweepPlan(spec, source, scenario, scenario_source, case, tuple(points))


def _fixed(spec: SweepSpec) -> dict[str, Any]:
    return {
        **spec.fixed,
        **({} if spec.controller is None else {"controller.design": spec.controller}),
    }


def _finite_or_nan(x: Any) -> float:
    return float("nan") if x is None else float(x)


def loop_limits(build: Case) -> dict[str, Any]:
    """Stability, bandwidths (Hz), Ms and delay margin (s) of the case's feedback loop on
    its linear plant with the exact delay; NaN but ``stable`` for an unstable loop."""
    f = build.loop_figures()
    values = (f.stable, f.bandwidth_hz, f.bandwidth_3db_hz, f.ms, f.delay_margin_s)
    stable, *rest = values
    # an unstable loop has no bandwidth, Ms or margin to speak of (``-`` in ``hhc limits``)
    rest = [_finite_or_nan(v) if stable else math.nan for v in rest]
    return dict(zip(LIMIT_METRICS, (bool(stable), *rest), strict=False))


def evaluate_point(
    scenario: Scenario, source: str, case: str, overrides: dict[str, Any]
) -> dict[str, Any]:
    """Limits, simulation metrics and step (``dt_s``, ``tol_m``: see :data:`STEP_COLUMNS`)
    of one point (a pure function of its arguments, so it runs the same in this process, a
    worker process or on a Dask worker)."""
    _, case_spec = scenario.case_spec(source, overrides, case)
    built = build_case(case, case_spec, source)
    limits = loop_limits(built)
    summary = run_case(built).summary()
    step = {
        "dt_s": built.step.dt_s,
        "tol_m": None if built.step_choice is None else built.step_choice.tol_m,
    }
    return {**limits, **{k: summary[k] for k in RUN_METRICS}, **step}


def _point_task(
    scenario: Scenario, source: str, case: str, index: int, overrides: dict[str, Any]
) -> tuple[int, dict[str, Any]]:
    return index, evaluate_point(scenario, source, case, overrides)


def _cell(value: Any) -> Any:
    """How a value is written: None empty, floats by repr (round trip, 'inf', 'nan')."""
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float):
        return repr(value)
    return repr(float(value))


def _line(values: list[Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_cell(v) for v in values])
    return buf.getvalue()


def _row(plan: SweepPlan, index: int, metrics: dict[str, Any]) -> list[Any]:
    point = plan.points[index]
    return [
        index,
        *(point[p] for p in plan.spec.paths),
        *(metrics[k] for k in plan.metric_columns),
    ]


def _finished(plan: SweepPlan, csv_path: Path) -> set[int]:
    """Point indices already in the CSV; drops an incomplete last line and refuses a
    file written by another sweep (other columns, or other values at an index)."""
    if not csv_path.exists():
        return set()
    raw = csv_path.read_bytes()
    whole = raw[: raw.rfind(b"\n") + 1]
    if len(whole) != len(raw):  # a kill during the last write: drop the partial row
        with open(csv_path, "r+b") as fh:
            fh.truncate(len(whole))
    lines = decode_text(whole, f"{plan.source}: sweep table {csv_path}").splitlines()
    header = _line(plan.columns).rstrip("\n")
    if not lines:
        return set()
    # the table of an hhc before the step columns: its rows cannot say their step
    before_step = _line([c for c in plan.columns if c not in plan.step_columns]).rstrip("\n")
    if plan.step_columns and lines[0] == before_step:
        raise InputError(
            f"{plan.source}: {csv_path} was written by an older hhc, without the columns "
            f"{', '.join(plan.step_columns)} (each row's integration step); expected a table "
            "with them: pass --restart to start a new table, or choose another --out"
        )
    if lines[0] != header:
        raise InputError(
            f"{plan.source}: {csv_path} has the columns {lines[0]!r}, not this sweep's {header!r}; "
            "expected the table of the same sweep (remove it or choose another --out)"
        )
    done: set[int] = set()
    n_params = len(plan.spec.paths)
    for number, cells in enumerate(csv.reader(lines[1:]), start=2):
        index = int(cells[0]) if cells and cells[0].isdigit() else -1
        if len(cells) != len(plan.columns) or not 0 <= index < len(plan.points):
            raise InputError(
                f"{plan.source}: {csv_path} line {number} is not a row of this sweep; "
                "expected the table of the same sweep (remove it or choose another --out)"
            )
        expected = _line(_row(plan, index, dict.fromkeys(plan.metric_columns)))
        if next(csv.reader([expected]))[1 : 1 + n_params] != cells[1 : 1 + n_params]:
            raise InputError(
                f"{plan.source}: {csv_path} line {number}: point {index} has other parameter values "
                f"than this sweep's {plan.points[index]}; expected the table of the same sweep"
            )
        done.add(index)
    return done


def read_table(csv_path: str | Path) -> pd.DataFrame:
    """The sweep table from its CSV: one row per point index, sorted, floats exact."""
    # pandas 3 parses floats exactly by default and deprecates the option pandas 2 needs
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    df = pd.read_csv(csv_path, **exact)
    return df.drop_duplicates("point").sort_values("point", kind="stable").reset_index(drop=True)


@dataclass(frozen=True, eq=False)
class SweepRun:
    """The outcome of :func:`run_sweep`: the table and where it was written."""

    plan: SweepPlan
    table: pd.DataFrame
    csv_path: Path
    parquet_path: Path | None
    ran: int
    skipped: int

    @property
    def complete(self) -> bool:
        return len(self.table) == len(self.plan.points)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the table's rows with NaN and inf as ``None``."""
        rows = [
            {
                k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in r.items()
            }
            for r in self.table.astype(object).to_dict("records")
        ]
        return {
            "name": self.plan.spec.name,
            "scenario": self.plan.scenario.name,
            "case": self.plan.case,
            "controller": self.plan.spec.controller,
            "mode": self.plan.spec.mode,
            "parameters": self.plan.spec.paths,
            "n_points": len(self.plan.points),
            "ran": self.ran,
            "skipped": self.skipped,
            "complete": self.complete,
            "csv": str(self.csv_path),
            "parquet": None if self.parquet_path is None else str(self.parquet_path),
            "rows": rows,
        }


def _results_local(
    plan: SweepPlan, todo: list[int], workers: int, close_fds: tuple[int, ...] = ()
) -> Iterator[tuple[int, dict[str, Any]]]:
    args = (plan.scenario, plan.scenario_source, plan.case)
    if workers == 1:
        for i in todo:
            yield _point_task(*args, i, plan.overrides(i))
        return
    pool = worker_pool(workers, close_fds)
    try:
        futures = [pool.submit(_point_task, *args, i, plan.overrides(i)) for i in todo]
        for fut in as_completed(futures):  # each point as it finishes, in any order
            yield fut.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _results_dask(
    plan: SweepPlan, todo: list[int], client: Any
) -> Iterator[tuple[int, dict[str, Any]]]:
    from dask.distributed import as_completed as dask_completed

    args = (plan.scenario, plan.scenario_source, plan.case)
    futures = [client.submit(_point_task, *args, i, plan.overrides(i), pure=False) for i in todo]
    try:
        for fut in dask_completed(futures):
            yield fut.result()
    finally:
        client.cancel(futures)


#: Seconds to wait for a Dask scheduler to answer.
SCHEDULER_TIMEOUT_S = 10.0


def connect_scheduler(address: str) -> Any:
    """A Dask ``Client`` on ``address``; a malformed or unreachable address is one line."""
    import re

    if not re.fullmatch(r"(tcp|tls|inproc|ws|wss|ucx)://[^\s/:]+(:\d{1,5})?", address or ""):
        raise InputError(
            f"--scheduler = {address!r}: expected the address of a Dask scheduler, "
            "tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)"
        )
    from dask.distributed import Client

    try:
        return Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as err:
        reason = " ".join(str(err).split())[:200] or type(err).__name__
        raise InputError(
            f"--scheduler = {address!r}: no Dask scheduler answered within "
            f"{SCHEDULER_TIMEOUT_S:g} s ({reason}); expected a running scheduler at that address"
        ) from None


def run_sweep(
    plan: SweepPlan,
    out_dir: str | Path,
    workers: int = 2,
    scheduler: str | None = None,
    progress: Progress | None = None,
    max_points: int | None = None,
    restart: bool = False,
) -> SweepRun:
    """Run the points not yet in ``out_dir/<name>.csv`` and write the table.

    Parameters
    ----------
    plan : SweepPlan
        From :func:`plan_sweep`.
    out_dir : path
        Directory of ``<name>.csv`` (appended, flushed and fsynced row by row as each point
        finishes), its fingerprint ``<name>.fingerprint.json``, its lock ``<name>.lock``
        and ``<name>.parquet``.
    workers : int
        Local worker processes (1: in this process). Ignored with ``scheduler``. Workers
        end when this process ends.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://HOST:PORT``) to run the points on.
    progress : callable, optional
        ``progress(finished, total)`` after each point.
    max_points : int, optional
        Run at most this many new points, then stop (the sweep is resumed by a later call);
        the Parquet table is written only when the sweep is complete.
    restart : bool
        Discard an existing table of this name and start a new one (otherwise a table made
        under another fingerprint is refused, see :mod:`hhc.sweeps.store`).

    Returns
    -------
    SweepRun
    """
    if workers < 1:
        raise InputError(f"--workers = {workers}: expected a whole number >= 1")
    if max_points is not None and max_points < 0:
        raise InputError(f"max_points = {max_points}: expected a whole number >= 0")
    from hhc.output import check_out_dir, replace_atomically

    out = Path(out_dir)
    check_out_dir(out, "--out")
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / f"{plan.spec.name}.csv"
    parts = fingerprint(plan.spec, plan.scenario)
    total = len(plan.points)
    with contextlib.ExitStack() as stack:
        # the scheduler is reached before anything is written: a bad address is one line
        client = stack.enter_context(connect_scheduler(scheduler)) if scheduler else None
        lock_fd = stack.enter_context(sweep_lock(csv_path, plan.source))
        if restart:
            csv_path.unlink(missing_ok=True)
            (out / f"{plan.spec.name}.parquet").unlink(missing_ok=True)
        check_fingerprint(csv_path, parts, plan.source)
        done = _finished(plan, csv_path)
        todo = [i for i in range(total) if i not in done]
        if max_points is not None:
            todo = todo[:max_points]
        if not done:
            write_fingerprint(csv_path, parts)
        with open(csv_path, "a", encoding="utf-8", newline="") as fh:
            if fh.tell() == 0:
                append_row(fh, _line(plan.columns))
            if progress:
                progress(len(done), total)
            if todo:
                results = (
                    _results_dask(plan, todo, client)
                    if client is not None
                    else _results_local(plan, todo, workers, close_fds=(lock_fd,))
                )
                for n, (index, metrics) in enumerate(results, start=1):
                    append_row(fh, _line(_row(plan, index, metrics)))  # whole rows only
                    if progress:
                        progress(len(done) + n, total)
        table = read_table(csv_path)
        parquet_path = None
        if len(table) == total:
            parquet_path = out / f"{plan.spec.name}.parquet"
            replace_atomically(parquet_path, lambda tmp: table.to_parquet(tmp, index=False))
    return SweepRun(plan, table, csv_path, parquet_path, len(todo), len(done))
