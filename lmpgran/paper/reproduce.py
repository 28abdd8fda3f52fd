"""Reproduce the paper: transition -> calibrations -> widths -> long runs -> analyses -> figures -> report, per preset.

A preset fixes the bed heights b, the widths a, the run lengths and how eta* is located; its
sweep etas are multiples of the eta* it measures first (:mod:`lmpgran.paper.solid_transition`).
The widths of each (b, eta) are either a grid (``widths``, one sweep per (b, eta)) or, for a
preset with ``search`` settings, the adaptive search of a* of :mod:`lmpgran.campaign.boundary`
at the calibrated g, with each narrow pipe run to ``run_time`` for its h and sigma.  Then claim
II's long runs (:mod:`lmpgran.paper.long_runs`) repeat the ends of a*'s bracket beside eta* for
far longer.  Everything of one preset lives in ``<root>/<preset>/``::

    transition/             the eta* searches at the narrow width: runs/, b<b>/transition.json
    transition_results.parquet   one row per measured point of those searches, analysed
    calibration/            probe runs of the g calibrations (ordinary run directories)
    calibrations.csv        g per (eta, b): lmpgran.campaign.calibrate's table
    sweeps/<name>/          one sweep per (b, eta): the widths at the calibrated g (a grid)
    runs/<run id>/          the sweep points, each analysed into analysis/ (a grid)
    search/                 the search of a* (a preset with search settings): boundary.json, runs/
    long/runs/<run id>/     claim II's long runs; long_runs.parquet, .csv: one row per long run
    preset.json             the preset's values
    layout.json             where the points are (grid here, grid in an exported Slurm directory, or search)
    results.parquet, .csv   one row per point: parameters, status and its analysis summary
    timing.json             wall time of every stage of every invocation
    figures/                the paper's Figs. 1-7 (PNG and SVG)
    report.md, claims.json  the report and its table of the paper's claims

Every stage is resumable: probes and points are runs cached by run id, so running the same
preset again skips what is done.  The ``full`` preset searches its widths (here, or in Slurm
waves), or exports its grid as Slurm job arrays (``export_full``) whose outputs are collected
later (``collect_full``).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import pandas as pd

from lmpgran.analysis import run_analysis
from lmpgran.analysis.summary import TABLE_UNITS
from lmpgran.campaign import boundary, calibrate, slurm, store, sweep, transition
from lmpgran.campaign.executors import Executor, LocalWorkers, cores_of, failed
from lmpgran.campaign.tasks import Pending, Task, planned
from lmpgran.errors import DirectoryBusyError, InputFileError, LmpgranError
from lmpgran.io import tables
from lmpgran.io.directories import ensure_writable, locked
from lmpgran.io.jsonfile import TEXT, one_of, read_json, write_json
from lmpgran.lifecycle import cost
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams
from lmpgran.paper import long_runs, report, solid_transition
from lmpgran.paper.constants import PAPER_WIDTHS
from lmpgran.paper.solid_transition import TransitionSettings

RESULTS_FILE, LAYOUT_FILE, TABLE_FILE = store.RESULTS_FILE, store.LAYOUT_FILE, store.TABLE_FILE
REPORT_FILE, CLAIMS_FILE, FIGURES_DIR, LOCK_FILE = store.REPORT_FILE, store.CLAIMS_FILE, store.FIGURES_DIR, store.PRESET_LOCK
#: the files every invocation may (re)write in a preset directory, besides FIGURES_DIR
OUTPUT_FILES = (RESULTS_FILE, store.RESULTS_CSV, solid_transition.POINTS_TABLE, store.TIMING_FILE,
                store.PRESET_FILE, LAYOUT_FILE, REPORT_FILE, CLAIMS_FILE, long_runs.LONG_TABLE, long_runs.LONG_CSV)
#: the part of layout.json that is read back
LAYOUT_SCHEMA = {"mode": one_of("local", "exported", "search"), "export_dir?": TEXT}
#: what to do about a preset file that cannot be read back
_FIX = "delete it and run the preset again (its runs are kept and reused)"
#: name of a preset's search of a* (its directory under the preset's)
SEARCH_NAME = "search"


@dataclass(frozen=True)
class Preset:
    """One scale of the reproduction.

    Attributes
    ----------
    name, description : str
        Name (directory and sweep names) and one line saying what it is for.
    bed_heights : tuple of float
        b of the runs [d].
    eta_multiples : tuple of float
        The sweep etas at each b, as multiples of the measured eta* (the geometric middle of
        its bracket) [-]; they straddle the transition.
    transition : TransitionSettings
        How eta* is located (bed heights, start brackets, run lengths, tolerance).
    widths : tuple of float
        Pipe widths a [d], each b keeping those <= ``max_width_ratio`` b.
    narrow_width : float
        a << b of the calibrations, of the eta* searches and of Fig. 3 [d]; one of ``widths``.
    calibration_transient, calibration_average : float
        Never-averaged start and averaging window of every calibration probe [tau].
    calibration_tolerance : float
        Accepted relative misfit of the calibrated CM_y [-].
    max_probes : int
        Most calibration probes per (eta, b).
    max_held_probes : int
        Most of them continued to ``run_time`` to hold g over the run (the secant and bisection
        steps on held CMs, :func:`lmpgran.campaign.calibrate.find_gravity`).
    run_time, sample_interval, profile_interval, restart_interval : float
        Run control of the sweep points [tau].
    dump_interval : float
        Snapshots of every sweep point [tau]: the solid structure and flat region of the
        analysis are measured on them, the last one is Fig. 1.  A dump costs ~61 bytes per disk
        per frame, so 10 tau over 5000 tau of the quick preset is ~0.3 GB in all, and the full
        preset takes 50 tau (~220 frames per run, ~6 GB for its 372 points).
    figure3_bed_height, figure5_bed_height : float
        b of Fig. 3 (paper: 30 d) and of Figs. 5-6 (paper: 20 d) [d].
    k : float
        Spring constant [m/tau^2].
    cm_rule : CmRule
        The steady CM_y the narrow pipe is calibrated to: the paper's 60 d at every b by default.
    max_width_ratio : float
        Widths above this many b are left out [-].
    sweep_etas : tuple of (b, etas)
        The sweep etas per b [1/tau], set from the measured eta* by :meth:`with_sweep_etas`;
        empty until then.
    search : dict, optional
        Settings of :class:`lmpgran.campaign.boundary.Study` (first_width, resolution,
        segment_time, rule, ...) for the search of a* that replaces the grid of ``widths`` when
        the preset runs (not when it is exported as job arrays); None: always the grid.
    long_runs : LongRunSettings, optional
        Claim II's long runs (:mod:`lmpgran.paper.long_runs`), made after the widths when the
        preset runs here (not for a grid exported as job arrays); None: none.
    """

    name: str
    description: str
    bed_heights: tuple[float, ...]
    eta_multiples: tuple[float, ...]
    transition: TransitionSettings
    widths: tuple[float, ...]
    narrow_width: float
    calibration_transient: float
    calibration_average: float
    calibration_tolerance: float
    max_probes: int
    run_time: float
    sample_interval: float
    profile_interval: float
    restart_interval: float
    dump_interval: float
    figure3_bed_height: float
    figure5_bed_height: float
    k: float = 8000.0
    max_held_probes: int = calibrate.MAX_HELD_PROBES
    cm_rule: calibrate.CmRule = field(default_factory=calibrate.CmRule)
    max_width_ratio: float = math.inf
    sweep_etas: tuple[tuple[float, tuple[float, ...]], ...] = ()
    search: dict | None = None
    long_runs: long_runs.LongRunSettings | None = None

    def target_cm_for(self, bed_height: float) -> float:
        """Calibrated CM_y at ``bed_height`` [d], by the preset's calibration rule."""
        return self.cm_rule.target(bed_height)

    def with_sweep_etas(self, searches: dict) -> Preset:
        """This preset with its sweep etas: ``eta_multiples`` x the eta* of each b's search (refused
        when a search bracketed nothing, or a b has no search)."""
        missing = [b for b in self.bed_heights if b not in searches]
        if missing:
            raise LmpgranError(f"preset {self.name}: no transition search at b = "
                               + ", ".join(f"{b:g}" for b in missing) + " d (add it to its transition settings)")
        return replace(self, sweep_etas=tuple((b, solid_transition.sweep_etas(searches[b], self.eta_multiples))
                                              for b in self.bed_heights))

    def etas_for(self, bed_height: float) -> tuple[float, ...]:
        """The sweep etas at ``bed_height`` [1/tau] (after :meth:`with_sweep_etas`)."""
        found = dict(self.sweep_etas)
        if bed_height not in found:
            raise LmpgranError(f"preset {self.name} has no sweep etas at b = {bed_height:g} d yet: they come "
                               "from its transition stage")
        return found[bed_height]

    @property
    def etas(self) -> tuple[float, ...]:
        """Every sweep eta of every b, sorted [1/tau]."""
        return tuple(sorted({eta for b in self.bed_heights for eta in self.etas_for(b)}))

    def sweep_keys(self) -> list[tuple[float, float]]:
        """(b [d], eta [1/tau]) of every sweep."""
        return [(b, eta) for b in self.bed_heights for eta in self.etas_for(b)]

    def widths_for(self, bed_height: float) -> tuple[float, ...]:
        """The widths run at ``bed_height``, widest first (the longest runs start first) [d]."""
        return tuple(sorted((a for a in self.widths if a <= self.max_width_ratio * bed_height), reverse=True))

    def sweep_name(self, bed_height: float, eta: float) -> str:
        """Name of the sweep of one (b [d], eta [1/tau]), e.g. quick-b15-eta0.5."""
        return f"{self.name}-b{bed_height:g}-eta{eta:g}"

    def sweep_at(self, bed_height: float, eta: float, gravity: float) -> sweep.Sweep:
        """The sweep of one (b [d], eta [1/tau]): its widths at the calibrated g [d/tau^2]."""
        base = {"bed_height": float(bed_height), "eta": float(eta), "gravity": float(gravity), "k": self.k,
                "run_time": self.run_time, "sample_interval": self.sample_interval,
                "profile_interval": self.profile_interval, "dump_interval": self.dump_interval,
                "restart_interval": self.restart_interval}
        name = self.sweep_name(bed_height, eta)
        return sweep.Sweep.from_grid(name, base, {"width": [float(a) for a in self.widths_for(bed_height)]},
                                     source=name)

    def calibration_base(self, bed_height: float, eta: float) -> SimulationParams:
        """The narrow pipe whose g is calibrated for (b, eta), at the first guess of g
        (:func:`lmpgran.campaign.calibrate.gravity_guess`, the fit through this project's calibrations)."""
        base = SimulationParams(width=self.narrow_width, bed_height=bed_height, eta=eta, k=self.k,
                                sample_interval=self.sample_interval, restart_interval=self.restart_interval)
        return base.replace(gravity=calibrate.gravity_guess(None, base, self.target_cm_for(bed_height)))

    def search_study(self, gravities: dict[tuple[float, float], float]) -> boundary.Study:
        """The search of a* over every (b, eta) of ``gravities`` at its calibrated g [d/tau^2]: runs
        capped at ``run_time``, with the sweep points' sampling, and every narrow pipe run to the cap."""
        base = {"k": self.k, "sample_interval": self.sample_interval, "profile_interval": self.profile_interval,
                "dump_interval": self.dump_interval, "restart_interval": self.restart_interval}
        return boundary.Study(name=SEARCH_NAME, lines=tuple(gravities), base=base, narrow_width=self.narrow_width,
                              **self.cm_rule.to_dict(), cap_time=self.run_time, narrow_runs=True,
                              given_gravity=tuple((b, eta, g) for (b, eta), g in gravities.items()), **self.search)

    def planned_atom_steps(self) -> float:
        """Atom-steps of all sweep points (calibrations not included) [-]."""
        total = 0.0
        for b, eta in self.sweep_keys():
            for a in self.widths_for(b):
                p = SimulationParams(width=a, bed_height=b, eta=eta, k=self.k, run_time=self.run_time)
                total += p.n_columns * p.n_rows * p.n_steps
        return total

    def most_calibration_atom_steps(self) -> float:
        """Atom-steps of the calibrations of every (b, eta) if each ran its most probes [-]."""
        return sum(calibrate.most_atom_steps(self.calibration_base(b, eta), self.calibration_transient,
                                             self.calibration_average, self.max_probes, self.run_time,
                                             self.max_held_probes)
                   for b, eta in self.sweep_keys())

    def n_points(self) -> int:
        """Sweep points of the preset (calibration probes not included)."""
        return sum(len(self.widths_for(b)) * len(self.etas_for(b)) for b in self.bed_heights)


#: eta* search of the smoke preset: a pipeline check on 50 disks (a = 5 d, b = 10 d), runs of 400 tau,
#: its eta* no measurement.  So small a bed in so short runs grows no 3 d block, so it calls h >= 1 d
#: flat and holds its bed low (CM = 0.75 b, the smoke preset's cm_ratio; why: docs/results.md §10).
SMOKE_TRANSITION = TransitionSettings(
    start_brackets=((10.0, 2.0, 10.0),), transient_time=100.0, average_time=300.0, dump_interval=5.0,
    rel_tolerance=1.0, max_points=4, per_round=2, calibration_times=(20.0, 80.0), calibration_tolerance=0.5, max_probes=2,
    min_flat_length=1.0)

#: eta* search of the quick preset at b = 15 d, a = 9 d (135 disks, k = 8000, CM = 60 d): the start
#: bracket is the one measured under CM = 2b (docs/results.md §2), widened by the search while its
#: ends agree; its log ratio falls below ln(1.1) in two rounds of two.  The averaged window is as long as the full
#: preset's: the block takes thousands of tau to form, and a short window would call late formers
#: "not flat" and bias eta* upwards.
QUICK_TRANSITION = TransitionSettings(
    start_brackets=((15.0, 3.5, 6.0),), transient_time=1000.0, average_time=8000.0, dump_interval=10.0,
    rel_tolerance=0.1, max_points=8, per_round=2, calibration_times=(1000.0, 2000.0), calibration_tolerance=0.05,
    max_probes=8)

#: eta* searches of the full preset, started around the brackets measured at b = 20, 30, 40 d under
#: the paper's CM = 60 d (docs/results.md §17), widened by the search while their ends agree; 8000 tau averaged
FULL_TRANSITION = TransitionSettings(
    start_brackets=((20.0, 2.4, 3.0), (30.0, 1.2, 1.7), (40.0, 0.55, 0.8)), transient_time=1000.0,
    average_time=8000.0, dump_interval=10.0, rel_tolerance=0.1, max_points=10, per_round=2,
    calibration_times=(1000.0, 2000.0), calibration_tolerance=0.05, max_probes=12)

#: held probes per calibration of the full preset: above eta* the held CM(g) steps where the block
#: forms within the run, and the default four did not always land on target (docs/results.md §20)
FULL_HELD_PROBES = 8

#: the search of a* of the full preset: examples/boundary-paper.toml's settings (first width 0.9 b',
#: 1 d or 5 %, 1000 tau segments, the default stopping rule: 1000 tau transient, 2000 tau at least),
#: and 4 runs with other seeds per line for a*_p (boundary.replicate_runs): the bracket's ends, then the
#: two widths where a*_0.5 is least known (a second seed alone at the ends leaves a*_0.5's interval open
#: where the two seeds disagree there)
FULL_SEARCH = {"first_width": 0.9, "resolution": 1.0, "rel_resolution": 0.05, "segment_time": 1000.0,
               "min_width": 3.0, "max_width": 200.0, "replicates": 3}

#: claim II's long runs of the full preset: at the paper's b' = 20 (its Figs. 5-6) and 30, 5e4 tau, in
#: which dwells of a few hundred to a few thousand tau come in tens; 1e5 tau where fewer than 20 a state.
#: Their solid structure is measured in situ as often as the width runs dump (the two-state model's
#: second signal), their profile a tenth as often, and they dump only every 1000 tau (snapshots)
FULL_LONG_RUNS = long_runs.LongRunSettings(bed_heights=(20.0, 30.0), run_time=50000.0, max_run_time=100000.0,
                                           structure_interval=50.0, profile_interval=50.0, dump_interval=1000.0)
#: the quick preset's: its one b, 1.5e4 tau (three times its width runs; enough to show the method), 3e4 at
#: most, sampled as the full preset's are (structure in situ at the width runs' dump interval)
QUICK_LONG_RUNS = long_runs.LongRunSettings(bed_heights=(15.0,), run_time=15000.0, max_run_time=30000.0,
                                            structure_interval=10.0, profile_interval=25.0, dump_interval=500.0)

#: the sweep etas as multiples of the measured eta*: two below, two above the transition
ETA_MULTIPLES = (0.5, 0.8, 1.25, 2.0)

PRESETS = {
    "smoke": Preset(
        name="smoke", description="pipeline check only (a few minutes): tiny bed, two widths, short runs",
        bed_heights=(10.0,), eta_multiples=(0.5, 2.0), transition=SMOKE_TRANSITION, widths=(5.0, 12.0),
        narrow_width=5.0, cm_rule=calibrate.CmRule(cm_ratio=0.75), calibration_transient=20.0, calibration_average=40.0, calibration_tolerance=0.5,
        max_probes=2, run_time=120.0, sample_interval=0.1, profile_interval=1.0, restart_interval=60.0,
        dump_interval=10.0, figure3_bed_height=10.0, figure5_bed_height=10.0,
        long_runs=long_runs.LongRunSettings(bed_heights=(10.0,), run_time=240.0)),
    "quick": Preset(
        name="quick", description="half-size bed b' = 15: eta* located at a = 9 d, then 8 widths at 0.5, 0.8, "
                                  "1.25 and 2 eta*, 5000 tau runs, long runs of 1.5e4 tau beside a* (under an hour on 2 cores)",
        bed_heights=(15.0,), eta_multiples=ETA_MULTIPLES, transition=QUICK_TRANSITION,
        widths=(5.0, 9.0, 12.0, 17.0, 20.0, 24.0, 30.0, 40.0), narrow_width=9.0, calibration_transient=300.0,
        calibration_average=700.0, calibration_tolerance=0.05, max_probes=8, run_time=5000.0,
        sample_interval=0.25, profile_interval=2.5, restart_interval=250.0, dump_interval=10.0,
        figure3_bed_height=15.0, figure5_bed_height=15.0, long_runs=QUICK_LONG_RUNS),
    "full": Preset(
        name="full", description="the paper's study: b' = 20, 30, 40, eta* located at a = 9 d, four eta around "
                                 "it, a* of each searched to 1 d with runs stopped once their state is decided "
                                 "(capped at 1.1e4 tau), or exported as 22 widths up to 5b' for a cluster",
        bed_heights=(20.0, 30.0, 40.0), eta_multiples=ETA_MULTIPLES, transition=FULL_TRANSITION,
        widths=PAPER_WIDTHS, narrow_width=9.0, calibration_transient=1000.0, calibration_average=2000.0,
        calibration_tolerance=0.02, max_probes=12, max_held_probes=FULL_HELD_PROBES, run_time=11000.0,
        sample_interval=0.25, profile_interval=5.0, restart_interval=500.0, dump_interval=50.0,
        figure3_bed_height=30.0, figure5_bed_height=20.0,
        max_width_ratio=5.0, search=FULL_SEARCH, long_runs=FULL_LONG_RUNS),
}


# ----- bookkeeping -------------------------------------------------------------------------

def preset_dir(preset: Preset, root: str | Path) -> Path:
    """``<root>/<preset name>``: everything of one preset."""
    return Path(root) / preset.name


def _write_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, data, default=str)


def _say(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", flush=True)


# ----- calibrations ------------------------------------------------------------------------

def calibration_of(preset: Preset, bed_height: float, eta: float, runs_root: str | Path,
                   advance: calibrate.Advance = calibrate.run_now) -> calibrate.Calibration:
    """The calibration of g for one (b, eta) of the preset, held to its run time (``advance``: run
    here, or raise Pending for a planner)."""
    base = preset.calibration_base(bed_height, eta)
    return calibrate.calibrate(base, preset.target_cm_for(bed_height), base.gravity, preset.calibration_transient,
                               preset.calibration_average, preset.calibration_tolerance, preset.max_probes,
                               runs_root, table=None, hold_time=preset.run_time, max_held=preset.max_held_probes,
                               advance=advance)


def run_calibrations(preset: Preset, root: str | Path, executor: Executor) -> dict[tuple[float, float], float]:
    """Calibrate g for every (b, eta) of the preset, its runs given to ``executor``; returns g [d/tau^2] per (b, eta).

    Probes are cached runs, so a repeated call only reads them.  Results go to calibrations.csv.
    """
    directory = preset_dir(preset, root)
    runs_root = directory / store.CALIBRATION_RUNS
    results: dict[tuple[float, float], calibrate.Calibration] = {}

    def look(running: set[str]) -> list[Task]:
        waiting = []
        for key in preset.sweep_keys():
            if key not in results:
                try:
                    results[key] = calibration_of(preset, *key, runs_root, planned("calibration"))
                except Pending as pending:
                    waiting.extend(task for task in pending.tasks if task.params.run_id not in running)
        return waiting

    def done(task: Task, error: str | None) -> None:
        p = task.params
        if error:
            raise failed(task, error, f"fix it and run lmpgran reproduce --{preset.name} again to resume")
        probe = calibrate.probe_of(task.run_dir, p, preset.calibration_transient, task.until, task.until is None)
        _say(f"  calibration b = {p.bed_height:g} d, eta = {p.eta:g}: g = {p.gravity:.5g} -> CM_y"
             f"{f' to {preset.run_time:g} tau' if probe.held else ''} = {probe.cm:.2f} +- {probe.cm_error:.2f} d"
             f"{'' if probe.steady else ' (not steady)'}")

    executor.run(look, done, runs_root, _say)
    for b, eta in preset.sweep_keys():
        result = results[b, eta]
        calibrate.append_to_table(result, directory / TABLE_FILE)
        _say(f"g(b = {b:g} d, eta = {eta:g}) = {result.gravity:.5g} d/tau^2: CM_y = {result.cm:.2f} +- "
             f"{result.cm_error:.2f} d ({'converged' if result.converged else 'NOT converged: best probe used'}, "
             f"{len(result.probes)} probes)")
    return {key: results[key].gravity for key in preset.sweep_keys()}


def stored_gravities(preset: Preset, root: str | Path) -> dict[tuple[float, float], float]:
    """g per (b, eta) from calibrations.csv (converged or not: the best probe) [d/tau^2]."""
    table = preset_dir(preset, root) / TABLE_FILE
    if not table.exists():
        raise LmpgranError(f"no calibration table {table}: run the preset (or its --export) first")
    frame = tables.read_table(table, calibrate.TABLE_COLUMNS, _FIX)
    found = {}
    for b, eta in preset.sweep_keys():
        rows = frame[(frame["eta"] == eta) & (frame["bed_height"] == b) & (frame["k"] == preset.k)
                     & (frame["width"] == preset.narrow_width) & (frame["target_cm"] == preset.target_cm_for(b))]
        if rows.empty:
            raise LmpgranError(f"{table} has no calibration for b = {b:g}, eta = {eta:g}")
        found[(b, eta)] = float(rows["gravity"].iloc[-1])
    return found


# ----- sweeps ------------------------------------------------------------------------------

def sweeps_of(preset: Preset, gravities: dict[tuple[float, float], float]) -> dict[tuple[float, float], sweep.Sweep]:
    """The validated sweep of every (b, eta) at its g [d/tau^2]."""
    return {key: preset.sweep_at(*key, g) for key, g in gravities.items()}


def run_sweeps(preset: Preset, root: str | Path, gravities: dict, executor: Executor, progress: bool | None) -> None:
    """Run every (b, eta) sweep, its points given to ``executor``; complete points are skipped."""
    directory = preset_dir(preset, root)
    _write_json(directory / LAYOUT_FILE, {"mode": "local"})
    for (b, eta), swept in sweeps_of(preset, gravities).items():
        _say(f"sweep {swept.name}: {len(swept.points)} widths at g = {gravities[(b, eta)]:.5g}")
        summary = sweep.run_sweep(swept, sweeps_root=directory / store.SWEEPS_DIR, runs_root=directory / store.RUNS_DIR,
                                  progress=progress, executor=executor)
        counts = ", ".join(f"{n} {state}" for state, n in summary["status"].value_counts().items())
        _say(f"sweep {swept.name}: {counts}")


# ----- the search of a* --------------------------------------------------------------------

def run_search(preset: Preset, root: str | Path, gravities: dict, executor: Executor,
               advance: set[tuple[float, float]] | None = None) -> list[boundary.LineResult]:
    """Search a* of every (b, eta) at its g [d/tau^2] (:func:`lmpgran.campaign.boundary.run_study`;
    with ``advance``, until those (b, eta) are done, the others filling free cores), its runs given
    to ``executor``, each analysed
    (:func:`point_row`, over the window its verdict was read from) as the search judges it, so that a
    study cut off in this stage packs its judged runs thin (:mod:`lmpgran.campaign.archive`)."""
    directory = preset_dir(preset, root)
    _write_json(directory / LAYOUT_FILE, {"mode": "search"})

    def analyse(params: SimulationParams, run_dir: RunDirectory, result: boundary.WidthResult) -> None:
        if (error := point_row(params, run_dir, analyse=True, start=result.window_start)["analysis_error"]) is not None:
            _say(f"  search: run {params.run_id} (b = {params.bed_height:g} d, eta = {params.eta:g}, a = "
                 f"{params.width:g} d) has no analysis: {error}")

    return boundary.run_study(preset.search_study(gravities), directory, executor, say=_say, judged=analyse,
                              advance=advance)


def _layout(preset: Preset, root: str | Path) -> dict:
    directory = preset_dir(preset, root)
    path = directory / LAYOUT_FILE
    if not path.exists():
        raise LmpgranError(f"{directory} holds no sweeps or search yet (no {LAYOUT_FILE}): run the preset first")
    layout = read_json(path, _FIX, LAYOUT_SCHEMA)
    if layout["mode"] == "exported" and "export_dir" not in layout:
        raise InputFileError(f"{path}: an exported layout without its 'export_dir'; collect it again "
                             f"(lmpgran reproduce --{preset.name} --collect DIR)")
    return layout


def _search_points(preset: Preset, root: str | Path, gravities: dict
                   ) -> list[tuple[SimulationParams, RunDirectory, str, float | None]]:
    """(params, run directory, the search's state, where its verdict's window starts [tau] or None) of
    every run of the search: per (b, eta) its narrow pipe, then its widths."""
    study = preset.search_study(gravities)
    runs = boundary.study_dir(study, preset_dir(preset, root)) / store.RUNS_DIR
    return [(params, run_dir, result.state, result.window_start) for line in boundary.replay(study, preset_dir(preset, root))
            for kind, params, run_dir, result in boundary.line_runs(study, line, runs) if kind != "replicate"]


def _locations(preset: Preset, root: str | Path) -> dict[tuple[float, float], tuple[Path, Path]]:
    """(sweep directory, runs root) per (b, eta) of a grid, local or exported as layout.json says."""
    directory = preset_dir(preset, root)
    layout = _layout(preset, root)
    keys = preset.sweep_keys()
    if layout["mode"] == "local":
        return {k: (directory / store.SWEEPS_DIR / preset.sweep_name(*k), directory / store.RUNS_DIR) for k in keys}
    export = Path(layout["export_dir"])
    return {k: (export / preset.sweep_name(*k), export / preset.sweep_name(*k) / store.RUNS_DIR) for k in keys}


# ----- cluster: export and collect ---------------------------------------------------------

def export_full(preset: Preset, root: str | Path, export_dir: str | Path, gravities: dict, lmp_command: str,
                srun_mpi: str | None, partition: str | None, time_limit: str | None) -> Path:
    """Write one Slurm job-array directory per (b, eta) under ``export_dir``, and submit_all.sh."""
    export_dir = Path(export_dir).absolute()
    for swept in sweeps_of(preset, gravities).values():
        slurm.export_slurm(swept, export_dir / swept.name, lmp_command, None, srun_mpi, 1, partition, time_limit)
    names = [preset.sweep_name(*key) for key in gravities]
    script = export_dir / "submit_all.sh"
    script.write_text("#!/usr/bin/env bash\n# Submit every job array of the lmpgran reproduction "
                      f"'{preset.name}' ({preset.n_points()} points).\n"
                      "# Build the plugin of each array first (see */README.txt), or set PLUGIN=... for all.\n"
                      "set -euo pipefail\ncd \"$(dirname \"$0\")\"\n"
                      f"for d in {' '.join(names)}; do (cd \"$d\" && sbatch submit.sbatch); done\n")
    script.chmod(0o755)
    _write_json(preset_dir(preset, root) / LAYOUT_FILE, {"mode": "exported", "export_dir": str(export_dir)})
    return export_dir


def collect_full(preset: Preset, root: str | Path, collect_dir: str | Path) -> None:
    """Read each job array's summary back (its tasks ran the run lifecycle: Parquet files are there)."""
    _write_json(preset_dir(preset, root) / LAYOUT_FILE, {"mode": "exported", "export_dir": str(Path(collect_dir).absolute())})
    for key, (sweep_dir, runs_root) in _locations(preset, root).items():
        if not (sweep_dir / sweep.SWEEP_FILE).exists():
            raise LmpgranError(f"{sweep_dir} is missing: is {collect_dir} the directory written by --export?")
        summary = slurm.collect(sweep_dir)
        counts = ", ".join(f"{n} {state}" for state, n in summary["status"].value_counts().items())
        _say(f"collected {sweep_dir.name}: {counts}")


# ----- results -----------------------------------------------------------------------------

def _grid_points(preset: Preset, root: str | Path, gravities: dict
                 ) -> list[tuple[SimulationParams, RunDirectory, None, None]]:
    """(params, run directory, None, None) of every point of the grid's sweeps."""
    return [(params, RunDirectory.for_params(params, runs_root), None, None)
            for (b, eta), (_, runs_root) in _locations(preset, root).items()
            for params in preset.sweep_at(b, eta, gravities[(b, eta)]).points]


def collect_results(preset: Preset, root: str | Path, analyse: bool = True) -> pd.DataFrame:
    """One row per point: its :func:`lmpgran.campaign.store.result_row` and the search's state
    (``search_state``, empty for a grid).

    The points are the grid's sweep points, or the search's runs (each narrow pipe and every
    width measured).  Each run's analysis is the default one with e' measured in LAMMPS (cached
    per k, eta, dt, d), over the run as far as it went (a search's width run stops once its state
    is decided), from where its verdict's window starts (a search's run judged once its bed had
    settled) or else the end of its transient; with ``analyse`` False only stored summaries are
    read.  Nothing is written: :func:`write_results` writes the table.
    """
    gravities = stored_gravities(preset, root)
    searched = _layout(preset, root)["mode"] == "search"
    return pd.DataFrame([{**point_row(params, run_dir, analyse, start), "search_state": search_state}
                         for params, run_dir, search_state, start in
                         (_search_points if searched else _grid_points)(preset, root, gravities)])


def point_row(params: SimulationParams, run_dir: RunDirectory, analyse: bool, start: float | None = None) -> dict:
    """:func:`lmpgran.campaign.store.result_row` of one run of the grid or the search, under the
    default analysis with e' measured in LAMMPS (cached per k, eta, dt, d), averaged from ``start``
    [tau] (None: the end of the transient, MSER-5 on CM_y)."""
    settings = replace(store.default_analysis(params), discard=start)
    return store.result_row(params, run_dir, settings, analyse)


def write_results(frame: pd.DataFrame, directory: Path) -> None:
    """results.parquet (with units) and results.csv of :func:`collect_results`' table."""
    units = {**tables.parameter_units(), **TABLE_UNITS, **store.RESULT_UNITS}
    tables.write_parquet(frame, directory / RESULTS_FILE, units)
    frame.to_csv(directory / store.RESULTS_CSV, index=False)


def lost_runs(results: pd.DataFrame, points: pd.DataFrame, long: pd.DataFrame | None = None) -> list[dict]:
    """Every point of the results, of the transition searches and of the long runs without an
    analysis: its kind ("transition" for a point of an eta* search, "long" for a long run, else
    "width"), run id, b, eta, a and why."""
    tables_ = (("transition", points), ("width", results), ("long", pd.DataFrame() if long is None else long))
    return [{"kind": kind, "run_id": row["run_id"], "bed_height": row["bed_height"], "eta": row["eta"],
             "width": row["width"], "reason": row["analysis_error"]}
            for kind, table in tables_ if "analysis_error" in table
            for row in table[table["analysis_error"].notna()].to_dict("records")]


def _check_outputs(directory: Path) -> None:
    """Refuse a preset directory whose outputs cannot be written: not writable, or a file where a
    directory goes (figures/) or a directory where a file goes (report.md, ...)."""
    try:
        ensure_writable(directory)
    except OSError as exc:
        raise InputFileError(f"{exc.filename}: cannot be written ({exc.strerror}); the preset writes its report "
                             "there: make it writable") from None
    for name in OUTPUT_FILES:
        if (directory / name).exists() and not (directory / name).is_file():
            raise InputFileError(f"{directory / name}: is a directory, not a file; the preset rewrites it: "
                                 "move it away")
    figures = directory / FIGURES_DIR
    if figures.exists() and not figures.is_dir():
        raise InputFileError(f"{figures}: is a file, not the directory of the figures; move it away")
    for path in sorted(figures.iterdir()) if figures.is_dir() else []:
        if not path.is_file():
            raise InputFileError(f"{path}: is a directory, not a figure; the preset redraws its figures there: "
                                 "move it away")


# ----- the whole pipeline ------------------------------------------------------------------

def run_transition_stage(preset: Preset, root: str | Path, executor: Executor) -> None:
    """Locate eta* at every b of the preset's transition settings (cached runs: a repeat only reads them),
    analysing each point's run and dropping the outputs of its other probes as it is measured
    (:func:`lmpgran.campaign.transition.drop_probe_outputs`), then write the points table."""
    directory = preset_dir(preset, root)
    runs_root = solid_transition.stage_dir(directory) / store.RUNS_DIR

    def show(point) -> None:
        _say(f"  transition: eta = {point.eta:.4g}: g = {point.gravity:.4g}, e'b' = {point.eb:.3f}, solid fraction "
             f"{point.solid_fraction:.3f} +- {point.solid_fraction_error:.3f}, h = {point.h:.2f} d: "
             f"{'flat region' if point.flat else 'no flat region'}")
        run_analysis.load_or_analyze(RunDirectory.for_run_id(point.run_id, runs_root).path,
                                     solid_transition.point_analysis(preset, point.inelasticity, point.window_start))
        thinned, freed = transition.drop_probe_outputs(runs_root)
        if thinned:
            _say(f"  transition: dropped the dumps and profiles of {thinned} calibration probes their points did "
                 f"not measure ({freed / 1e9:.2f} GB)")

    for b, search in solid_transition.run_searches(preset, directory, executor, show, _say).items():
        (low, high), (eb_low, eb_high) = search.eta_bracket, search.eb_bracket
        _say(f"eta*(b = {b:g} d) in ({low:.4g}, {high:.4g}], (e'b')* in ({eb_low:.4g}, {eb_high:.4g}]"
             + ("" if search.monotonic else " (NOT monotonic)") + ("" if search.converged else " (not converged)"))
    searches = solid_transition.stored_searches(preset, directory)
    solid_transition.write_points_table(solid_transition.points_table(preset, directory, searches), directory)


def planned_long_runs(preset: Preset, root: str | Path, results: pd.DataFrame) -> list[long_runs.LongRun]:
    """The long runs of claim II (:func:`lmpgran.paper.long_runs.planned_runs`) of a preset whose
    widths ran here; none for a grid exported as job arrays."""
    if preset.long_runs is None or _layout(preset, root)["mode"] == "exported":
        return []
    return long_runs.planned_runs(preset, results, solid_transition.stored_searches(preset, preset_dir(preset, root)))


def run_long_stage(preset: Preset, root: str | Path, executor: Executor) -> None:
    """Claim II's long runs of the preset, planned from its analysed widths, given to ``executor``."""
    planned = planned_long_runs(preset, root, collect_results(preset, root, analyse=True))
    if not planned:
        _say("long runs: no bracket of a* beside eta* to run long")
        return
    rate, measured = cost.measured_throughput(preset_dir(preset, root))
    settings = preset.long_runs
    _say(cost.plan_text(f"claim II's long runs, {len(planned)} of {settings.run_time:g} tau (at most "
                        f"{settings.longest:g} tau where they switch with fewer than {settings.target_dwells} dwells "
                        "a state)", sum(cost.atom_steps(r.params.replace(run_time=float(settings.run_time)))
                                        for r in planned), cores_of(executor), rate, measured))
    long_runs.run_long_runs(planned, preset_dir(preset, root), executor, _say, preset.name, settings)


def read_inputs(preset: Preset, root: str | Path, analyse: bool, allow_missing: bool
                ) -> tuple[pd.DataFrame, solid_transition.TransitionResults, pd.DataFrame, list[dict]]:
    """(results, the transition stage's results, the long runs' table, the lost runs) of a preset
    whose sweep etas are set, read (and with ``analyse`` analysed where needed) without writing any
    of the preset's tables.

    Without ``allow_missing``, lost runs (:func:`lost_runs`) are refused in one line.
    """
    directory = preset_dir(preset, root)
    results = collect_results(preset, root, analyse)
    searches = solid_transition.stored_searches(preset, directory)
    measured = solid_transition.TransitionResults(
        searches, solid_transition.points_table(preset, directory, searches, analyse))
    planned = planned_long_runs(preset, root, results)
    long = long_runs.long_table(planned, directory, preset.long_runs.target_dwells, analyse) if planned else pd.DataFrame()
    lost = lost_runs(results, measured.points, long)
    if lost and not allow_missing:
        first = lost[0]
        raise InputFileError(
            f"{directory}: {len(lost)} of {len(results) + len(measured.points)} runs have no analysis to report "
            f"(first: {first['kind']} run {first['run_id']} at b = {first['bed_height']:g}, eta = {first['eta']:g}, "
            f"a = {first['width']:g}: {first['reason']}); run lmpgran reproduce --{preset.name} without --report-only "
            "to run and analyse them, or give --allow-missing to report without them")
    return results, measured, long, lost


def reproduce(preset: Preset, root: str | Path = "reproduce", executor: Executor = LocalWorkers(2), mode: str = "run",
              cluster_dir: str | Path | None = None, lmp_command: str = "lmp", srun_mpi: str | None = "pmi2",
              partition: str | None = None, time_limit: str | None = "04:00:00",
              progress: bool | None = None, allow_missing: bool = False) -> Path:
    """Run one preset's stages and write its report; returns the report's path (or the export directory).

    One process at a time works in a preset directory (its lock, preset.lock); every file a stage
    reads back is checked, and a report from stored results ("report") reads all of them before
    it writes anything.

    Parameters
    ----------
    mode : str
        "run": locate eta*, calibrate, run the sweeps (or the search of a*, for a preset with
        search settings) here, analyse, draw, report.  "report":
        figures and report from stored results only (nothing is run or analysed).  "export":
        locate eta* and calibrate here, then write the Slurm job arrays to ``cluster_dir``.
        "collect": read ``cluster_dir``'s outputs back, analyse, draw, report.
    executor : Executor
        What runs the runs of the transition, calibration and search stages
        (:mod:`lmpgran.campaign.executors`: local workers, job steps inside a Slurm allocation,
        Slurm waves), the grid's sweeps too.
    lmp_command, srun_mpi, partition, time_limit
        For "export": as for ``lmpgran sweep export``.
    progress : bool, optional
        Progress bars of the sweeps (default: only on a terminal).
    allow_missing : bool
        Report even when runs are missing, incomplete or have no readable analysis: the report
        says which claims lost which runs.  Otherwise such a report is refused.
    """
    directory = preset_dir(preset, root)
    if mode == "report" and not directory.is_dir():
        raise InputFileError(f"{directory}: no such preset directory; run lmpgran reproduce --{preset.name} first "
                             "(--root says where)")
    directory.mkdir(parents=True, exist_ok=True)
    with locked(directory / LOCK_FILE, DirectoryBusyError(
            f"{directory}: the preset is being reproduced by another process; wait for it to end, or stop it")):
        _check_outputs(directory)
        timer = store.Timing(directory, mode, executor.cores, _FIX, executor=executor.mode)
        return _reproduce_locked(preset, root, executor, mode, cluster_dir, lmp_command, srun_mpi, partition,
                                 time_limit, progress, allow_missing, timer)


def _reproduce_locked(preset: Preset, root: str | Path, executor: Executor, mode: str, cluster_dir, lmp_command: str,
                      srun_mpi: str | None, partition: str | None, time_limit: str | None, progress: bool | None,
                      allow_missing: bool, timer: store.Timing) -> Path:
    directory = preset_dir(preset, root)
    workers = cores_of(executor)
    if mode in ("run", "export"):
        _say(f"preset {preset.name}: locating eta* at b = " + ", ".join(f"{b:g}" for b in preset.transition.bed_heights)
             + f" d, a = {preset.narrow_width:g} d")
        rate, measured = cost.measured_throughput(directory)
        _say(cost.plan_text(f"eta* searches, up to {preset.transition.max_points} etas per b, probes included",
                            solid_transition.most_atom_steps(preset), workers, rate, measured, bound=True))
        with timer.stage("transition"):
            run_transition_stage(preset, root, executor)
    searches = solid_transition.stored_searches(preset, directory)
    preset = preset.with_sweep_etas(searches)
    if mode == "report":             # every input read before anything is written
        inputs = read_inputs(preset, root, analyse=False, allow_missing=allow_missing)
    _write_json(directory / store.PRESET_FILE, asdict(preset))
    if mode in ("run", "export"):
        searched = preset.search is not None and mode == "run"
        etas = "; ".join(f"b = {b:g}: " + ", ".join(f"{e:g}" for e in preset.etas_for(b)) for b in preset.bed_heights)
        _say(f"preset {preset.name}: sweep etas {etas}; " + (
            "a* of each searched (the search prints its plan after the calibrations)" if searched else
            f"{preset.n_points()} points"))
        rate, measured = cost.measured_throughput(directory)
        _say(cost.plan_text(f"calibrations of g, {len(preset.sweep_keys())} (b, eta), up to {preset.max_probes} "
                            f"probes each and {preset.max_held_probes} held", preset.most_calibration_atom_steps(),
                            workers, rate, measured, bound=True))
        if not searched:
            _say(cost.plan_text(f"sweeps, {preset.n_points()} points", preset.planned_atom_steps(), workers, rate,
                                measured))
        with timer.stage("calibrations"):
            gravities = run_calibrations(preset, root, executor)
        if mode == "export":
            path = export_full(preset, root, cluster_dir, gravities, lmp_command, srun_mpi, partition, time_limit)
            _say(f"wrote {path}: copy it to the cluster, run {path / 'submit_all.sh'}, copy it back, then "
                 f"lmpgran reproduce --{preset.name} --collect {path}")
            return path
        # a search's lines that claim II's long runs start from go first, then the long runs: the
        # dwell times they measure say whether the search's windows above eta* are long enough
        # before the widest beds are searched, and a study cut off early has both claims' answers
        first = set(long_runs.starting_lines(preset, searches)) & set(gravities) if searched else set()
        long_runs_first = 0 < len(first) < len(gravities)
        if long_runs_first:
            with timer.stage("search beside eta*"):
                run_search(preset, root, gravities, executor, advance=first)
            with timer.stage("long runs"):
                run_long_stage(preset, root, executor)
        if searched:
            with timer.stage("search"):
                run_search(preset, root, gravities, executor)
        else:
            with timer.stage("sweeps"):
                run_sweeps(preset, root, gravities, executor, progress)
        if preset.long_runs is not None and not long_runs_first:
            with timer.stage("long runs"):
                run_long_stage(preset, root, executor)
    elif mode == "collect":
        with timer.stage("collect"):
            collect_full(preset, root, cluster_dir)
    with timer.stage("results"):
        if mode != "report":
            inputs = read_inputs(preset, root, analyse=True, allow_missing=True)
        results, measured, long, lost = inputs
        write_results(results, directory)
        solid_transition.write_points_table(measured.points, directory)
        if len(long):
            long_runs.write_table(long, directory)
    from lmpgran.paper import figures  # matplotlib only once there is something to draw

    with timer.stage("figures"):
        drawn = figures.draw_all(results, preset, directory / "figures", measured)
        drawn.update(figures.long_run_figures(long, directory / "figures"))
        searched = directory / SEARCH_NAME / boundary.RESULT_FILE
        if _layout(preset, root)["mode"] == "search" and searched.exists():
            paths = figures.boundary_phase_diagram(read_json(searched, _FIX), directory / "figures" / "fig7_search",
                                                   measured.eb_brackets)
            drawn["fig7_search"] = figures.DrawnFigure("Fig. 7 by search: the a* bracket of each (b, eta)", tuple(paths))
    with timer.stage("report"):
        path = report.write_report(results, preset, directory, drawn, measured, lost, long)
    _say(f"report: {path} ({timer.record['total_s']:.0f} s in this invocation)")
    return path
