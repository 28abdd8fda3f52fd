"""Parameter sweeps: a grid of parameter sets, one run directory per point, one summary table.

A sweep file (TOML) holds base parameters and a grid; every parameter may be swept::

    name = "narrow-pipes"        # optional; default: a hash of the points
    [base]                       # any SimulationParams fields
    bed_height = 30.0
    run_time = 2000.0
    [grid]                       # lists; the points are their Cartesian product
    eta = [0.25, 1.0]
    width = [9, 20]
    seed = [1, 2]

``gravity = "calibrated"`` (in [base] or among the grid values) takes each point's g from the
calibration table of ``lmpgran calibrate`` (keyed by eta, b, k, V, d; any width), set by an
optional ``[calibration]`` table: ``table = "runs/calibrations.csv"`` and the calibration rule,
``cm = 60.0`` (the default) or ``cm_ratio = 2.0``.

Point i is the i-th element of the product in the order the grid lists its names (the last
name varies fastest).  Layout of ``<sweeps root>/<name>/``::

    sweep.toml              the sweep file, copied
    points.csv              point, run_id and the swept values of each point
    runs/<run id>/          the runs (the default runs root; another one may be given)
    sweep_summary.parquet   one row per point: swept values, run_id, status, error, results
    sweep_summary.csv       the same, for humans

Run directories are named by run id alone, so points shared by several sweeps (or runs made
by ``lmpgran run``) are found and reused when the sweeps share a runs root.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from lmpgran.analysis.summary import TABLE_COLUMNS, TABLE_UNITS, table_row
from lmpgran.campaign import store
from lmpgran.campaign.calibrate import CmRule, lookup_gravity
from lmpgran.campaign.executors import Executor, LocalWorkers, cores_of
from lmpgran.campaign.tasks import Task
from lmpgran.engines.lammps import plugin
from lmpgran.errors import MAX_VALUE_TEXT, CalibrationError, LmpgranError, ParameterError, SweepError, one_line
from lmpgran.io import tables
from lmpgran.lifecycle import cost, runner
from lmpgran.lifecycle.progress import ProgressView
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams, limit_from_environment, read_input_text

SWEEP_FILE, POINTS_FILE = store.SWEEP_FILE, store.SWEEP_POINTS_FILE
SUMMARY_FILE, SUMMARY_CSV = store.SUMMARY_FILE, store.SUMMARY_CSV
#: a sweep's or study's name, matched whole (fullmatch): a directory name
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}")
#: default most points of one sweep (the paper's full study has ~300, in 18 sweeps)
DEFAULT_MAX_POINTS = 10_000
#: environment variable overriding DEFAULT_MAX_POINTS
MAX_POINTS_VARIABLE = "LMPGRAN_MAX_SWEEP_POINTS"

#: the gravity value that asks for the calibrated g of each point's (eta, b, k, V, d)
CALIBRATED = "calibrated"
#: defaults of a sweep file's [calibration] table
CALIBRATION_DEFAULTS = {"table": "runs/calibrations.csv"}
#: the names of the calibration rule in a [calibration] table (lmpgran.campaign.calibrate.CmRule)
RULE_KEYS = ("cm", "cm_ratio")


def max_points() -> int:
    """Most points of one sweep: ``$LMPGRAN_MAX_SWEEP_POINTS`` if set, else DEFAULT_MAX_POINTS [-]."""
    return limit_from_environment(MAX_POINTS_VARIABLE, DEFAULT_MAX_POINTS, "points")


def _calibration_settings(table, source: str) -> dict:
    if not isinstance(table, dict):
        raise SweepError(f"{source}: calibration = {table!r}: expected a table [calibration] with table = "
                         "\"<CSV path>\" and cm = <number> or cm_ratio = <number>")
    try:
        rule = CmRule.from_mapping(table)
    except ParameterError as exc:
        raise SweepError(f"{source}: [calibration] {exc}") from None
    unknown = set(table) - set(CALIBRATION_DEFAULTS) - set(RULE_KEYS)
    if unknown:
        raise SweepError(f"{source}: unknown [calibration] keys {sorted(unknown)}; expected table, cm or cm_ratio")
    settings = {**CALIBRATION_DEFAULTS, **table}
    if not isinstance(settings["table"], str) or not settings["table"]:
        raise SweepError(f"{source}: [calibration] table = {settings['table']!r}: expected the path of a "
                         "calibration CSV, as a string")
    return {"table": settings["table"], **rule.to_dict()}


def _calibrated_gravity(values: dict, calibration: dict) -> float:
    """g from the calibration table for the point's parameters (any width: calibrations use a narrow pipe)."""
    probe = SimulationParams.from_mapping({**values, "gravity": 0.0})
    rule = CmRule.from_mapping(calibration)
    if not Path(calibration["table"]).exists():
        name, value = rule.name_and_value
        raise CalibrationError(f"gravity = 'calibrated' but the calibration table {calibration['table']} does "
                               f"not exist: run lmpgran calibrate --eta {probe.eta} --bed-height {probe.bed_height} "
                               f"--{name.replace('_', '-')} {value:g} --table {calibration['table']} first")
    return lookup_gravity(calibration["table"], probe, rule.target(probe.bed_height))


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: base values, grid, and one SimulationParams per point."""

    name: str
    base: dict[str, Any]
    grid: dict[str, tuple]
    points: tuple[SimulationParams, ...]
    text: str                        # the sweep file's TOML text

    def __repr__(self) -> str:
        grid = ", ".join(f"{name}={list(values)}" for name, values in self.grid.items())
        return f"Sweep({self.name!r}, {len(self.points)} points, grid: {grid})"

    @classmethod
    def from_toml(cls, path: str | Path) -> "Sweep":
        """Load and validate a sweep file."""
        try:
            text = read_input_text(path)
        except ParameterError as exc:
            raise SweepError(f"sweep file {path}: expected {exc.accepted}") from None
        return cls.from_text(text, source=str(path))

    @classmethod
    def from_text(cls, text: str, source: str = "<sweep>") -> "Sweep":
        """Validate a sweep given as TOML text (:meth:`from_grid`); its ``text`` is that text."""
        source = one_line(source, limit=4 * MAX_VALUE_TEXT)        # a file path, whole unless very long
        try:
            data = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
            raise SweepError(f"{source}: not valid TOML ({exc})") from None
        unknown = set(data) - {"name", "base", "grid", "calibration"}
        if unknown:
            raise SweepError(f"{source}: unknown top-level keys {sorted(unknown)}; "
                             "expected name, [base], [grid], [calibration]")
        sweep = cls.from_grid(data.get("name"), data.get("base", {}), data.get("grid", {}), data.get("calibration"),
                              source=source)
        return dataclasses.replace(sweep, text=text)        # the file as written, comments and all

    @classmethod
    def from_grid(cls, name: str | None, base: dict[str, Any], grid: dict[str, Sequence],
                  calibration: dict[str, Any] | None = None, source: str = "<sweep>") -> "Sweep":
        """Validate a sweep given as a sweep file's parts; every point is built (and checked) here.

        ``name`` None names it by a hash of its points; ``calibration`` is the [calibration]
        table.  Its ``text`` is the equivalent sweep file (see :func:`sweep_file_text`).  The
        number of points is checked against :func:`max_points` before any is built.
        """
        if name is not None and not (isinstance(name, str) and NAME.fullmatch(name)):
            raise SweepError(f"{source}: name = {name!r}: expected at most 100 letters, digits and _ . + - "
                             "(no spaces, slashes or line breaks), starting with a letter or digit")
        settings = _calibration_settings(calibration if calibration is not None else {}, source)
        for section, table in (("base", base), ("grid", grid)):
            if not isinstance(table, dict):
                raise SweepError(f"{source}: {section} = {table!r}: expected a table [{section}] of "
                                 + ("name = value lines" if section == "base" else "name = [values] lines"))
        base, grid = dict(base), dict(grid)
        for key, value in base.items():
            if isinstance(value, (list, tuple)):
                raise SweepError(f"{source}: [base] {one_line(key)} = {value!r} is a list; swept values go under [grid]")
        for key, values in grid.items():
            if not isinstance(values, (list, tuple)) or not values:
                raise SweepError(f"{source}: [grid] {one_line(key)} = {values!r}: expected a non-empty list")
            if key in base:
                raise SweepError(f"{source}: '{one_line(key)}' is in both [base] and [grid]; keep one")
        n_points, limit = math.prod(len(values) for values in grid.values()), max_points()
        if n_points > limit:
            raise SweepError(f"{source}: the grid has {n_points} points ("
                             + " x ".join(f"{len(v)} {one_line(k)}" for k, v in grid.items())
                             + f"): expected at most {limit} ({MAX_POINTS_VARIABLE}); split the sweep")
        points, seen = [], {}
        for index, combination in enumerate(itertools.product(*grid.values())):
            swept = dict(zip(grid, combination))
            values = {**base, **swept}
            try:
                if values.get("gravity") == CALIBRATED:
                    values["gravity"] = _calibrated_gravity(values, settings)
                params = SimulationParams.from_mapping(values)
            except (ParameterError, CalibrationError) as exc:
                raise SweepError(f"{source}: grid point {index} ({_describe(swept)}): {exc}") from exc
            if params.run_id in seen:
                raise SweepError(f"{source}: grid points {seen[params.run_id]} and {index} ({_describe(swept)}) "
                                 f"are the same parameter set (run id {params.run_id}); remove the duplicate value")
            seen[params.run_id] = index
            points.append(params)
        if name is None:
            name = hashlib.sha256("\n".join(p.run_id for p in points).encode()).hexdigest()[:12]
        grid = {k: tuple(v) for k, v in grid.items()}
        return cls(name=name, base=base, grid=grid, points=tuple(points),
                   text=sweep_file_text(name, base, grid, calibration))

    @property
    def swept(self) -> list[str]:
        """Names of the swept parameters, in grid order."""
        return list(self.grid)

    def swept_values(self, index: int) -> dict[str, Any]:
        """The swept parameters of point ``index``, as validated (floats as floats)."""
        return {name: getattr(self.points[index], name) for name in self.grid}

    def points_frame(self) -> pd.DataFrame:
        """point, run_id and the swept values of every point."""
        return pd.DataFrame([{"point": i, "run_id": p.run_id, **self.swept_values(i)}
                             for i, p in enumerate(self.points)])


@dataclass(frozen=True)
class RunSummary:
    """A per-run analysis: the summary columns it fills, and the function computing them from a complete run."""

    columns: tuple[str, ...]
    compute: Callable[[RunDirectory], Sequence[float]]


def second_half_statistics(run_dir: RunDirectory) -> tuple[float, float, float, float]:
    """Mean and std of CM_y [d] and of L_net [d^2/tau], the L of the analyses, over samples at t >= run_time/2."""
    series = run_dir.series()
    late = series[series["time"] >= 0.5 * run_dir.params().run_time]
    return late["cm_y"].mean(), late["cm_y"].std(), late["L_net"].mean(), late["L_net"].std()


#: what lmpgran analyze reports, as summary columns (lmpgran.analysis.summary)
ANALYSIS_COLUMNS = TABLE_COLUMNS


def analysis_results(run_dir: RunDirectory) -> tuple:
    """The table columns of the run's default analysis with the measured e' (:func:`lmpgran.campaign.store.result_row`;
    NaN where a run is too short), and the reason in the last column when the analysis could not be made."""
    params = run_dir.params()
    try:
        settings = store.default_analysis(params)
    except LmpgranError as exc:            # e' could not be measured: no analysis, and why
        empty = table_row(None)
        return tuple(empty[name] for name in ANALYSIS_COLUMNS) + (str(exc),)
    row = store.result_row(params, run_dir, settings)
    return tuple(row[name] for name in ANALYSIS_COLUMNS) + (row["analysis_error"],)


#: analyses that fill the summary table's result columns; append a RunSummary to add columns
SUMMARIES: tuple[RunSummary, ...] = (
    RunSummary(("cm_y_mean", "cm_y_std", "L_net_mean", "L_net_std"), second_half_statistics),
    RunSummary(ANALYSIS_COLUMNS + ("analysis_error",), analysis_results),
)


def summary_table(sweep: Sweep, run_dirs: Sequence[RunDirectory], states: Sequence[tuple[str, str | None]],
                  summaries: Sequence[RunSummary] = SUMMARIES) -> pd.DataFrame:
    """One row per point: point, swept values, run_id, status, error, then every summary's columns.

    ``states`` holds (status, error) per point; summaries are computed for complete points
    only, the others get NaN.
    """
    rows = []
    for index, (run_dir, (status, error)) in enumerate(zip(run_dirs, states)):
        row = {"point": index, **sweep.swept_values(index), "run_id": sweep.points[index].run_id,
               "status": status, "error": error}
        for summary in summaries:
            values = summary.compute(run_dir) if status == "complete" else [float("nan")] * len(summary.columns)
            row.update(zip(summary.columns, values))
        rows.append(row)
    return pd.DataFrame(rows)


def write_summary(frame: pd.DataFrame, directory: str | Path) -> Path:
    """Write the summary as sweep_summary.parquet and .csv in ``directory``; return the Parquet path."""
    directory = Path(directory)
    units = {**tables.parameter_units(), **TABLE_UNITS, "point": "-", "cm_y_mean": "d", "cm_y_std": "d",
             "L_net_mean": "d^2/tau", "L_net_std": "d^2/tau"}
    tables.write_parquet(frame, directory / SUMMARY_FILE, units)
    frame.to_csv(directory / SUMMARY_CSV, index=False)
    return directory / SUMMARY_FILE


def prepare_directory(sweep: Sweep, directory: str | Path) -> Path:
    """Create the sweep directory with sweep.toml and points.csv; refuse one holding another sweep."""
    directory = Path(directory)
    points = sweep.points_frame()
    existing = directory / POINTS_FILE
    if existing.exists():
        try:
            run_ids = pd.read_csv(existing, dtype=str)["run_id"].tolist()
        except (OSError, ValueError, KeyError) as exc:         # pandas' parser errors are ValueErrors
            raise SweepError(f"{existing} is not a points table written by lmpgran ({exc}); remove it or give "
                             "this sweep another name") from None
        if run_ids != points["run_id"].tolist():
            raise SweepError(f"{directory} holds a different sweep (other points); give this sweep another name")
    directory.mkdir(parents=True, exist_ok=True)
    _write_if_changed(directory / SWEEP_FILE, sweep.text)
    _write_if_changed(directory / POINTS_FILE, points.to_csv(index=False))
    return directory


def run_sweep(sweep: Sweep, sweeps_root: str | Path = "sweeps", runs_root: str | Path | None = None,
              workers: int | None = None, engine: str = "python", progress: bool | None = None,
              say: Callable[[str], None] | None = None, executor: Executor | None = None) -> pd.DataFrame:
    """Run every point not yet complete, in parallel worker processes (or as Slurm tasks), and write
    the summary.

    Each point is ``runner.run`` in a fresh process of its own, so complete points are
    skipped, interrupted ones resume from their latest restart file, and failed ones are tried
    again.  A point that fails (LAMMPS error, lost atoms, a crashed worker) is recorded with
    its error and never stops the others.

    Parameters
    ----------
    sweeps_root : directory of the sweep directories; this sweep's is ``<sweeps_root>/<name>``.
    runs_root : where the run directories go (default ``<sweep directory>/runs``).
    workers : parallel points (default ``os.cpu_count()``); each LAMMPS run uses one core.
    engine : 'python', 'lmp' or 'reference', as for :func:`lmpgran.lifecycle.runner.run`.
    progress : progress over the points: True a bar, False none, None (default) a bar on a terminal
        and lines elsewhere.
    say : where the plan (points to run, atom-steps, estimated time) goes before anything runs.
    executor : what runs the points (:mod:`lmpgran.campaign.executors`: job steps inside a Slurm
        allocation, Slurm waves); None (default): ``workers`` local processes.

    Returns
    -------
    The summary table (also written to the sweep directory).
    """
    if engine not in runner.ENGINES:
        raise ParameterError("engine", engine, "one of " + ", ".join(runner.ENGINES))
    if workers is None:
        workers = (os.cpu_count() or 1) if executor is None else cores_of(executor)
    if not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "a whole number >= 1")
    if executor is not None and workers != cores_of(executor):
        raise ParameterError("workers", workers, f"no value beside an executor (it runs {cores_of(executor)} at once)")
    directory = prepare_directory(sweep, Path(sweeps_root) / sweep.name)
    runs_root = Path(runs_root) if runs_root is not None else directory / store.RUNS_DIR
    run_dirs = [RunDirectory.for_params(p, runs_root, engine) for p in sweep.points]
    pending = [i for i, run_dir in enumerate(run_dirs) if not run_dir.is_complete]
    if say is not None:
        rate, measured = cost.measured_throughput(runs_root)
        say(cost.plan_text(f"sweep {sweep.name}: {len(pending)} of {len(run_dirs)} points to run",
                           sum(cost.atom_steps(sweep.points[i]) for i in pending), min(workers, max(len(pending), 1)),
                           rate, measured))
    errors: dict[int, str] = {}
    if pending and engine != "reference":
        plugin.ensure_wheel_plugin()          # once here, not in every worker at the same time
    tasks = {sweep.points[i].run_id: (i, Task(sweep.points[i], str(runs_root), None, "point", engine)) for i in pending}
    with ProgressView(len(run_dirs), len(run_dirs) - len(pending), "point", f"sweep {sweep.name}", progress) as bar:
        def look(running: set[str]) -> list[Task]:
            return [task for run_id, (i, task) in tasks.items() if run_id not in running and i not in ended]

        def done(task: Task, error: str | None) -> None:
            index = tasks[task.params.run_id][0]
            ended.add(index)
            if error:
                errors[index] = error
            bar.update()

        ended: set[int] = set()          # points that ended, complete or failed: not given out again
        (executor or LocalWorkers(min(workers, max(len(pending), 1)))).run(look, done, directory)
    states = [_local_state(run_dir, errors.get(i)) for i, run_dir in enumerate(run_dirs)]
    frame = summary_table(sweep, run_dirs, states)
    write_summary(frame, directory)
    return frame


def _local_state(run_dir: RunDirectory, worker_error: str | None) -> tuple[str, str | None]:
    status = run_dir.status()
    if worker_error is None:
        return status["state"], status.get("error")
    return "failed", worker_error


def sweep_file_text(name: str, base: dict[str, Any], grid: dict[str, Sequence],
                    calibration: dict[str, Any] | None = None) -> str:
    """The sweep file (TOML) of a name, [base] values, [grid] lists and an optional [calibration] table."""
    document = {"name": name, "base": base, "grid": {key: list(values) for key, values in grid.items()}}
    try:
        return store.toml_text(document if calibration is None else {**document, "calibration": calibration})
    except TypeError as exc:           # a value TOML has no type for
        raise SweepError(f"sweep {name}: {exc}; a sweep file holds numbers, strings, booleans and lists") from None


def _describe(values: dict[str, Any]) -> str:
    return ", ".join(f"{one_line(name)}={value!r}" for name, value in values.items()) or "base only"


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
