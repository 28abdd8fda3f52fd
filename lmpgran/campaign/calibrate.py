"""Calibration of gravity: the g for which a narrow pipe's steady CM_y matches a target.

The paper fixes V = 2 and, for each (eta, b), tunes g so that CM ~ 60 d in a narrow pipe
(a << b), then uses that g for every width.  CM_y falls with g, steeply near the target,
and a probe's transient lasts ~1000 tau (docs/model.md §6), so:

- every probe starts from the same state, the lattice bed of the given parameters (seed
  included) at rest, and runs ``transient_time + average_time``; its first ``transient_time``
  is never averaged, and the MSER-5 rule may drop more;
- the steady mean comes with a batch-means error, and a probe whose two halves disagree is
  not steady: a calibration ends converged only on a steady probe within the tolerance;
- the search brackets the target by doubling or halving g, then narrows the bracket by
  regula falsi on (log g, log CM) with the Illinois modification, until CM is within
  ``tolerance`` of the target or within two standard errors of it;
- with a ``hold_time``, g must also give the target over the window a measurement averages:
  every probe is a run to ``hold_time``, advanced only over the probe window during the search;
  the chosen one is then continued to ``hold_time`` and g corrected by secant steps on the
  held CMs (docs/studies.md, "Calibrating g").

Probes are ordinary runs under ``runs_root``, so a repeated calibration reuses them.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from lmpgran.analysis.base import check_setting, is_number
from lmpgran.analysis.timeseries import SteadyMean, steady_mean
from lmpgran.errors import CalibrationError, ParameterError
from lmpgran.lifecycle import cost, runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

#: the parameters a calibrated g depends on (its key in the calibration table)
KEY_FIELDS = ("eta", "bed_height", "k", "bottom_velocity", "diameter", "width")
#: fewest series samples in a probe's averaging window (timeseries.steady_mean needs 2 x 8 blocks)
MIN_SAMPLES = 64
#: the search stops when the bracket is narrower than this in log g (0.1 % in g)
MIN_LOG_BRACKET = 1e-3
#: most held probes (probes continued to the hold time) of one calibration
MAX_HELD_PROBES = 4
#: d log CM / d log g assumed for the first correction of a held CM when the probes give none [-]
DEFAULT_LOG_SLOPE = -1.0
#: the largest correction of g in one secant step on held CMs, in log g (a factor of 2)
MAX_LOG_STEP = math.log(2.0)


#: the paper's CM for every b (its "CM ~ 60d is realized for all cases of a << b") [d]
PAPER_CM = 60.0
#: spellings of the calibration rule that are not its names, and the name each means
OTHER_SPELLINGS = {"target_cm": "cm", "target-cm": "cm", "cm-ratio": "cm_ratio", "cm_target": "cm", "target": "cm"}


@dataclass(frozen=True)
class CmRule:
    """The CM_y a calibration aims at: ``cm`` [d] at every b (the paper's rule, 60 d), or ``cm_ratio`` x b.

    Exactly one is given; with neither, the paper's ``cm = 60``.
    """

    cm: float | None = None
    cm_ratio: float | None = None

    def __post_init__(self):
        if self.cm is None and self.cm_ratio is None:
            object.__setattr__(self, "cm", PAPER_CM)
        if self.cm is not None and self.cm_ratio is not None:
            raise ParameterError("cm_ratio", self.cm_ratio, f"no value beside cm = {self.cm}: the calibration rule "
                                 "is either cm (the CM in d at every b) or cm_ratio (the CM in units of b)")
        name, value = self.name_and_value
        check_setting(name, value, "a number > 0" + (" [d]" if name == "cm" else " [b] (CM = cm_ratio x b)"),
                      lambda v: is_number(v) and math.isfinite(v) and v > 0)
        object.__setattr__(self, name, float(value))

    @classmethod
    def from_mapping(cls, values: dict) -> "CmRule":
        """The rule of a table that may hold ``cm`` or ``cm_ratio``; another spelling is refused by name."""
        for other, name in OTHER_SPELLINGS.items():
            if other in values:
                raise ParameterError(other, values[other], f"the calibration rule's own name, '{name}' (the rule "
                                     "is cm = <CM in d at every b>, the paper's 60, or cm_ratio = <CM in units of b>)")
        return cls(values.get("cm"), values.get("cm_ratio"))

    @property
    def name_and_value(self) -> tuple[str, float]:
        return ("cm", self.cm) if self.cm is not None else ("cm_ratio", self.cm_ratio)

    def target(self, bed_height: float) -> float:
        """The CM_y aimed at for a bed of height ``bed_height`` [d]."""
        return self.cm if self.cm is not None else self.cm_ratio * bed_height

    def check_for(self, bed_height: float) -> None:
        """Refuse a target at or below the CM of the bed at rest, b/2, for a bed of ``bed_height`` [d]."""
        if not self.target(bed_height) > 0.5 * bed_height:
            name, value = self.name_and_value
            raise ParameterError(name, value, f"a CM above b/2 = {0.5 * bed_height:g} d (the bed at rest) at "
                                 f"b = {bed_height:g} d; it gives {self.target(bed_height):g} d")

    def to_dict(self) -> dict:
        name, value = self.name_and_value
        return {name: value}

    def text(self) -> str:
        """'CM = 60 d' or 'CM = 2 b'."""
        return f"CM = {self.cm:g} d" if self.cm is not None else f"CM = {self.cm_ratio:g} b"


@dataclass(frozen=True)
class Probe:
    """One probe: a run at gravity g and what its CM_y settled to."""

    gravity: float        # [d/tau^2]
    cm: float             # steady mean CM_y [d]
    cm_error: float       # its standard error [d]
    steady: bool          # the two halves of the averaged window agree
    run_id: str
    atom_steps: float     # of the run up to the end of the averaged window [-]
    wall_time: float      # its share of the run's wall time [s]
    held: bool = False    # averaged up to the calibration's hold time, not over the probe window only


@dataclass(frozen=True)
class Calibration:
    """Result: the chosen g, the CM_y it gives, and every probe on the way."""

    key: dict
    target_cm: float
    gravity: float
    cm: float
    cm_error: float
    converged: bool
    probes: list[Probe] = field(default_factory=list)
    hold_time: float | None = None    # the run time g was held over [tau]; None: the probe window only

    @property
    def atom_steps(self) -> float:
        """Atom-steps of the calibration's runs, each counted once however often it was continued [-]."""
        return sum(max(p.atom_steps for p in self.probes if p.run_id == run_id) for run_id in self._run_ids())

    @property
    def wall_time(self) -> float:
        """Wall time of the calibration's runs [s]."""
        return sum(max(p.wall_time for p in self.probes if p.run_id == run_id) for run_id in self._run_ids())

    @property
    def chosen(self) -> Probe:
        """The probe whose g and CM the calibration reports."""
        return next(p for p in reversed(self.probes) if p.gravity == self.gravity and p.cm == self.cm)

    def _run_ids(self) -> set[str]:
        return {p.run_id for p in self.probes}


def probe_params(base: SimulationParams, gravity: float, transient_time: float, average_time: float,
                 hold_time: float | None = None, keep_output: bool = False) -> SimulationParams:
    """The run of one probe: ``base`` at ``gravity``, to ``transient_time + average_time`` or to
    ``hold_time`` [tau] if that is longer; without ``keep_output``, with no dumps or profiles."""
    run_time = max(transient_time + average_time, hold_time or 0.0)
    if keep_output:
        return base.replace(gravity=gravity, run_time=run_time)
    return base.replace(gravity=gravity, run_time=run_time, dump_interval=0.0, profile_interval=0.0)


def most_atom_steps(base: SimulationParams, transient_time: float, average_time: float, max_probes: int,
                    hold_time: float | None = None, max_held: int = MAX_HELD_PROBES) -> float:
    """Atom-steps of ``max_probes`` probes of ``base`` and, with a ``hold_time`` [tau] beyond the probe
    window, ``max_held`` runs to it: the most one calibration runs [-]."""
    probes = max_probes * cost.atom_steps(probe_params(base, base.gravity, transient_time, average_time))
    if not holds(transient_time, average_time, hold_time):
        return probes
    return probes + max_held * cost.atom_steps(probe_params(base, base.gravity, transient_time, average_time, hold_time))


def holds(transient_time: float, average_time: float, hold_time: float | None) -> bool:
    """Whether a calibration with these times [tau] continues its probes beyond the probe window."""
    return hold_time is not None and hold_time > transient_time + average_time


#: how a calibration gets a probe's run to a time: ``advance(params, runs_root, until)`` returns its
#: RunDirectory once the run has reached ``until`` [tau] (None: its end); :func:`run_now` runs it
#: here, :func:`lmpgran.campaign.tasks.advanced` raises Pending for a planner instead
Advance = Callable[[SimulationParams, Path, "float | None"], RunDirectory]


def run_now(params: SimulationParams, runs_root: str | Path, until: float | None) -> RunDirectory:
    """Run (or reuse) the run of ``params`` under ``runs_root`` up to ``until`` [tau] in this process."""
    return runner.run(params, runs_root, progress=False, until=until).run_dir


def run_probe(params: SimulationParams, transient_time: float, runs_root: str | Path,
              window_end: float | None = None, held: bool = False, advance: Advance = run_now) -> Probe:
    """Advance a probe up to ``window_end`` [tau] (None: its whole run) and measure its steady CM_y;
    ``held``: the run is continued to the calibration's hold time."""
    return probe_of(advance(params, Path(runs_root), window_end), params, transient_time, window_end, held)


def probe_of(run_dir: RunDirectory, params: SimulationParams, transient_time: float, window_end: float | None,
             held: bool = False) -> Probe:
    """The probe a run directory holds: its steady CM_y from ``transient_time`` to ``window_end`` [tau]
    (None: the end of the run), which the run must have reached."""
    series = run_dir.series()
    if window_end is not None:
        series = series[series["time"] <= window_end + 0.5 * params.sample_interval]
    skip = int((series["time"] < transient_time).sum())
    try:
        stats: SteadyMean = steady_mean(series["cm_y"].to_numpy(), min_truncation=skip)
    except ValueError as exc:
        raise CalibrationError(f"probe {params.run_id} at g = {params.gravity}: {exc}") from None
    manifest = run_dir.manifest()
    reached = int(run_dir.status()["step"])
    steps = min(reached, params.n_steps if window_end is None else params.steps(window_end))
    return Probe(params.gravity, stats.mean, stats.error, stats.halves_agree, params.run_id,
                 float(manifest["n_atoms"] * steps), float(manifest["wall_time_s"]) * steps / max(reached, 1), held)


def find_gravity(measure: Callable[[float], Probe], target_cm: float, g_start: float,
                 tolerance: float = 0.02, max_probes: int = 12, hold: Callable[[float], Probe] | None = None,
                 max_held: int = MAX_HELD_PROBES) -> tuple[float, Probe, bool, list[Probe]]:
    """Search g [d/tau^2] with CM(g) = ``target_cm`` [d]; ``measure(g)`` runs one probe.

    ``hold(g)``, if given, measures g over the whole window the calibration must hold for (the
    probe at g continued): the probe search's g is then corrected by secant steps in (log g,
    log CM) on held CMs, at most ``max_held`` of them, until one is on target.  The result is
    converged only if the chosen probe is on target and steady.  Returns the chosen g, its
    probe, whether it converged, and all probes in order (held ones last).
    """
    probes = _probe_search(measure, target_cm, g_start, tolerance, max_probes)
    best = _closest(probes, target_cm, tolerance)
    if hold is not None:
        held = _hold_search(hold, target_cm, best.gravity, tolerance, _log_slope(probes, best), max_held)
        probes, best = probes + held, _closest(held, target_cm, tolerance)
    return best.gravity, best, on_target(best, target_cm, tolerance) and best.steady, probes


def on_target(probe: Probe, target_cm: float, tolerance: float) -> bool:
    """The probe's CM is within ``tolerance`` (a fraction) of ``target_cm`` [d], or within two of its errors."""
    return abs(probe.cm - target_cm) <= max(tolerance * target_cm, 2.0 * probe.cm_error)


def _closest(probes: list[Probe], target_cm: float, tolerance: float) -> Probe:
    """The steady on-target probe closest to the target, else the closest."""
    return min(probes, key=lambda p: (not (p.steady and on_target(p, target_cm, tolerance)), abs(_misfit(p, target_cm))))


def _probe_search(measure: Callable[[float], Probe], target_cm: float, g_start: float, tolerance: float,
                  max_probes: int) -> list[Probe]:
    """The probes of the bracketing and regula-falsi search, ending with the first on target."""
    probes: list[Probe] = []

    def probe(g: float) -> Probe:
        if len(probes) >= max_probes:
            raise _OutOfProbes
        probes.append(measure(g))
        return probes[-1]

    def done(p: Probe) -> bool:
        return on_target(p, target_cm, tolerance)

    try:
        first = probe(g_start)
        if done(first):
            return probes
        # bracket: CM falls with g, so a CM above the target asks for more gravity
        factor = 2.0 if first.cm > target_cm else 0.5
        previous, current = first, probe(g_start * factor)
        while (current.cm > target_cm) == (previous.cm > target_cm) and not done(current):
            previous, current = current, probe(current.gravity * factor)
        if done(current):
            return probes
        high, low = (previous, current) if previous.cm > target_cm else (current, previous)
        f_high, f_low, kept = _misfit(high, target_cm), _misfit(low, target_cm), None
        while abs(math.log(high.gravity / low.gravity)) > MIN_LOG_BRACKET:
            x_high, x_low = math.log(high.gravity), math.log(low.gravity)
            trial = probe(math.exp((x_high * f_low - x_low * f_high) / (f_low - f_high)))
            if done(trial):
                return probes
            # Illinois: when the same end survives twice, halve its misfit so the next point moves it
            if trial.cm > target_cm:
                high, f_high = trial, _misfit(trial, target_cm)
                f_low = f_low / 2.0 if kept == "low" else f_low
                kept = "low"
            else:
                low, f_low = trial, _misfit(trial, target_cm)
                f_high = f_high / 2.0 if kept == "high" else f_high
                kept = "high"
    except _OutOfProbes:
        pass
    return probes


class _OutOfProbes(Exception):
    pass


def _misfit(p: Probe, target_cm: float) -> float:
    return math.log(p.cm / target_cm)


def _secant_slope(a: Probe, b: Probe) -> float | None:
    """d log CM / d log g between two probes, if CM falls between them [-]; else None."""
    if a.gravity == b.gravity or a.cm == b.cm:
        return None
    slope = math.log(a.cm / b.cm) / math.log(a.gravity / b.gravity)
    return slope if slope < 0 else None


def _log_slope(probes: list[Probe], best: Probe) -> float:
    """d log CM / d log g between ``best`` and the probe nearest to it in log g (of another g and CM),
    if CM falls there; else DEFAULT_LOG_SLOPE [-]."""
    others = [p for p in probes if p.gravity != best.gravity and p.cm != best.cm]
    if not others:
        return DEFAULT_LOG_SLOPE
    near = min(others, key=lambda p: abs(math.log(p.gravity / best.gravity)))
    return _secant_slope(near, best) or DEFAULT_LOG_SLOPE


def _hold_search(hold: Callable[[float], Probe], target_cm: float, g: float, tolerance: float, slope: float,
                 max_held: int) -> list[Probe]:
    """Held probes from ``g`` on, until one is on target or ``max_held`` are run: each g a secant step
    (slope of the last two held CMs, else ``slope``) of at most MAX_LOG_STEP, or, once held CMs lie
    on both sides of the target, the geometric mean of the closest g on either side (bisection:
    where the block forms within the held window at one g and not at a slightly smaller one, the
    held CM(g) jumps, and a secant across the jump overshoots)."""
    held = [hold(g)]
    while not on_target(held[-1], target_cm, tolerance) and len(held) < max_held:
        last = held[-1]
        above = [p.gravity for p in held if p.cm > target_cm]      # CM falls with g: these need more g
        below = [p.gravity for p in held if p.cm < target_cm]
        if above and below and max(above) < min(below):
            held.append(hold(math.sqrt(max(above) * min(below))))
            continue
        earlier = [p for p in held[:-1] if p.gravity != last.gravity and p.cm != last.cm]
        if earlier:
            slope = _secant_slope(last, earlier[-1]) or slope
        step = max(-MAX_LOG_STEP, min(MAX_LOG_STEP, -_misfit(last, target_cm) / slope))
        held.append(hold(last.gravity * math.exp(step)))
    return held


def calibrate(base: SimulationParams, target_cm: float = 60.0, g_start: float | None = None,
              transient_time: float = 1000.0, average_time: float = 2000.0, tolerance: float = 0.02,
              max_probes: int = 12, runs_root: str | Path = "runs/calibration",
              table: str | Path | None = None, progress: Callable[[Probe], None] | None = None,
              hold_time: float | None = None, keep_output: bool = False,
              max_held: int = MAX_HELD_PROBES, advance: Advance = run_now) -> Calibration:
    """Find g for ``base`` (its eta, b, k, V, d and a narrow width) so that steady CM_y ~ ``target_cm``.

    ``g_start`` defaults to ``base.gravity``.  With ``hold_time`` [tau] beyond the probe window,
    g must give the target CM from ``transient_time`` to ``hold_time`` too (module notes), with at
    most ``max_held`` held probes; ``keep_output`` keeps ``base``'s dumps and profiles in the probes,
    so that the chosen one is itself a measurement's run.  ``advance`` gets each probe's run
    (:data:`Advance`: run here, or raise Pending for a planner).  The result is appended to
    ``table`` (CSV) if given.
    """
    for name, value, ok, accepted in (
            ("target_cm", target_cm, lambda v: is_number(v) and v > 0, "a number > 0 [d]"),
            ("tolerance", tolerance, lambda v: is_number(v) and 0 < v < 1, "a fraction in (0, 1)"),
            ("transient_time", transient_time, lambda v: is_number(v) and v >= 0, "a number >= 0 [tau]"),
            ("average_time", average_time, lambda v: is_number(v) and v >= MIN_SAMPLES * base.sample_interval,
             f">= {MIN_SAMPLES} sample intervals = {MIN_SAMPLES * base.sample_interval:g} tau"),
            ("max_probes", max_probes, lambda v: isinstance(v, int) and v >= 2, "a whole number >= 2"),
            ("g_start", g_start, lambda v: v is None or (is_number(v) and v > 0), "None or a number > 0 [d/tau^2]"),
            ("hold_time", hold_time, lambda v: v is None or (is_number(v) and math.isfinite(v) and v > 0),
             "None or a time > 0 [tau]"),
            ("max_held", max_held, lambda v: isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 100,
             "a whole number in [1, 100]")):
        check_setting(name, value, accepted, ok)
    try:
        probe_params(base, g_start or base.gravity, transient_time, average_time, hold_time, keep_output)
    except ParameterError as exc:
        raise ParameterError("transient_time + average_time", transient_time + average_time,
                             f"a probe length the parameters accept: {exc}") from None
    if table is not None:
        check_table_path(table)
    if base.width >= base.bed_height:
        raise CalibrationError(f"width = {base.width} d is not narrow: calibrate in a pipe with a << b "
                               f"(b = {base.bed_height} d; the paper uses a = 9 d)")

    held = holds(transient_time, average_time, hold_time)

    def measure(g: float, whole: bool = False) -> Probe:
        params = probe_params(base, g, transient_time, average_time, hold_time, keep_output)
        window_end = None if whole or not held else transient_time + average_time
        found = run_probe(params, transient_time, runs_root, window_end, held=whole, advance=advance)
        if progress:
            progress(found)
        return found

    gravity, best, converged, probes = find_gravity(
        measure, target_cm, g_start or base.gravity, tolerance, max_probes,
        hold=(lambda g: measure(g, whole=True)) if held else None, max_held=max_held)
    key = {name: getattr(base, name) for name in KEY_FIELDS}
    result = Calibration(key, target_cm, gravity, best.cm, best.cm_error, converged, probes,
                         hold_time if held else None)
    if table is not None:
        append_to_table(result, table)
    return result


def append_to_table(result: Calibration, table: str | Path) -> None:
    """Add a calibration to the CSV table of calibrations (one row per key and target)."""
    row = {**result.key, "target_cm": result.target_cm, "gravity": result.gravity, "cm": result.cm,
           "cm_error": result.cm_error, "converged": result.converged, "n_probes": len(result.probes),
           "hold_time": result.hold_time,
           "atom_steps": result.atom_steps, "wall_time_s": result.wall_time,
           "probes": json.dumps([asdict(p) for p in result.probes]), "date": time.strftime("%Y-%m-%d %H:%M")}
    path = Path(table)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "w") as lock:      # calibrations may run side by side
        fcntl.flock(lock, fcntl.LOCK_EX)
        frame = read_table(path) if path.exists() and path.stat().st_size else pd.DataFrame()
        if len(frame):
            same = (frame[list(KEY_FIELDS)] == pd.Series(result.key)).all(axis=1) & (frame["target_cm"] == result.target_cm)
            frame = frame[~same]
        tmp = path.with_name(path.name + ".tmp")
        pd.concat([frame, pd.DataFrame([row])], ignore_index=True).to_csv(tmp, index=False)
        os.replace(tmp, path)


def lookup_gravity(table: str | Path, params: SimulationParams, target_cm: float = 60.0) -> float:
    """The calibrated g for the (eta, b, k, V, d) of ``params`` (any width), from a CSV table."""
    frame = read_table(table)
    match = frame["target_cm"] == target_cm
    for name in KEY_FIELDS:
        if name != "width":
            match &= frame[name] == getattr(params, name)
    rows = frame[match & frame["converged"]]
    if rows.empty:
        raise CalibrationError(f"no converged calibration in {table} for eta = {params.eta}, b = {params.bed_height}, "
                               f"k = {params.k}, V = {params.bottom_velocity}, target CM = {target_cm}: run lmpgran calibrate")
    return float(rows["gravity"].iloc[-1])


#: log g = c0 + c1 log eta + c2 log b' through 24 calibrations of this project (k = 8000, V = 2,
#: a = 9 d, CM = 2b, b' = 15-40, eta = 0.5-6; docs/model.md §6): it predicts their g to a median
#: 4.7 % (max 14.5 %); the starting guess when a table holds too few calibrations of its own
MEASURED_GRAVITY_FIT = (-1.716, -0.790, -1.361)


def gravity_guess(table: str | Path | None, base: SimulationParams, target_cm: float) -> float:
    """g [d/tau^2] to start calibrating ``base`` (its eta, b, k, V, d, a) for CM = ``target_cm`` [d].

    A least-squares fit of log g against log eta and log b' through the converged rows of
    ``table`` with the same k, V, d, width and target_cm / b: all three coefficients with at
    least two etas and two bs among >= 4 rows, else the exponents of MEASURED_GRAVITY_FIT with
    only c0 fitted (from >= 1 row), else MEASURED_GRAVITY_FIT itself.
    """
    x = (math.log(base.eta), math.log(base.bed_height / base.diameter))
    rows = _similar_rows(table, base, target_cm) if table is not None and Path(table).exists() else None
    c0, c1, c2 = MEASURED_GRAVITY_FIT
    if rows is not None and len(rows):
        log_eta, log_b = np.log(rows["eta"].to_numpy()), np.log((rows["bed_height"] / rows["diameter"]).to_numpy())
        log_g = np.log(rows["gravity"].to_numpy())
        if len(rows) >= 4 and len(set(log_eta)) >= 2 and len(set(log_b)) >= 2:
            design = np.column_stack([np.ones_like(log_eta), log_eta, log_b])
            (c0, c1, c2), *_ = np.linalg.lstsq(design, log_g, rcond=None)
        else:
            c0 = float(np.mean(log_g - c1 * log_eta - c2 * log_b))
    return float(math.exp(c0 + c1 * x[0] + c2 * x[1]))


def _similar_rows(table: str | Path, base: SimulationParams, target_cm: float) -> pd.DataFrame:
    """Converged rows of ``table`` calibrated like ``base`` (same k, V, d, width, CM / b)."""
    frame = read_table(table)
    match = frame["converged"].astype(bool)
    for name in ("k", "bottom_velocity", "diameter", "width"):
        match &= np.isclose(frame[name], getattr(base, name))
    match &= np.isclose(frame["target_cm"] / frame["bed_height"], target_cm / base.bed_height)
    return frame[match]


#: columns a calibration table must have, with their kinds
TABLE_COLUMNS = {**{name: "number" for name in KEY_FIELDS}, "target_cm": "number", "gravity": "number",
                 "converged": "bool"}


def read_table(table: str | Path) -> pd.DataFrame:
    """The calibration table written by append_to_table, refused with CalibrationError if it is not one."""
    try:
        frame = pd.read_csv(table)
    except (OSError, ValueError) as exc:             # pandas' parser and empty-data errors, undecodable bytes
        raise CalibrationError(f"calibration table {table} cannot be read as CSV ({exc}); "
                               "expected the table written by lmpgran calibrate --table") from None
    for column, kind in TABLE_COLUMNS.items():
        values = frame.get(column)
        good = values is not None and (pd.api.types.is_bool_dtype(values) if kind == "bool"
                                       else pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values))
        if not good:
            found = "missing" if values is None else f"of type {values.dtype}"
            raise CalibrationError(f"calibration table {table}: column '{column}' is {found}, expected {kind}s; "
                                   "expected the table written by lmpgran calibrate --table")
    return frame


def check_table_path(table: str | Path) -> None:
    """Refuse, before any probe runs, a table path that could not be read or written at the end."""
    path = Path(table)
    if path.exists():
        if not path.is_file():
            raise CalibrationError(f"calibration table {table} is not a file (a directory?); give a CSV file path")
        if not os.access(path, os.R_OK | os.W_OK):
            raise CalibrationError(f"calibration table {table} is not readable and writable")
        if path.stat().st_size:
            read_table(path)
        return
    parent = next((p for p in path.absolute().parents if p.exists()), None)
    if parent is None or not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise CalibrationError(f"calibration table {table} cannot be created: {parent} is not a writable directory")
