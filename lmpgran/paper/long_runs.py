"""Claim II's long runs: the widths around a* run long enough to count the switches between states.

After a preset's widths (grid or search) the bracket of a* of each (b, eta) is known
(:func:`lmpgran.paper.estimators.transition_widths`: the widest 1D width, the narrowest that is
not).  At each b of :class:`LongRunSettings`, for the sweep eta just below eta* and the one just
above it, both ends of that bracket are run again from the start for ``run_time``, with the
parameters and seed of the run they repeat (so the same dynamics) but their length and, where the
settings say, their sampling, and analysed like every run: the two-state
model (:mod:`lmpgran.analysis.two_state`) gives each its dwells, occupancy, switching rate and the
solid fraction in each state, which the checks of claim II read (:mod:`lmpgran.paper.claims`).
A run that switches but holds fewer than ``target_dwells`` complete dwells in a state goes on by
another ``run_time`` (:func:`needs_longer`), up to ``max_run_time``.

Directory: ``<preset>/long/runs/<run id>/``; ``long_runs.parquet`` and ``.csv`` in the preset's
directory hold one row per long run.

Units: lengths [d], eta [1/tau], times [tau].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from lmpgran.analysis import run_analysis
from lmpgran.analysis.base import is_number
from lmpgran.analysis.summary import TABLE_UNITS
from lmpgran.campaign import store
from lmpgran.campaign.executors import Executor, failed
from lmpgran.campaign.tasks import Task
from lmpgran.errors import ParameterError
from lmpgran.io import tables
from lmpgran.lifecycle import cost, runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams
from lmpgran.paper.estimators import transition_widths

#: the long runs' directory in a preset's, and their table there
LONG_DIR, LONG_TABLE, LONG_CSV = "long", "long_runs.parquet", "long_runs.csv"
#: a* assumed before the widths are run, as a multiple of b (for the plan only) [-]
PLANNED_WIDTH_RATIO = 0.8
#: the columns a long run's row adds to :func:`lmpgran.campaign.store.result_row`'s
LONG_COLUMNS = {"side": "-", "repeats": "-", "run_time": "tau", "target_dwells": "-"}
#: the outputs' intervals a long run may set apart from the width run it repeats (none changes the dynamics)
SAMPLING = ("dump_interval", "profile_interval", "structure_interval")


@dataclass(frozen=True)
class LongRunSettings:
    """Which long runs a preset makes for claim II.

    Attributes
    ----------
    bed_heights : tuple of float
        b of the long runs [d] (each a b of the preset).
    run_time : float
        Length of each long run, and of each segment it goes on by [tau].
    target_dwells : int
        Complete dwells in each state the claim asks for: a run that switches with fewer in a state
        goes on, and one still short at ``max_run_time`` is reported as too short [-].
    max_run_time : float, optional
        The longest a run goes on to [tau] (default ``run_time``: never longer).
    dump_interval, profile_interval, structure_interval : float, optional
        The long runs' output intervals [tau] (0: none), each by default the width run's.  With the
        solid structure in situ (``structure_interval``) the two-state model's second signal needs no
        dump, so a long run can dump rarely: a run cut off between sessions then packs small.
    """

    bed_heights: tuple[float, ...]
    run_time: float
    target_dwells: int = 20
    max_run_time: float | None = None
    dump_interval: float | None = None
    profile_interval: float | None = None
    structure_interval: float | None = None

    def __post_init__(self):
        if not self.bed_heights or not all(is_number(b) and b > 0 for b in self.bed_heights):
            raise ParameterError("bed_heights", self.bed_heights, "one or more b > 0 [d]")
        if not (is_number(self.run_time) and self.run_time > 0):
            raise ParameterError("run_time", self.run_time, "a time > 0 [tau]")
        if not (isinstance(self.target_dwells, int) and not isinstance(self.target_dwells, bool)
                and self.target_dwells >= 1):
            raise ParameterError("target_dwells", self.target_dwells, "a whole number >= 1")
        if self.max_run_time is not None and not (is_number(self.max_run_time) and self.max_run_time >= self.run_time):
            raise ParameterError("max_run_time", self.max_run_time, f"a time >= run_time = {self.run_time:g} [tau]")
        for name in SAMPLING:
            value = getattr(self, name)
            if value is not None and not (is_number(value) and value >= 0):
                raise ParameterError(name, value, "an interval >= 0 [tau] (0: no such output), or None: the width run's")

    @property
    def longest(self) -> float:
        """The longest a long run goes on to [tau]."""
        return float(self.run_time if self.max_run_time is None else self.max_run_time)

    def long_params(self, short: SimulationParams) -> SimulationParams:
        """The long run of the width run ``short``: :attr:`longest` long, sampled as these settings say."""
        sampling = {name: float(value) for name in SAMPLING if (value := getattr(self, name)) is not None}
        return short.replace(run_time=self.longest, **sampling)


@dataclass(frozen=True)
class LongRun:
    """One long run: ``side`` of eta* ("below" or "above"), its parameters (run_time: the longest it
    may go on to), and the run id of the width run it repeats for longer."""

    side: str
    params: SimulationParams
    repeats: str


def etas_beside(etas, eta_bracket) -> dict[str, float]:
    """The largest of ``etas`` at or below the bracket's low end ("below") and the smallest at or
    above its high end ("above") [1/tau]; a side without one is left out."""
    low, high = eta_bracket
    found = {"below": max((e for e in etas if e <= low), default=None),
             "above": min((e for e in etas if e >= high), default=None)}
    return {side: eta for side, eta in found.items() if eta is not None}


def starting_lines(preset, searches: dict) -> dict[tuple[float, float], str]:
    """(b [d], eta [1/tau]) -> side ("below", "above") of every line the long runs of ``preset`` start
    from: at each of its long runs' b with an eta* bracket in ``searches``, the eta on each side of
    eta*; none without long-run settings."""
    if preset.long_runs is None:
        return {}
    return {(b, eta): side for b in preset.long_runs.bed_heights if b in searches
            for side, eta in etas_beside(preset.etas_for(b), searches[b]["eta_bracket"]).items()}


def planned_runs(preset, results: pd.DataFrame, searches: dict) -> list[LongRun]:
    """The long runs of ``preset`` (none without long-run settings): on each of its
    :func:`starting_lines`, the two ends of a*'s bracket among the analysed widths of ``results`` (an
    open end is left out), each the run of that width made longer."""
    settings = preset.long_runs
    analysed = results[results["state"].notna()] if len(results) else results
    if settings is None or analysed.empty:
        return []
    runs = []
    brackets = transition_widths(analysed).set_index(["bed_height", "eta"])
    for (b, eta), side in starting_lines(preset, searches).items():
        if (b, eta) not in brackets.index:
            continue
        line = brackets.loc[(b, eta)]
        for width in (line["a_star_low"], line["a_star_high"]):
            if not (0 < width < math.inf):
                continue
            row = analysed[(analysed["bed_height"] == b) & (analysed["eta"] == eta) & (analysed["width"] == width)]
            short = RunDirectory(row["run_path"].iloc[0]).params()
            runs.append(LongRun(side, settings.long_params(short), short.run_id))
    return runs


def planned_atom_steps(preset, longest: bool = False) -> tuple[float, float]:
    """(atom-steps of all long runs, of the longest one) before the widths are run, with a* taken as
    :data:`PLANNED_WIDTH_RATIO` b and each bracket's two ends, each run ``run_time`` long (``longest``:
    ``max_run_time``) [-]."""
    settings = preset.long_runs
    if settings is None:
        return 0.0, 0.0
    each = []
    for b in settings.bed_heights:
        for eta in list(etas_beside(preset.etas_for(b), _middle_bracket(preset, b)).values()):
            base = preset.calibration_base(b, eta)
            params = base.replace(width=float(round(PLANNED_WIDTH_RATIO * b)),
                                  run_time=settings.longest if longest else float(settings.run_time))
            each += [cost.atom_steps(params)] * 2
    return sum(each), max(each, default=0.0)


def _middle_bracket(preset, b: float) -> tuple[float, float]:
    """eta*'s bracket at b as the sweep etas place it: between the middle two multiples [1/tau]."""
    etas = sorted(preset.etas_for(b))
    middle = len(etas) // 2
    return (etas[middle - 1], etas[middle]) if len(etas) > 1 else (etas[0], etas[0])


def runs_root(directory: Path) -> Path:
    """Where the long runs of the preset in ``directory`` live."""
    return Path(directory) / LONG_DIR / store.RUNS_DIR


def needs_longer(summary: dict | None, target_dwells: int) -> bool:
    """Whether a long run whose analysis is ``summary`` goes on: it switches (a complete dwell in each
    state) but holds fewer than ``target_dwells`` in one of them."""
    if summary is None:
        return False
    dwells = [summary.get("dwells_low"), summary.get("dwells_high")]
    return all(is_number(d) for d in dwells) and 0 < min(dwells) < target_dwells


def segment_end(run: LongRun, directory: Path, settings: LongRunSettings) -> float | None:
    """The time [tau] the long run must reach next: ``run_time``, then another ``run_time`` while
    :func:`needs_longer` says so of its analysis there, up to ``max_run_time``; None once it is done."""
    run_dir = RunDirectory.for_params(run.params, runs_root(directory))
    reached = runner.reached_step(run_dir)
    first, params = float(settings.run_time), run.params
    if reached is None or reached < params.steps(first):
        return first
    if reached >= params.steps(settings.longest):
        return None
    analysis = store.default_analysis(params)
    if not needs_longer(run_analysis.load_or_analyze(run_dir.path, analysis), settings.target_dwells):
        return None
    segments = 2
    while params.steps(segments * first) <= reached:
        segments += 1
    return min(settings.longest, segments * first)


def run_long_runs(runs: list[LongRun], directory: Path, executor: Executor, say, preset_name: str,
                  settings: LongRunSettings) -> None:
    """Run every one of ``runs`` to its :func:`segment_end`, given to ``executor``; done ones are skipped."""
    root = runs_root(directory)

    def look(running: set[str]) -> list[Task]:
        tasks = []
        for run in runs:
            if run.params.run_id not in running and (until := segment_end(run, directory, settings)) is not None:
                tasks.append(Task(run.params, str(root), until, "long"))
        return tasks

    def done(task: Task, error: str | None) -> None:
        if error:
            raise failed(task, error, f"fix it and run lmpgran reproduce --{preset_name} again to resume")
        p = task.params
        say(f"  long run b = {p.bed_height:g} d, eta = {p.eta:g}, a = {p.width:g} d: {task.until:g} tau done")

    executor.run(look, done, root, say)


def long_table(runs: list[LongRun], directory: Path, target_dwells: int, analyse: bool = True) -> pd.DataFrame:
    """One row per long run: :func:`lmpgran.campaign.store.result_row` (analysed with e' measured in
    LAMMPS, or with ``analyse`` False only the stored summary read) and :data:`LONG_COLUMNS` (run_time:
    the time it has reached [tau])."""
    rows = []
    for run in runs:
        settings = store.default_analysis(run.params)
        run_dir = RunDirectory.for_params(run.params, runs_root(directory))
        row = store.result_row(run.params, run_dir, settings, analyse)
        reached = runner.reached_step(run_dir) if run_dir.path.is_dir() else None
        rows.append({**row, "side": run.side, "repeats": run.repeats, "target_dwells": target_dwells,
                     "run_time": math.nan if reached is None else reached * run.params.time_step})
    return pd.DataFrame(rows)


def write_table(frame: pd.DataFrame, directory: Path) -> None:
    """long_runs.parquet (with units) and long_runs.csv."""
    units = {**tables.parameter_units(), **TABLE_UNITS, **store.RESULT_UNITS, **LONG_COLUMNS}
    tables.write_parquet(frame, Path(directory) / LONG_TABLE, units)
    frame.to_csv(Path(directory) / LONG_CSV, index=False)
