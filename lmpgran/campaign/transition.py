"""Where the solid structure appears: the critical dissipation eta* and (e'b')* of the narrow pipe,
by calibrated points (g to a target CM, runs with dumps, the solid structure's h) and a
k-section in log eta.

How a point is measured and the bracket searched: docs/studies.md.

Units: eta [1/tau], g [d/tau^2], lengths [d].
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from lmpgran.analysis.base import is_number
from lmpgran.analysis.flat_region import MIN_FLAT_LENGTH, PACKED_FRACTION, StructureSummary, check_min_flat_length
from lmpgran.campaign import calibrate, store
from lmpgran.errors import CalibrationError, ParameterError
from lmpgran.io.jsonfile import BOOL, NUMBER, OBJECT, WHOLE, read_json, write_json
from lmpgran.campaign.executors import Executor, LocalWorkers, cores_of, failed
from lmpgran.campaign.tasks import Pending, Task, planned
from lmpgran.lifecycle import cost
from lmpgran.model.params import SimulationParams

#: transient and averaged time of every calibration probe [tau] (calibrate's defaults)
CALIBRATION_TIMES = (1000.0, 2000.0)
#: most calibration probes per point (calibrate's default)
MAX_PROBES = 12
#: widenings of a starting bracket whose ends agree, each by a factor of 2 in eta
MAX_WIDENINGS = 3
#: bounds that keep a search finite: seeds per point, etas per round
MAX_SEEDS, MAX_PER_ROUND = 100, 256
POINTS_FILE, RESULT_FILE = store.POINTS_FILE, store.TRANSITION_FILE
#: what decides that a point has a flat region (:func:`is_flat`): the solid-order h, the d x d
#: profile's plateau, or that plateau where it is almost close-packed
FLAT_BY = ("solid", "profile", "packed")


@dataclass(frozen=True)
class TransitionPoint:
    """One eta of the narrow pipe at its calibrated g, and its solid structure."""

    eta: float                    # [1/tau]
    gravity: float                # calibrated g [d/tau^2]
    calibrated: bool              # the calibration reached its tolerance
    cm: float                     # steady CM of the calibration probe at g [d]
    inelasticity: float           # e' measured in LAMMPS at the run's dt [-]
    eb: float                     # e'b' [-]
    solid_fraction: float         # time mean of the fraction of solid disks [-]
    solid_fraction_error: float   # its batch-means standard error (of the seeds' series end to end) [-]
    h: float                      # flat-region length [d]
    h_over_b2: float              # h' / b'^2 [-]
    plateau_level: float          # d x d profile over the flat region [-] (NaN without one)
    close_packed_level: float     # the d x d profile of a close-packed pipe [-]
    profile_maximum: float        # maximum of the d x d profile [-]
    flat: bool                    # a flat region by the search's flat_by (is_flat)
    profile_plateau: float        # length of the d x d profile's plateau (flat_region.profile_plateau) [d]
    profile_plateau_level: float  # the profile's mean over that plateau [-] (NaN without one)
    window_start: float           # latest start of the averaged snapshots over the seeds (MSER-5 cuts of CM, then solid fraction) [tau]
    stationary: bool              # in every seed the solid fraction of the window's halves agrees within 3 errors
    h_by_seed: tuple[float, ...]  # h of each seed's run alone [d]
    run_id: str                   # the measured run of the first seed
    run_cm: float                 # mean CM_y of the measured runs over the averaged window [d]
    cm_on_target: bool            # run_cm within the calibration tolerance of the target CM


@dataclass(frozen=True)
class TransitionSearch:
    """Every point measured, and the bracket of eta* and (e'b')* they give."""

    base: dict                    # the parameters common to every point (SimulationParams fields)
    target_cm: float              # [d]
    points: tuple[TransitionPoint, ...]   # by eta
    eta_bracket: tuple[float, float]      # largest eta without, smallest with a flat region [1/tau]
    eb_bracket: tuple[float, float]       # e'b' at those two etas [-]
    monotonic: bool               # no flat point below a non-flat one
    settled: bool                 # both ends of the bracket are stationary
    converged: bool               # the bracket reached rel_tolerance

    def to_json(self) -> dict:
        return {**asdict(self), "points": [asdict(p) for p in self.points]}


def check_base(base: SimulationParams) -> None:
    """Refuse a pipe that is not narrow (the paper measures the 1D state at a << b)."""
    if base.width >= base.bed_height:
        raise CalibrationError(f"width = {base.width} d is not narrow: the transition is measured at a << b "
                               f"(b = {base.bed_height} d; the paper uses a = 9 d)")


def check_measurement(base: SimulationParams, transient_time: float = 1000.0, average_time: float = 2000.0,
                      dump_interval: float = 10.0, tolerance: float = 0.05,
                      calibration_times: tuple[float, float] = CALIBRATION_TIMES, max_probes: int = MAX_PROBES,
                      seeds: int = 1, min_flat_length: float = MIN_FLAT_LENGTH, from_start: bool = False,
                      flat_by: str = "solid") -> None:
    """Refuse measurement settings before any calibration runs: the measured run must be a valid run."""
    check_min_flat_length(min_flat_length)
    if not isinstance(from_start, bool):
        raise ParameterError("from_start", from_start, "true or false")
    if flat_by not in FLAT_BY:
        raise ParameterError("flat_by", flat_by, "one of " + ", ".join(FLAT_BY))
    times_ok = (isinstance(calibration_times, (tuple, list)) and len(calibration_times) == 2
                and all(is_number(t) for t in calibration_times)
                and calibration_times[0] >= 0 and calibration_times[1] > 0)
    last_seed = base.seed + seeds - 1 if isinstance(seeds, int) and not isinstance(seeds, bool) else None
    for name, value, ok, accepted in (
            ("calibration_times", calibration_times, times_ok, "(transient >= 0, averaged > 0), finite [tau]"),
            ("max_probes", max_probes, isinstance(max_probes, int) and max_probes >= 2, "a whole number >= 2"),
            ("seeds", seeds, last_seed is not None and 1 <= seeds <= MAX_SEEDS and last_seed <= 2**31 - 1,
             f"a whole number in [1, {min(MAX_SEEDS, 2**31 - base.seed)}] (seeds {base.seed}, {base.seed} + 1, ...)"),
            ("transient_time", transient_time, transient_time >= 0, "a number >= 0 [tau]"),
            ("average_time", average_time, average_time > 0, "a number > 0 [tau]"),
            ("dump_interval", dump_interval, 0 < dump_interval <= average_time,
             f"a number in (0, average_time = {average_time}] [tau]"),
            ("tolerance", tolerance, 0 < tolerance < 1, "a fraction in (0, 1)")):
        if not ok:                                  # NaN fails every comparison and is refused too
            raise ParameterError(name, value, accepted)
    point_params(base, base.gravity, transient_time + average_time, dump_interval)   # ParameterError if not


def most_atom_steps(base: SimulationParams, eta_high: float, max_points: int, transient_time: float = 1000.0,
                    average_time: float = 2000.0, calibration_times: tuple[float, float] = CALIBRATION_TIMES,
                    max_probes: int = MAX_PROBES, seeds: int = 1) -> float:
    """Atom-steps of ``max_points`` etas, each with its most calibration probes and its ``seeds`` runs [-].

    Steps are counted at ``eta_high``, where the time step t_c/50 is shortest.
    """
    at_eta = base.replace(eta=eta_high)
    run = cost.atom_steps(point_params(at_eta, base.gravity, transient_time + average_time, average_time))
    calibration = calibrate.most_atom_steps(at_eta, *calibration_times, max_probes, transient_time + average_time)
    return max_points * (calibration + seeds * run)


def point_params(at_eta: SimulationParams, gravity: float, run_time: float, dump_interval: float) -> SimulationParams:
    """The measured run of one point: the pipe at its eta and calibrated g, with dumps."""
    return at_eta.replace(gravity=gravity, run_time=run_time, dump_interval=dump_interval)


def measure_point(base: SimulationParams, eta: float, target_cm: float, g_start: float, runs_root: str | Path,
                  transient_time: float = 1000.0, average_time: float = 2000.0, dump_interval: float = 10.0,
                  tolerance: float = 0.05, calibration_times: tuple[float, float] = CALIBRATION_TIMES,
                  max_probes: int = MAX_PROBES, seeds: int = 1, min_flat_length: float = MIN_FLAT_LENGTH,
                  from_start: bool = False, flat_by: str = "solid",
                  advance: calibrate.Advance = calibrate.run_now) -> TransitionPoint:
    """Calibrate g at ``eta`` for CM = ``target_cm``, run the pipe with dumps, measure its solid structure.

    The calibration probes (with ``base.seed``, at most ``max_probes``) are the measured run of the
    first seed at trial gs: each is advanced over ``calibration_times`` (transient, averaged) [tau]
    during the search, and the chosen one continued to ``transient_time + average_time`` [tau] and g
    corrected until the CM of that whole window is on target (calibrate's hold_time), so the first
    seed's run is the held probe at the calibrated g.  The other seeds ``base.seed + 1`` ..
    ``base.seed + seeds - 1`` run at that g, and the snapshots of all are pooled (module notes).
    All runs go to ``runs_root``, cached by run id.  ``min_flat_length`` [d] is the least flat length.
    ``from_start`` averages every snapshot and the CM from t = 0, with no transient cut (what a run
    averaged from its start bed would show; a variant of the sensitivity study, docs/model.md §10).
    ``flat_by`` decides "flat" (:func:`is_flat`; the profile readings are variants of that study).
    ``advance`` gets each run (calibrate.Advance: run here, or raise Pending for a planner; the
    other seeds' runs are then pending together).
    """
    from lmpgran.engines.lammps.restitution import cached_inelasticity

    runs_root = Path(runs_root)
    at_eta = base.replace(eta=eta)
    run_time = transient_time + average_time
    found = calibrate.calibrate(at_eta.replace(dump_interval=dump_interval), target_cm, g_start, *calibration_times,
                                tolerance, max_probes, runs_root=runs_root, hold_time=run_time, keep_output=True,
                                advance=advance)
    run_dirs, waiting = [], []
    for seed in range(base.seed, base.seed + seeds):
        params = point_params(at_eta.replace(seed=seed), found.gravity, transient_time + average_time, dump_interval)
        try:
            run_dirs.append(advance(params, runs_root, None))
        except Pending as pending:
            waiting.extend(pending.tasks)
    if waiting:
        raise Pending(*waiting)
    seen = snapshot_structure(run_dirs, params, transient_time, min_flat_length, from_start, flat_by)
    window_start = seen.window_start_step * params.time_step
    run_cm = averaged_cm(run_dirs, window_start)
    inelasticity = cached_inelasticity(params)
    b = params.bed_height / params.diameter
    return TransitionPoint(
        eta=eta, gravity=found.gravity, calibrated=found.converged, cm=found.cm, inelasticity=inelasticity,
        eb=inelasticity * b, solid_fraction=seen.solid_fraction, solid_fraction_error=seen.solid_fraction_error,
        h=seen.h, h_over_b2=seen.h / (params.diameter * b * b), plateau_level=seen.plateau_level,
        close_packed_level=seen.close_packed_level, profile_maximum=seen.profile_maximum, flat=seen.flat,
        profile_plateau=seen.profile_plateau, profile_plateau_level=seen.profile_plateau_level,
        window_start=window_start, stationary=seen.stationary, h_by_seed=seen.h_by_seed,
        run_id=run_dirs[0].path.name, run_cm=run_cm, cm_on_target=abs(run_cm - target_cm) <= tolerance * target_cm)


@dataclass(frozen=True)
class SnapshotStructure:
    """What a point reads from its runs' snapshots: the pooled solid structure after each run's
    transient, stored beside the first seed's run (:data:`STRUCTURE_FILE`) so that a point is replayed
    without its dumps."""

    solid_fraction: float         # time mean of the solid fraction [-]
    solid_fraction_error: float   # its batch-means standard error [-]
    h: float                      # flat-region length [d]
    plateau_level: float          # d x d profile over the flat region [-]
    close_packed_level: float     # the d x d profile of a close-packed pipe [-]
    profile_maximum: float        # [-]
    flat: bool                    # by the point's flat_by (is_flat)
    profile_plateau: float        # [d]
    profile_plateau_level: float  # [-]
    window_start_step: int        # latest first kept snapshot over the seeds [step]
    stationary: bool
    h_by_seed: tuple[float, ...]  # [d]


#: the stored snapshot structures of a point, in its first seed's run directory (one per reading)
STRUCTURE_FILE = "point_structure-{key}.json"
#: part of every reading's key: raised whenever what a snapshot's structure is changes, so that
#: structures stored by older code are read again from the dumps
STRUCTURE_VERSION = 1


def snapshot_structure(run_dirs: list, params: SimulationParams, transient_time: float, min_flat_length: float,
                       from_start: bool, flat_by: str) -> SnapshotStructure:
    """The structure of a point's complete runs ``run_dirs`` (the seeds' :class:`RunDirectory`):
    stored beside the first run under a key of the runs and the reading, else read from their dumps
    and stored.  ``transient_time`` [tau] and ``min_flat_length`` [d] as for :func:`measure_point`."""
    from lmpgran.io.dumps import iter_frames

    reading = {"version": STRUCTURE_VERSION, "runs": [run_dir.path.name for run_dir in run_dirs],
               "transient_time": transient_time,
               "min_flat_length": min_flat_length, "from_start": from_start, "flat_by": flat_by}
    key = hashlib.sha256(json.dumps(reading, sort_keys=True).encode()).hexdigest()[:16]
    path = run_dirs[0] / STRUCTURE_FILE.format(key=key)
    if path.exists():
        record = read_json(path, f"delete {path} to read the runs' dumps again", _STRUCTURE_SCHEMA)
        return SnapshotStructure(**{**record["structure"], "h_by_seed": tuple(record["structure"]["h_by_seed"])})
    runs = []
    for run_dir in run_dirs:            # each run from where its CM is stationary, then its solid fraction too
        run_dir.check_not_packed(f"{path.name} is not stored for this reading (a packed run keeps the "
                                 "structures read before it was packed): measure the point where its dumps are")
        first_step = 0
        if not from_start:                  # from_start reads no series: nothing is cut
            series = run_dir.series_columns(cache=False)
            first_step = params.steps(cm_stationary_from(series["time"], series["cm_y"], transient_time))
        runs.append([frame for frame in iter_frames(run_dir / "dump.lammpstrj") if frame.step >= first_step])
    structure, starts, stationary, h_by_seed = pooled_structure(runs, params.width, params.diameter,
                                                                min_flat_length, cut=not from_start)
    plateau = structure.profile_plateau
    seen = SnapshotStructure(
        solid_fraction=structure.solid_fraction_mean, solid_fraction_error=structure.solid_fraction_error,
        h=structure.h, plateau_level=structure.plateau_level, close_packed_level=structure.close_packed_level,
        profile_maximum=structure.profile_maximum, flat=is_flat(structure, flat_by), profile_plateau=plateau.length,
        profile_plateau_level=plateau.level, window_start_step=int(max(starts)), stationary=stationary,
        h_by_seed=h_by_seed)
    write_json(path, {"reading": reading, "structure": asdict(seen)}, default=float)
    return seen


_STRUCTURE_SCHEMA = {"reading": OBJECT, "structure": {
    **{name: NUMBER for name in ("solid_fraction", "solid_fraction_error", "h", "plateau_level", "close_packed_level",
                                 "profile_maximum", "profile_plateau", "profile_plateau_level")},
    "flat": BOOL, "stationary": BOOL, "window_start_step": WHOLE, "h_by_seed": [NUMBER]}}

def drop_probe_outputs(runs_root: str | Path) -> tuple[int, int]:
    """Drop the dumps and profiles of the calibration probes of measured points under ``runs_root``
    that the points did not measure (a probe writes them only because it may become its point's
    measured run), marking each packed (:data:`~lmpgran.lifecycle.rundir.PACKED_FILE`: asked to go
    further, it runs again from its start); returns (probes thinned, bytes freed).  The measured runs
    are those the points' stored structures (:data:`STRUCTURE_FILE`) name; a probe is its point's
    when it differs from one of them in g and seed alone, so the probes of points still being
    calibrated are left alone and this may run at any time."""
    from lmpgran.lifecycle.rundir import PACKED_FILE, RunDirectory

    def point_of(params: SimulationParams) -> str:
        return json.dumps({k: v for k, v in params.to_dict().items() if k not in ("gravity", "seed")}, sort_keys=True)

    runs_root = Path(runs_root)
    measured = set()
    for path in runs_root.rglob(STRUCTURE_FILE.format(key="*")):
        record = read_json(path, f"delete {path} to read the runs' dumps again", _STRUCTURE_SCHEMA)
        measured.update(record["reading"]["runs"])
    run_dirs = [RunDirectory(p.parent) for p in sorted(runs_root.rglob("params.json"))]
    points = {point_of(r.params()) for r in run_dirs if r.path.name in measured}
    thinned = freed = 0
    for run_dir in run_dirs:
        outputs = [run_dir / name for name in ("dump.lammpstrj", "profile.dat", "solid_profile.dat")]
        if (run_dir.path.name in measured or not any(p.exists() for p in outputs) or run_dir.is_locked()
                or point_of(run_dir.params()) not in points):
            continue
        dropped = [p for p in outputs if p.exists()]
        write_json(run_dir / PACKED_FILE, {"dump": "none", "dropped": [p.name for p in dropped],
                                           "by": "the transition stage: a calibration probe its point did not measure"})
        for path in dropped:
            freed += path.stat().st_size
            path.unlink()
        run_dir.remove_caches()
        thinned += 1
    return thinned, freed


def is_flat(structure: StructureSummary, flat_by: str) -> bool:
    """Whether the time-averaged structure has a flat region, read by ``flat_by``: "solid" its
    solid-order h >= min_flat_length; "profile" the d x d profile's plateau about its maximum that
    long; "packed" that plateau, at >= PACKED_FRACTION of the close-packed level too (the paper's
    "almost completely packed")."""
    if flat_by == "solid":
        return structure.flat_region
    plateau = structure.profile_plateau
    long_enough = plateau.length >= structure.min_flat_length * structure.diameter
    return long_enough and (flat_by == "profile" or plateau.level >= PACKED_FRACTION * structure.close_packed_level)


def cm_stationary_from(time, cm_y, transient_time: float) -> float:
    """The time [tau] from which a run's CM_y [d] is stationary: the end of its MSER-5 transient, and
    not before ``transient_time`` -- the cut the held calibration makes of the same series, so that a
    point averages the window whose CM was calibrated, not a slow start above it."""
    from lmpgran.analysis.timeseries import mser_truncation

    time, cm_y = np.asarray(time, dtype=float), np.asarray(cm_y, dtype=float)
    cut = max(int((time < transient_time).sum()), mser_truncation(cm_y))
    return float(time[min(cut, len(time) - 1)]) if len(time) else transient_time


def averaged_cm(run_dirs: list, window_start: float) -> float:
    """Mean CM_y [d] of the runs' series from ``window_start`` [tau] on, the samples of all runs pooled.

    The calibration probes fix g on their own window; this is the CM of the window the point
    actually averages, which a solid block forming after the probes' window lowers."""
    values = [series["cm_y"][series["time"] >= window_start]
              for series in (run_dir.series_columns(cache=False) for run_dir in run_dirs)]
    return float(np.concatenate(values).mean())


def _frame_structures(frames: list, width: float, diameter: float) -> list:
    """The per-snapshot structure of each of ``frames`` (Frames or (N, 2) centres [d]), computed once."""
    from lmpgran.analysis.flat_region import StructureSeries  # freud: only where structure is measured
    from lmpgran.io.dumps import Frame

    series = StructureSeries(width, diameter=diameter)
    return [series.structure_of(f.positions if isinstance(f, Frame) else f) for f in frames]


def _summary_of(structures: list, width: float, diameter: float, min_flat_length: float):
    """The StructureSummary of already analysed snapshots."""
    from lmpgran.analysis.flat_region import StructureSeries

    series = StructureSeries(width, diameter=diameter, min_flat_length=min_flat_length)
    for structure in structures:
        series.add_structure(structure)
    return series.summary()


def _steady(structures: list, width: float, diameter: float, min_flat_length: float, cut: bool = True):
    """(summary after the MSER-5 cut, snapshots cut, stationary) of analysed snapshots (:func:`steady_structure`);
    without ``cut``, of all of them (stationary: their halves agree within 3 errors)."""
    from lmpgran.analysis.timeseries import MIN_BLOCKS, halves_agree, steady_mean

    summary = _summary_of(structures, width, diameter, min_flat_length)
    if len(structures) < 4 * MIN_BLOCKS:
        return summary, 0, False
    if not cut:
        return summary, 0, halves_agree(summary.solid_fraction)
    steady = steady_mean(summary.solid_fraction)
    if steady.truncation:
        summary = _summary_of(structures[steady.truncation:], width, diameter, min_flat_length)
    return summary, steady.truncation, steady.halves_agree


def steady_structure(frames: list, width: float, diameter: float = 1.0, min_flat_length: float = MIN_FLAT_LENGTH):
    """(StructureSummary, snapshots cut as transient, stationary) of the snapshots after the least transient.

    The MSER-5 rule on the per-snapshot solid fraction ends the transient (at most half the
    snapshots cut); the summary is of the snapshots after it.  ``stationary``: the two halves
    of what is kept agree within 3 combined batch-means errors; with fewer than 4 x MIN_BLOCKS
    snapshots nothing is cut and the point cannot be called stationary.  ``width``, ``diameter`` [d];
    ``min_flat_length`` [d] decides the summary's flat_region.  Each snapshot is analysed once.
    """
    return _steady(_frame_structures(frames, width, diameter), width, diameter, min_flat_length)


def pooled_structure(runs: list[list], width: float, diameter: float = 1.0, min_flat_length: float = MIN_FLAT_LENGTH,
                     cut: bool = True):
    """(StructureSummary, first kept step of each run, all stationary, h of each run) of independent runs.

    ``runs`` holds each seed's Frames after the least transient; each run is cut where its own
    transient ends (:func:`steady_structure`) and the kept snapshots of all runs are pooled into
    one summary, so h is that of the pooled solid row fraction, not a mean of the runs' h.
    ``width``, ``diameter``, ``min_flat_length`` [d].  Each snapshot is analysed once.  Without
    ``cut``, every snapshot is kept.
    """
    kept, starts, stationary, h_by_run = [], [], True, []
    for frames in runs:
        structures = _frame_structures(frames, width, diameter)
        summary, first, steady = _steady(structures, width, diameter, min_flat_length, cut)
        kept.extend(structures[first:])
        starts.append(frames[first].step)
        stationary = stationary and steady
        h_by_run.append(summary.h)
    pooled = summary if len(runs) == 1 else _summary_of(kept, width, diameter, min_flat_length)
    return pooled, starts, stationary, tuple(h_by_run)


def first_gravity(points: list[TransitionPoint], eta: float, default: float) -> float:
    """g to start a calibration at ``eta`` from: log-log inter- (or extra-)polation of the measured points."""
    known = sorted((p.eta, p.gravity) for p in points)
    if not known:
        return default
    if len(known) == 1:
        return known[0][1]
    inside = next((i for i in range(1, len(known)) if eta <= known[i][0]), len(known) - 1)
    (e1, g1), (e2, g2) = known[inside - 1], known[inside]      # the two nearest: extrapolated outside
    if e1 == e2:
        return g1
    slope = math.log(g2 / g1) / math.log(e2 / e1)
    return g1 * (eta / e1) ** slope


def bracket_of(points: list[TransitionPoint]) -> tuple[tuple[float, float], bool]:
    """(largest eta without a flat region below the first with one, that first eta), and monotonicity."""
    ordered = sorted(points, key=lambda p: p.eta)
    flat = [p.eta for p in ordered if p.flat]
    high = min(flat) if flat else math.inf
    below = [p.eta for p in ordered if not p.flat and p.eta < high]
    monotonic = not any(not p.flat and p.eta > high for p in ordered)
    return (max(below) if below else 0.0, high), monotonic


def k_section(measure: Callable[[list[float], list[TransitionPoint]], list[TransitionPoint]], eta_low: float,
              eta_high: float, rel_tolerance: float, max_points: int, per_round: int) -> list[TransitionPoint]:
    """The points of the search: ``measure(etas, known)`` measures a round of etas given the points known.

    Both ends first; the bracket widened by factors of 2 (at most MAX_WIDENINGS times) while its
    ends agree; then rounds of ``per_round`` etas splitting it into equal parts in log eta, until
    eta_high / eta_low <= 1 + ``rel_tolerance`` or ``max_points`` are measured.
    """
    points: list[TransitionPoint] = []

    def add(etas: list[float]) -> None:
        new = [e for e in etas if all(abs(e / p.eta - 1) > 1e-9 for p in points)][: max_points - len(points)]
        points.extend(measure(new, list(points)))

    add([eta_low, eta_high])
    for _ in range(MAX_WIDENINGS):
        ends = {p.eta: p.flat for p in points}
        if ends[min(ends)] != ends[max(ends)] or len(points) >= max_points:
            break
        add([max(ends) * 2.0] if not ends[max(ends)] else [min(ends) / 2.0])
    while len(points) < max_points:
        (low, high), _ = bracket_of(points)
        if not (0 < low and math.isfinite(high)) or high / low <= 1 + rel_tolerance:
            break
        parts = per_round + 1
        add([low * (high / low) ** (i / parts) for i in range(1, parts)])
    return points


def locate_transition(base: SimulationParams, eta_low: float, eta_high: float, cm_rule: calibrate.CmRule | None = None,
                      rel_tolerance: float = 0.1, max_points: int = 12, executor: Executor = LocalWorkers(2),
                      runs_root: str | Path = "runs/transition", progress: Callable[[TransitionPoint], None] | None = None,
                      per_round: int | None = None, say: Callable[[str], None] = print, **settings) -> TransitionSearch:
    """Bracket eta* of the narrow pipe ``base`` (its b, k, a, V, d) by k-section in log eta.

    Parameters
    ----------
    eta_low, eta_high : the starting bracket [1/tau]; widened by factors of 2 (at most
        MAX_WIDENINGS times) while both ends agree.
    cm_rule : the CM every point is calibrated to (default the paper's, 60 d at every b); above
        b/2, the CM of the bed at rest.
    rel_tolerance : stop when eta_high / eta_low <= 1 + rel_tolerance.
    max_points : most points measured in all.
    executor : what runs the runs (:mod:`lmpgran.campaign.executors`); the points of a round are
        measured side by side, each run given out as soon as a core is free.
    per_round : etas per round of the k-section (default the executor's cores, 2 for Slurm
        waves); fixing it makes the etas measured, and so the cached runs, independent of them.
    settings : ``transient_time``, ``average_time``, ``dump_interval``, ``tolerance``,
        ``calibration_times``, ``max_probes``, ``seeds``, ``min_flat_length`` of :func:`measure_point`.
    """
    search = Search.start(base, eta_low, eta_high, cm_rule, rel_tolerance, max_points, runs_root, progress,
                          cores_of(executor) if per_round is None else per_round, **settings)
    return locate_transitions([search], executor, runs_root, say)[0]


def locate_transitions(searches: list[Search], executor: Executor, directory: str | Path,
                       say: Callable[[str], None] = print) -> list[TransitionSearch]:
    """Run several eta* searches side by side: every round of each given to ``executor`` as soon as
    it is known, so that no search waits for another's (``directory``: where job steps and waves
    keep their files)."""
    def look(running: set[str]) -> list[Task]:
        return [task for search in searches for task in search.pending() if task.params.run_id not in running]

    def done(task: Task, error: str | None) -> None:
        if error:
            raise failed(task, error)

    executor.run(look, done, Path(directory), say)
    return [search.result() for search in searches]


@dataclass(eq=False)
class Search:
    """One eta* search replayed over its runs: its settings (:func:`locate_transition`'s), the points
    measured so far, and the points of the whole search once nothing is pending."""

    base: SimulationParams
    eta_low: float
    eta_high: float
    target_cm: float
    rel_tolerance: float
    max_points: int
    runs_root: Path
    progress: Callable[[TransitionPoint], None] | None
    per_round: int
    settings: dict
    measured: dict = field(default_factory=dict)       # eta -> its point, once measured
    shown: set = field(default_factory=set)            # etas given to progress
    points: list | None = None                         # every point, once the search has ended

    @classmethod
    def start(cls, base: SimulationParams, eta_low: float, eta_high: float, cm_rule: calibrate.CmRule | None,
              rel_tolerance: float, max_points: int, runs_root: str | Path,
              progress: Callable[[TransitionPoint], None] | None, per_round: int, **settings) -> Search:
        """A search not yet replayed, its settings checked (ParameterError naming the first bad one)."""
        check_base(base)
        cm_rule = cm_rule or calibrate.CmRule()
        cm_rule.check_for(base.bed_height)
        for name, value, ok, accepted in (
                ("eta_low", eta_low, 0 < eta_low < eta_high, f"0 < eta_low < eta_high = {eta_high} [1/tau]"),
                ("rel_tolerance", rel_tolerance, 0 < rel_tolerance < 10, "a number in (0, 10)"),
                ("max_points", max_points, isinstance(max_points, int) and max_points >= 2, "a whole number >= 2"),
                ("per_round", per_round, isinstance(per_round, int) and 1 <= per_round <= MAX_PER_ROUND,
                 f"a whole number in [1, {MAX_PER_ROUND}]")):
            if not ok:
                raise ParameterError(name, value, accepted)
        check_measurement(base, **settings)
        return cls(base, eta_low, eta_high, cm_rule.target(base.bed_height), rel_tolerance, max_points,
                   Path(runs_root), progress, per_round, settings)

    def measure(self, etas: list[float], known: list[TransitionPoint]) -> list[TransitionPoint]:
        """The round's points, each replayed over its runs (remembered once measured); Pending with
        the runs all of them still need."""
        found, waiting = [], []
        for eta in etas:
            if eta not in self.measured:
                try:
                    self.measured[eta] = measure_point(
                        self.base, eta, self.target_cm, first_gravity(known, eta, self.base.gravity), self.runs_root,
                        **self.settings, advance=planned("point"))
                except Pending as pending:
                    waiting.extend(pending.tasks)
                    continue
            found.append(self.measured[eta])
        if waiting:
            raise Pending(*waiting)
        for point in found:
            if self.progress and point.eta not in self.shown:
                self.progress(point)
                self.shown.add(point.eta)
        return found

    def pending(self) -> list[Task]:
        """The runs the search needs next (none once it has ended)."""
        if self.points is None:
            try:
                self.points = k_section(self.measure, self.eta_low, self.eta_high, self.rel_tolerance,
                                        self.max_points, self.per_round)
            except Pending as pending:
                return list(pending.tasks)
        return []

    def result(self) -> TransitionSearch:
        """The bracket of eta* and (e'b')* of the ended search."""
        points = self.points
        (low, high), monotonic = bracket_of(points)
        by_eta = {p.eta: p for p in points}
        eb = (by_eta[low].eb if low in by_eta else 0.0, by_eta[high].eb if high in by_eta else math.inf)
        converged = 0 < low and math.isfinite(high) and high / low <= 1 + self.rel_tolerance
        settled = all(by_eta[e].stationary for e in (low, high) if e in by_eta)
        return TransitionSearch(base=self.base.to_dict(), target_cm=self.target_cm,
                                points=tuple(sorted(points, key=lambda p: p.eta)), eta_bracket=(low, high),
                                eb_bracket=eb, monotonic=monotonic, settled=settled, converged=converged)


def write_search(search: TransitionSearch, directory: str | Path) -> Path:
    """points.csv and transition.json into ``directory``; returns the JSON's path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    pd.DataFrame([asdict(p) for p in search.points]).to_csv(directory / POINTS_FILE, index=False)
    path = directory / RESULT_FILE
    return write_json(path, search.to_json(), default=float)
