"""The store of every study stage: the names of what a study directory holds, one timing record,
one result row and one TOML writer, so that no stage names a file or builds a row of its own.

A run directory is named by the run lifecycle (:meth:`lmpgran.lifecycle.rundir.RunDirectory.for_params`:
run id, and the engine's suffix); everything above it is named here.  The directories::

    <sweeps root>/<sweep>/    SWEEP_FILE, SWEEP_POINTS_FILE, SUMMARY_FILE, SUMMARY_CSV, runs/
    <root>/<study>/           STUDY_FILE, PLAN_FILE, BOUNDARY_FILE, POINTS_FILE, TABLE_FILE, TIMING_FILE,
                              STUDY_LOCK, runs/ (runs/calibration/, runs/narrow/), waves/, steps/
    <root>/<preset>/          PRESET_FILE, LAYOUT_FILE, RESULTS_FILE, RESULTS_CSV, TABLE_FILE, TIMING_FILE,
                              REPORT_FILE, CLAIMS_FILE, FIGURES_DIR, PRESET_LOCK, and its stages' directories
    <transition>/b<b>/        TRANSITION_FILE, POINTS_FILE

Units: times [s] in timing.json, atom-steps [-].
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from lmpgran.io.jsonfile import NUMBER, TEXT, WHOLE, Each, checked, optional, read_json, write_json
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

# ----- names -------------------------------------------------------------------------------

SWEEP_FILE, SWEEP_POINTS_FILE = "sweep.toml", "points.csv"
SUMMARY_FILE, SUMMARY_CSV = "sweep_summary.parquet", "sweep_summary.csv"
STUDY_FILE, PLAN_FILE, BOUNDARY_FILE, POINTS_FILE = "study.toml", "plan.json", "boundary.json", "points.csv"
TABLE_FILE, TIMING_FILE, STUDY_LOCK = "calibrations.csv", "timing.json", "study.lock"
PRESET_FILE, LAYOUT_FILE, RESULTS_FILE, RESULTS_CSV = "preset.json", "layout.json", "results.parquet", "results.csv"
REPORT_FILE, CLAIMS_FILE, FIGURES_DIR, PRESET_LOCK = "report.md", "claims.json", "figures", "preset.lock"
TRANSITION_FILE = "transition.json"
#: the directory of a stage's run directories, and of a preset's sweeps
RUNS_DIR, SWEEPS_DIR = "runs", "sweeps"
#: the run directories of calibration probes (under a study's runs/, in a preset's own directory) and
#: of a study's narrow pipes (under its runs/; the widths are at its top)
CALIBRATION_RUNS, NARROW_RUNS = "calibration", "narrow"
#: Slurm waves (numbered directories) and the logs of job steps, in a stage's directory
WAVES_DIR, STEPS_DIR = "waves", "steps"


def waves_in(directory: str | Path) -> int:
    """The Slurm waves written in a stage's ``directory`` so far (its numbered WAVES_DIR entries)."""
    waves = Path(directory) / WAVES_DIR
    return sum(1 for p in waves.iterdir() if p.name.isdigit()) if waves.is_dir() else 0


def spent_atom_steps(runs_root: str | Path) -> float:
    """Atom-steps integrated by every run under ``runs_root`` so far (all segments) [-]."""
    total = 0.0
    for manifest in Path(runs_root).rglob("manifest.json"):
        record = RunDirectory(manifest.parent).manifest()
        total += record["n_atoms"] * sum(s["steps"] for s in record["segments"])
    return total


# ----- timing.json -------------------------------------------------------------------------

#: what timing.json holds per invocation: its start, mode (a preset's: run, report, ...; a study's: its
#: executor's) and workers (null: Slurm waves), the executor of a preset, wall time per stage [s]
#: and in all, the stage it stopped in (if it did), tasks run and atom-steps integrated per kind of
#: run, Slurm waves; and in all: the invocations' wall time [s] and the atom-steps of every run so far
TIMING_SCHEMA = {"invocations": [{"started": TEXT, "mode": TEXT, "workers": optional(WHOLE), "stages": Each(NUMBER),
                                  "executor?": TEXT, "total_s?": NUMBER, "unfinished_stage?": TEXT, "tasks?": Each(WHOLE),
                                  "atom_steps?": Each(NUMBER), "waves?": WHOLE}],
                 "total_s?": NUMBER, "atom_steps?": Each(NUMBER)}
#: the record of a study's invocation written before there was one timing record: its wall time whole
_OLD_STUDY_SCHEMA = {"invocations": [{"wall_time_s?": NUMBER, "stages?": Each(NUMBER)}]}


def read_timing(path: str | Path, fix: str) -> dict:
    """timing.json, checked; a study's invocation from before the stages were kept reads as one
    stage "search" of its whole wall time."""
    history = read_json(path, fix, _OLD_STUDY_SCHEMA)
    for invocation in history["invocations"]:
        if "stages" not in invocation and "wall_time_s" in invocation:
            invocation["stages"] = {"search": invocation["wall_time_s"]}
            invocation["total_s"] = invocation.pop("wall_time_s")
    history.pop("total_wall_time_s", None)
    history["total_s"] = round(sum(i.get("total_s", 0.0) for i in history["invocations"]), 1)
    return checked(history, path, fix, TIMING_SCHEMA)


class Timing:
    """timing.json of a study or preset directory, one record per invocation, written as it goes.

    ``with timing.stage(name):`` records the stage's wall time every ``heartbeat`` seconds while it
    runs and when it ends, with ``unfinished_stage`` set to it until it ends normally: an invocation
    killed or failed in a stage keeps its time (to the last heartbeat) and says where it stopped.
    :meth:`count` adds a finished task of a kind.  With ``spent`` (atom-steps so far per kind of
    run), each count and stage end also records the atom-steps of this invocation and in all, and
    the Slurm waves it wrote.
    """

    def __init__(self, directory: str | Path, mode: str, workers: int | None, fix: str,
                 spent: Callable[[], dict[str, float]] | None = None, heartbeat: float = 30.0,
                 executor: str | None = None):
        self.directory, self.path = Path(directory), Path(directory) / TIMING_FILE
        self.heartbeat, self.spent = heartbeat, spent
        self.history = read_timing(self.path, fix) if self.path.exists() else {"invocations": []}
        self.record = {"started": time.strftime("%Y-%m-%d %H:%M:%S"), "mode": mode, "workers": workers, "stages": {}}
        if executor is not None:
            self.record["executor"] = executor
        if spent is not None:
            self.before, self.waves_before = spent(), waves_in(self.directory)
            self.record.update(tasks={kind: 0 for kind in self.before}, atom_steps={}, waves=0)
        self.history["invocations"].append(self.record)
        self._lock = threading.Lock()

    def count(self, kind: str) -> None:
        """One more finished task of ``kind``."""
        with self._lock:
            tasks = self.record.setdefault("tasks", {})
            tasks[kind] = tasks.get(kind, 0) + 1
            self._write(with_runs=True)

    def _write(self, with_runs: bool) -> None:
        if with_runs and self.spent is not None:
            now = self.spent()
            self.record["atom_steps"] = {kind: now[kind] - self.before.get(kind, 0.0) for kind in now}
            self.record["waves"] = waves_in(self.directory) - self.waves_before
            self.history["atom_steps"] = now
        self.record["total_s"] = round(sum(self.record["stages"].values()), 1)
        self.history["total_s"] = round(sum(i.get("total_s", 0.0) for i in self.history["invocations"]), 1)
        write_json(self.path, self.history)

    def _set(self, name: str, seconds: float, finished: bool | None) -> None:
        """The stage's time so far; ``finished`` None: a heartbeat (the stage still runs)."""
        with self._lock:
            self.record["stages"][name] = round(seconds, 1)
            if finished:
                self.record.pop("unfinished_stage", None)
            else:
                self.record["unfinished_stage"] = name
            self._write(with_runs=finished is not None)

    @contextmanager
    def stage(self, name: str):
        started, finished = time.perf_counter(), False
        done = threading.Event()

        def beat() -> None:
            while not done.wait(self.heartbeat):
                self._set(name, time.perf_counter() - started, finished=None)

        beating = threading.Thread(target=beat, name=f"timing {name}", daemon=True)
        beating.start()
        try:
            yield
            finished = True
        finally:
            done.set()
            beating.join()
            self._set(name, time.perf_counter() - started, finished)


# ----- the result row ----------------------------------------------------------------------

def default_analysis(params: SimulationParams):
    """The default :class:`~lmpgran.analysis.run_analysis.AnalysisSettings` of a run of ``params``,
    with e' measured in LAMMPS (cached per k, eta, dt, d); the one every table of runs uses."""
    from lmpgran.analysis.run_analysis import AnalysisSettings      # here: sweep workers import no analysis
    from lmpgran.engines.lammps import restitution

    return AnalysisSettings(inelasticity=restitution.cached_inelasticity(params))


def result_row(params: SimulationParams, run_dir: RunDirectory, settings, analyse: bool = True) -> dict:
    """One table row of a run: b, eta, a, g, run_id, run_path, status (``missing`` without a
    directory), n_atoms, the closed-form e', ``analysis_error`` (why it has no analysis; None if it
    has one), the analysis columns of :func:`lmpgran.analysis.summary.table_row`, its wall time [s]
    and the steps it integrated so far.

    A complete or stopped run is analysed with ``settings`` (an
    :class:`~lmpgran.analysis.run_analysis.AnalysisSettings`) where its stored analysis is missing or
    outdated, or (``analyse`` False) only its stored summary is read.
    """
    from lmpgran.analysis import run_analysis           # here: sweep workers import no analysis
    from lmpgran.analysis.summary import table_row
    from lmpgran.errors import LmpgranError as Refused

    run_path = run_dir.path
    status = run_dir.status()["state"] if run_path.is_dir() else "missing"
    row = {"bed_height": params.bed_height, "eta": params.eta, "width": params.width, "gravity": params.gravity,
           "run_id": params.run_id, "run_path": str(run_path.absolute()), "status": status,
           "n_atoms": params.n_disks, "inelasticity_closed_form": params.inelasticity, "analysis_error": None}
    summary = None
    if status not in ("complete", "stopped"):
        row["analysis_error"] = f"its run is {status}"
    elif analyse:
        try:
            summary = run_analysis.load_or_analyze(run_path, settings)
        except (Refused, ValueError) as exc:
            row["analysis_error"] = str(exc)
    else:
        row["analysis_error"], summary = run_analysis.stored_analysis(run_path, settings)
    row.update(table_row(summary))
    manifest = run_dir.manifest() if (run_path / "manifest.json").exists() else None
    row["wall_time_s"] = manifest["wall_time_s"] if manifest else math.nan
    row["steps"] = sum(s["steps"] for s in manifest["segments"]) if manifest else 0
    return row


#: units of the result row's own columns (besides the parameters' and the analysis table's)
RESULT_UNITS = {"n_atoms": "-", "inelasticity_closed_form": "-", "wall_time_s": "s", "steps": "-"}


# ----- TOML --------------------------------------------------------------------------------

def toml_text(document: dict) -> str:
    """``document`` (tables as dicts, None values left out) as TOML text, by tomli-w."""
    import tomli_w

    def plain(value):
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items() if v is not None}
        if isinstance(value, (list, tuple)):
            return [plain(v) for v in value]
        return value

    return tomli_w.dumps(plain(document))
