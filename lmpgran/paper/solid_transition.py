"""The transition stage of a reproduction: eta* located at every b, and the sweep etas chosen from it.

Before its sweeps, every preset brackets the critical dissipation eta* of the narrow pipe (its
``narrow_width``, g calibrated by its ``cm_rule``) at the bed heights of its :class:`TransitionSettings`
with :func:`lmpgran.campaign.transition.locate_transition`, and its sweep etas are multiples of
the measured eta* (:func:`sweep_etas`): the eta values come from our (e'b')*, not the paper's.
Everything lives under ``<preset directory>/transition/``::

    runs/                   the measured runs (and runs/calibration/ their g calibrations), by run id
    b<b>/transition.json    the search at one b (settings, points, brackets); b<b>/points.csv

A repeated stage finds every run complete and only reads it.  The measured runs are analysed
like the sweep points (:func:`lmpgran.analysis.run_analysis.load_or_analyze`, the window after
the search's transient) so that the figures can draw their packing profiles.

Units: eta [1/tau], lengths [d], times [tau], g [d/tau^2].
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from lmpgran.analysis.flat_region import MIN_FLAT_LENGTH
from lmpgran.campaign import calibrate, store, transition
from lmpgran.errors import LmpgranError, ParameterError, RunDirectoryError
from lmpgran.io import tables
from lmpgran.io.jsonfile import BOOL, NUMBER, OBJECT, PAIR, TEXT, read_json, write_json
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

STAGE_DIR = "transition"
POINTS_TABLE = "transition_results.parquet"
#: the parts of a search's transition.json that the report reads back
SEARCH_SCHEMA = {"target_cm": NUMBER, "eta_bracket": PAIR, "eb_bracket": PAIR, "monotonic": BOOL, "converged": BOOL,
                 "settings?": OBJECT,
                 "points": [{"eta": NUMBER, "gravity": NUMBER, "inelasticity": NUMBER, "eb": NUMBER, "h": NUMBER,
                             "h_over_b2": NUMBER, "flat": BOOL, "run_id": TEXT, "run_cm?": NUMBER}]}


@dataclass(frozen=True)
class TransitionSettings:
    """How a preset locates eta*.

    Attributes
    ----------
    start_brackets : tuple of (b [d], eta_low [1/tau], eta_high [1/tau])
        The bed heights to locate eta* at, each with its starting bracket (widened by factors of
        2 while its ends agree).
    transient_time, average_time : float
        Never-averaged start and averaged window of every measured run [tau].
    dump_interval : float
        Snapshots of the measured runs, whose solid structure decides "flat region" [tau].
    rel_tolerance : float
        The search stops when eta_high / eta_low <= 1 + rel_tolerance [-].
    max_points : int
        Most etas measured per b.
    per_round : int
        Etas per round of the k-section, whatever the number of workers (so the etas measured,
        and the cached runs, do not depend on ``--workers``).
    calibration_times : tuple of float
        (transient, averaged) of every calibration probe of g [tau].
    calibration_tolerance : float
        Accepted relative misfit of the calibrated CM [-].
    max_probes : int
        Most calibration probes per eta.
    min_flat_length : float
        Least h of a flat region [d] (default flat_region.MIN_FLAT_LENGTH).
    """

    start_brackets: tuple[tuple[float, float, float], ...]
    transient_time: float
    average_time: float
    dump_interval: float
    rel_tolerance: float
    max_points: int
    per_round: int
    calibration_times: tuple[float, float]
    calibration_tolerance: float
    max_probes: int
    min_flat_length: float = MIN_FLAT_LENGTH

    @property
    def bed_heights(self) -> tuple[float, ...]:
        """b of the searches [d]."""
        return tuple(b for b, _, _ in self.start_brackets)

    def measurement(self) -> dict:
        """The keyword settings of :func:`~lmpgran.campaign.transition.measure_point`."""
        return {"transient_time": self.transient_time, "average_time": self.average_time,
                "dump_interval": self.dump_interval, "tolerance": self.calibration_tolerance,
                "calibration_times": tuple(self.calibration_times), "max_probes": self.max_probes,
                "min_flat_length": self.min_flat_length}


def stage_dir(directory: str | Path) -> Path:
    """``<preset directory>/transition``."""
    return Path(directory) / STAGE_DIR


def search_dir(directory: str | Path, bed_height: float) -> Path:
    """Where the search at ``bed_height`` [d] is stored."""
    return stage_dir(directory) / f"b{bed_height:g}"


def search_base(preset, bed_height: float, eta: float) -> SimulationParams:
    """The narrow pipe of the preset at ``bed_height`` [d], first guess of g for ``eta`` [1/tau]
    (:func:`lmpgran.campaign.calibrate.gravity_guess`)."""
    base = SimulationParams(width=preset.narrow_width, bed_height=bed_height, eta=eta, k=preset.k,
                            sample_interval=preset.sample_interval, restart_interval=preset.restart_interval)
    return base.replace(gravity=calibrate.gravity_guess(None, base, preset.target_cm_for(bed_height)))


def most_atom_steps(preset) -> float:
    """Atom-steps of the eta* searches if each measured its most etas, probes included [-]."""
    settings = preset.transition
    return sum(transition.most_atom_steps(search_base(preset, b, eta_high), eta_high, settings.max_points,
                                          settings.transient_time, settings.average_time,
                                          tuple(settings.calibration_times), settings.max_probes)
               for b, _, eta_high in settings.start_brackets)


def _stored_settings(preset) -> dict:
    """What a stored search must have been run with to be this preset's (compared on reading it)."""
    return {"measurement": {k: list(v) if isinstance(v, tuple) else v
                            for k, v in preset.transition.measurement().items()},
            "rel_tolerance": preset.transition.rel_tolerance, "max_points": preset.transition.max_points,
            "per_round": preset.transition.per_round,
            "width": preset.narrow_width, "k": preset.k, "cm_rule": preset.cm_rule.to_dict()}


def run_searches(preset, directory: str | Path, executor, progress=None, say=print) -> dict[float, transition.TransitionSearch]:
    """Locate eta* at every b of ``preset.transition``, the searches side by side, their runs given to
    ``executor`` (:mod:`lmpgran.campaign.executors`)."""
    settings = preset.transition
    runs_root = stage_dir(directory) / store.RUNS_DIR
    searches = [transition.Search.start(search_base(preset, b, math.sqrt(eta_low * eta_high)), eta_low, eta_high,
                                        preset.cm_rule, settings.rel_tolerance, settings.max_points, runs_root,
                                        progress, settings.per_round, **settings.measurement())
                for b, eta_low, eta_high in settings.start_brackets]
    found = {}
    for b, search in zip(settings.bed_heights, transition.locate_transitions(searches, executor, runs_root, say)):
        path = transition.write_search(search, search_dir(directory, b))
        record = json.loads(path.read_text())
        record["settings"] = _stored_settings(preset)
        write_json(path, record, default=float)
        found[b] = search
    return found


def stored_searches(preset, directory: str | Path) -> dict[float, dict]:
    """The stored search of every b of the preset (transition.json as a dict), refused if missing or
    run with other settings."""
    found = {}
    for b in preset.transition.bed_heights:
        path = search_dir(directory, b) / transition.RESULT_FILE
        if not path.exists():
            raise LmpgranError(f"no transition search {path}: run the preset first (the transition stage)")
        record = read_json(path, "delete it and run the preset again (its runs are kept and reused)",
                           SEARCH_SCHEMA)
        if record.get("settings") != _stored_settings(preset):
            raise LmpgranError(f"{path} was run with other transition settings than the preset's: run the preset "
                               "again (its runs are reused where they match)")
        found[b] = record
    return found


def eta_star_estimate(search: dict | transition.TransitionSearch) -> float:
    """The geometric middle of a search's eta* bracket [1/tau]; refused when the search bracketed nothing."""
    low, high = search["eta_bracket"] if isinstance(search, dict) else search.eta_bracket
    if not (low > 0 and math.isfinite(high)):
        where = "no eta had a flat region" if not math.isfinite(high) else "every eta had a flat region"
        raise LmpgranError(f"the transition search found no bracket of eta* ({where}; bracket ({low:g}, {high:g})): "
                           "widen the preset's start bracket")
    return math.sqrt(low * high)


def round_significant(value: float, digits: int = 3) -> float:
    """``value`` rounded to ``digits`` significant digits."""
    return float(f"{value:.{digits}g}")


def sweep_etas(search, multiples: tuple[float, ...]) -> tuple[float, ...]:
    """The sweep etas of one b: ``multiples`` x the middle of the eta* bracket, to 3 significant digits [1/tau]."""
    if not multiples or not all(m > 0 for m in multiples):
        raise ParameterError("eta_multiples", multiples, "a non-empty tuple of numbers > 0")
    middle = eta_star_estimate(search)
    return tuple(sorted({round_significant(m * middle) for m in multiples}))


def point_analysis(preset, inelasticity: float, window_start: float | None):
    """The analysis settings of a measured point's run: the window its verdict was read from (from
    ``window_start`` [tau], where its CM and solid fraction are stationary; the search's transient for
    a point stored without it), e'b' from the point's e' [-].  So its profile (Fig. 3), h and solid
    fraction are those of the window that decided "flat"."""
    from lmpgran.analysis import run_analysis

    start = preset.transition.transient_time if window_start is None else window_start
    return run_analysis.AnalysisSettings(discard=start, inelasticity=inelasticity)


def points_table(preset, directory: str | Path, searches: dict[float, dict], analyse: bool = True) -> pd.DataFrame:
    """One row per measured point of every search: its :func:`lmpgran.campaign.store.result_row` (the
    window its verdict was read from analysed, :func:`point_analysis`; with ``analyse`` False only
    stored analyses are read), the search's flat verdict and its h, the target CM and the CM its
    averaged window had (NaN for searches stored before it was recorded).  Nothing is written:
    :func:`write_points_table` writes the table."""
    runs_root = stage_dir(directory) / store.RUNS_DIR
    rows = []
    for b, search in searches.items():
        for point in search["points"]:
            run_dir = RunDirectory.for_run_id(point["run_id"], runs_root)
            try:
                params = run_dir.params()
            except RunDirectoryError:          # a lost run: the point's own values, its row says why
                params = search_base(preset, b, point["eta"]).replace(gravity=point["gravity"])
            settings = point_analysis(preset, point["inelasticity"], point.get("window_start"))
            row = {**store.result_row(params, run_dir, settings, analyse), "run_id": point["run_id"]}
            rows.append({**row, "search_flat": point["flat"], "search_h": point["h"],
                         "search_h_over_b2": point["h_over_b2"], "search_eb": point["eb"],
                         "target_cm": search["target_cm"], "search_run_cm": point.get("run_cm", math.nan)})
    return pd.DataFrame(rows)


def write_points_table(frame: pd.DataFrame, directory: str | Path) -> None:
    """transition_results.parquet, with units, of :func:`points_table`'s table."""
    from lmpgran.analysis.summary import TABLE_UNITS

    units = {**tables.parameter_units(), **TABLE_UNITS, **store.RESULT_UNITS, "search_h": "d", "search_h_over_b2": "-", "search_eb": "-",
             "target_cm": "d", "search_run_cm": "d"}
    tables.write_parquet(frame, Path(directory) / POINTS_TABLE, units)


@dataclass(frozen=True, eq=False)
class TransitionResults:
    """What the figures, claims and report read of the transition stage.

    Attributes
    ----------
    searches : dict
        b [d] -> its stored search (transition.json: ``eta_bracket``, ``eb_bracket``, ``points``,
        ``monotonic``, ``converged``, ``settings``).
    points : pandas.DataFrame
        :func:`points_table` of those searches.
    """

    searches: dict
    points: pd.DataFrame

    @property
    def eb_brackets(self) -> dict[float, tuple[float, float]]:
        """b [d] -> its (e'b')* bracket [-] (Fig. 7 shades it)."""
        return {b: tuple(s["eb_bracket"]) for b, s in self.searches.items()}

    @classmethod
    def empty(cls) -> TransitionResults:
        """No transition measured (e.g. a results table built by hand)."""
        return cls({}, pd.DataFrame(columns=["bed_height", "eta", "width", "run_id", "run_path", "search_flat",
                                             "search_h", "search_h_over_b2", "search_eb"]))
