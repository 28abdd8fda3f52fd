"""Analysis of one run directory: P(L), the 1D/2D state, the packing profile and sigma, the solid
structure and its flat region h.

``analyze_run`` drops the initial transient (MSER-5 on CM_y, at least ``MIN_DISCARD`` of the
run, unless a discard time is given), runs the analyses on what is left, and writes into
``<run>/analysis/<settings key>/``: ``settings.json``, ``summary.json`` (the fields of
:mod:`lmpgran.analysis.summary`), ``p_of_L.parquet``, ``packing_profile.parquet``,
``solid_structure.parquet`` and one PNG per analysis.  The key is a hash of
:class:`AnalysisSettings`, so analyses with other settings sit beside each other;
``<run>/analysis/index.json`` lists every key with its settings and names the latest.  The
packing profile is the in-situ one when the run has one, else the dump's; so is the solid structure
(:mod:`lmpgran.analysis.flat_region`): the in-situ structure.dat and solid_profile.dat when the run
has them (``structure_interval`` > 0), else the dump's frames in the analysed window
(``structure_source`` in the summary says which).

Nothing here runs a simulation: e' (for e'b') is an input, which callers take from
:func:`lmpgran.engines.lammps.restitution.cached_inelasticity`.
"""

from __future__ import annotations

import errno
import hashlib
import itertools
import json
import math
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from lmpgran.analysis import plots
from lmpgran.analysis.base import check_setting, is_number
from lmpgran.analysis.dimension_state import classify_state
from lmpgran.analysis.flat_region import (
    StructureSummary,
    analyse_snapshots,
    insitu_structure,
)
from lmpgran.analysis.order_parameter import (
    DEFAULT_DEFINITION,
    DEFINITIONS,
    MIN_SAMPLES,
    SERIES_COLUMN,
    OrderParameterSeries,
    distribution_of_L,
    smoothed_density,
)
from lmpgran.analysis.packing import PackingProfile, rescaled_lengths
from lmpgran.analysis.summary import FIELDS, SCHEMA_VERSION
from lmpgran.analysis.summary import SCHEMA as SUMMARY_SCHEMA
from lmpgran.analysis.timeseries import dominant_period, mser_truncation
from lmpgran.analysis.two_state import state_means
from lmpgran.errors import InputFileError, LmpgranError, RunDirectoryError
from lmpgran.io import dumps, tables
from lmpgran.io.jsonfile import read_json, write_json
from lmpgran.lifecycle.rundir import RunDirectory, write_failure

#: smallest fraction of a run treated as transient
MIN_DISCARD = 0.1
#: the directory of a run holding its analyses, and the files in it and in each analysis
ANALYSIS_DIR, INDEX_FILE, SETTINGS_FILE, SUMMARY_FILE = "analysis", "index.json", "settings.json", "summary.json"
#: the run's files an analysis reads; a stored analysis older than any of them is made again (their
#: Parquet caches are not among them: a cache is read only while it matches its text, so one written
#: after the analysis, as on a run unpacked without its caches, changes nothing)
INPUT_FILES = ("params.json", "series.dat", "profile.dat", "structure.dat", "solid_profile.dat", "dump.lammpstrj")
#: the unit of each column of an analysis's tables, by file (written with lmpgran.io.tables): P(L)
#: and its Poisson error at the histogram's bin centres of L; the solid structure and the d x d
#: cell profile at offsets y - y_CM
TABLE_UNITS = {
    "p_of_L.parquet": {"centre": "d^2/tau", "density": "tau/d^2", "error": "tau/d^2"},
    "solid_structure.parquet": {"offset": "d", "solid_row_fraction": "-", "solid_density": "1/d^2",
                                "cell_profile": "-"},
    "packing_profile.parquet": {"offset": "d", "value": "-", "error": "-", "smoothed": "-"},
}
#: hex digits of the settings hash naming an analysis directory
KEY_LENGTH = 12
#: why the packing profile's fields are None when a run has no profile
NO_PROFILE = "the run has neither profile.dat nor dump.lammpstrj"
#: why the solid structure's fields are None when a run has no dump, or none in the window
NO_DUMP = ("the run has neither structure.dat nor dump.lammpstrj (set structure_interval or dump_interval): the "
           "solid structure needs in-situ samples or snapshots")
NO_FRAME_IN_WINDOW = "the dump has no frame in the analysed window"
NO_SAMPLE_IN_WINDOW = "structure.dat has no sample in the analysed window"
#: the summary's fields of the solid structure
STRUCTURE_FIELDS = ("structure_source", "n_structure_frames", "solid_fraction", "solid_fraction_error",
                    "solid_fraction_low", "solid_fraction_high", "solid_separation", "largest_solid_cluster", "h",
                    "flat_region", "plateau_level", "close_packed_level")
#: why a field of a made analysis is None, where it is not said at the analysis
UNDEFINED = {
    "sigma": "no steep edge with an inflection point on both sides of the profile's maximum",
    "sigma_error": "no bootstrap: n_bootstrap = 0, or fewer than two blocks of profile frames",
    "solid_fraction_error": "fewer than 16 structure samples in the analysed window (batch means need 8 blocks of 2)",
    "plateau_level": "no flat region (h = 0): the d x d profile has no plateau to average",
    "alpha_interval": "no bootstrap: n_bootstrap = 0, or fewer than two blocks of samples",
    "dwell_low_mean": "no complete dwell in the low state",
    "dwell_high_mean": "no complete dwell in the high state",
    "separation": "fewer than two blocks in a state of the two-state model",
    "dwell_low_interval": "fewer than 3 complete dwells in the low state",
    "dwell_high_interval": "fewer than 3 complete dwells in the high state",
    "occupancy_low_interval": "fewer than 3 complete dwells in a state",
    "solid_fraction_low": "no structure sample in the low state",
    "solid_fraction_high": "no structure sample in the high state",
    "eb": "no e' given (pass inelasticity, e.g. lmpgran.engines.lammps.restitution.cached_inelasticity(params))",
}


@dataclass(frozen=True)
class AnalysisSettings:
    """Everything an analysis of a run depends on besides the run; its outputs are addressed by it.

    Attributes
    ----------
    definition : str
        Form of L, one of :data:`lmpgran.analysis.order_parameter.DEFINITIONS`.
    discard : float or None
        Start of the analysed window [tau]; None: the end of the transient (:func:`discard_time`).
    n_bootstrap : int
        Bootstrap replicates of the intervals and errors (0: none).
    inelasticity : float or None
        e' for e'b' [-], e.g. :func:`lmpgran.engines.lammps.restitution.cached_inelasticity`;
        None: e'b' is not computed.
    """

    definition: str = DEFAULT_DEFINITION
    discard: float | None = None
    n_bootstrap: int = 200
    inelasticity: float | None = None

    def __post_init__(self):
        check_setting("definition", self.definition, "one of " + ", ".join(repr(d) for d in DEFINITIONS),
                      lambda v: v in DEFINITIONS)
        if self.discard is not None:
            check_setting("discard", self.discard, "None or a number >= 0 [tau]", lambda v: is_number(v) and v >= 0)
            object.__setattr__(self, "discard", float(self.discard))
        check_setting("n_bootstrap", self.n_bootstrap, "an integer >= 0 (0: no bootstrap)",
                      lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0)
        object.__setattr__(self, "n_bootstrap", int(self.n_bootstrap))
        if self.inelasticity is not None:
            check_setting("inelasticity", self.inelasticity, "None or a number in (0, 1) [-] (e' = 1 - e)",
                          lambda v: is_number(v) and 0 < v < 1)
            object.__setattr__(self, "inelasticity", float(self.inelasticity))

    def canonical(self) -> dict:
        """The settings with the summary's schema version, as stored in settings.json."""
        return {**asdict(self), "schema": SCHEMA_VERSION}

    @property
    def key(self) -> str:
        """SHA-256 (first KEY_LENGTH hex digits) of the canonical settings: the analysis directory's name."""
        text = json.dumps(self.canonical(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:KEY_LENGTH]


def analysis_directory(path: str | Path, settings: AnalysisSettings) -> Path:
    """``<run>/analysis/<settings key>``, where the analysis of the run at ``path`` with ``settings`` goes."""
    return Path(path) / ANALYSIS_DIR / settings.key


def check_discard(path: str | Path, series: pd.DataFrame, discard: float | None, name: str = "discard") -> None:
    """Refuse a series too short to analyse, or a discard time [tau] (the setting ``name``) that leaves
    fewer than MIN_SAMPLES of its samples, saying how many the run at ``path`` has and up to when."""
    times = series["time"].to_numpy()
    if len(times) < MIN_SAMPLES:
        raise LmpgranError(f"{path} holds {len(times)} samples: an analysis needs >= {MIN_SAMPLES}")
    if discard is not None:
        check_setting(name, discard, f"a number of tau in [0, {times[-MIN_SAMPLES]:g}], leaving the >= {MIN_SAMPLES} "
                      f"samples an analysis needs (the run has {len(times)}, the last at {times[-1]:g} tau)",
                      lambda v: 0.0 <= v <= times[-MIN_SAMPLES])


def discard_time(series: pd.DataFrame, requested: float | None = None) -> float:
    """Start of the analysed window [tau]: ``requested``, or where MSER-5 ends CM_y's transient."""
    if requested is not None:
        return float(requested)
    cut = mser_truncation(series["cm_y"].to_numpy())
    end = float(series["time"].iloc[-1])
    return max(float(series["time"].iloc[cut]), MIN_DISCARD * end)


def _number(value):
    """JSON-friendly: floats (NaN as None), tuples of floats as lists."""
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_number(v) for v in value]
    value = float(value)
    return None if math.isnan(value) else value


def _write_table(frame: pd.DataFrame, path: Path) -> None:
    """Write one of an analysis's tables with its columns' units (:data:`TABLE_UNITS`)."""
    tables.write_parquet(frame, path, TABLE_UNITS[path.name])


def _packing(run_dir: RunDirectory, params, window: pd.DataFrame, n_bootstrap: int):
    """(PackingProfile run over the window, its source) from profile.dat or the dump; (None, None) without either."""
    first_step = int(window["step"].iloc[0])
    if (run_dir / "profile.dat").exists():
        table = run_dir.profile()
        packing = PackingProfile.from_insitu(table[table["step"] >= first_step], window, params.width,
                                             diameter=params.diameter, n_bootstrap=n_bootstrap)
        return packing.run(), "in-situ"
    if (run_dir / "dump.lammpstrj").exists():
        dump = run_dir / "dump.lammpstrj"
        packing = PackingProfile(lambda: (f for f in dumps.iter_frames(dump) if f.step >= first_step),
                                 params.width, diameter=params.diameter, n_bootstrap=n_bootstrap)
        return packing.run(), "dump"
    return None, None


def _structure(run_dir: RunDirectory, params, window: pd.DataFrame) -> tuple[StructureSummary | None, str, list]:
    """(solid structure from the window's first step on, its source 'in-situ' or 'dump', the steps of its
    samples) or (None, why not, []).

    In situ when the run has structure.dat (shifted by the window's cm_y), else from the dump's frames.
    """
    first_step = int(window["step"].iloc[0])
    if (run_dir / "structure.dat").exists():
        samples = run_dir.structure()
        samples = samples[samples["step"] >= first_step]
        if samples.empty:
            return None, NO_SAMPLE_IN_WINDOW, []
        return (insitu_structure(samples, run_dir.solid_profile(), window, params.width, n_disks=params.n_disks,
                                 diameter=params.diameter), "in-situ", samples["step"].tolist())
    dump = run_dir / "dump.lammpstrj"
    if not dump.exists():
        return None, NO_DUMP, []
    steps = []

    def in_window():
        for frame in dumps.iter_frames(dump):
            if frame.step >= first_step:
                steps.append(frame.step)
                yield frame

    frames = in_window()
    first = next(frames, None)
    if first is None:
        return None, NO_FRAME_IN_WINDOW, []
    return analyse_snapshots(itertools.chain([first], frames), params.width, diameter=params.diameter), "dump", steps


def analyze_run(path: str | Path, definition: str = DEFAULT_DEFINITION, discard: float | None = None,
                n_bootstrap: int = AnalysisSettings.n_bootstrap, inelasticity: float | None = None) -> dict:
    """Analyse the run at ``path`` with the settings of :class:`AnalysisSettings`.

    Returns the summary (:data:`lmpgran.analysis.summary.FIELDS`), also written with the
    tables and figures to :func:`analysis_directory`, which is then the index's latest.
    """
    settings = AnalysisSettings(definition, discard, n_bootstrap, inelasticity)
    run_dir = RunDirectory(path)
    run_dir.check_not_packed("its stored analyses are read as they are; to analyse it with other settings, "
                             "run it again where it was packed or afresh")
    params = run_dir.params()
    series = run_dir.series()
    check_discard(path, series, settings.discard)
    start = discard_time(series, settings.discard)
    out = analysis_directory(run_dir.path, settings)
    run_dir.check_writable("the analysis writes analysis/ there: make it writable, or analyse a copy of the run")
    made = [d for d in (out.parent, out) if not d.exists()]
    out.mkdir(parents=True, exist_ok=True)
    try:
        summary = _analysed(run_dir, params, series, settings, start, out)
    except OSError as exc:
        if exc.errno not in (errno.EFBIG, errno.ENOSPC, errno.EDQUOT):
            raise
        shutil.rmtree(out, ignore_errors=True)      # tables and figures cut short are no analysis
        raise RunDirectoryError(f"{out}: the analysis could not be written ({exc.strerror}): "
                                f"{write_failure(out / SUMMARY_FILE, exc.errno)}, then analyse the run again; "
                                "what it had written is removed") from None
    except LmpgranError:                            # a refusal (a damaged input) leaves nothing it made
        for directory in reversed(made):
            shutil.rmtree(directory, ignore_errors=True)
        raise
    _record_in_index(run_dir.path / ANALYSIS_DIR, settings)
    return summary


def _analysed(run_dir: RunDirectory, params, series: pd.DataFrame, settings: AnalysisSettings, start: float,
              out: Path) -> dict:
    """The analysis of :func:`analyze_run` of ``series`` from ``start`` [tau], its tables, figures and
    summary.json (last) written to ``out``; returns the summary."""
    write_json(out / SETTINGS_FILE, settings.canonical())
    window = series[series["time"] >= start].reset_index(drop=True)
    samples = OrderParameterSeries(window, definition=settings.definition).run().results
    density = smoothed_density(samples.L, tau_int=samples.tau_int)          # once, for P(L) and the state
    order = distribution_of_L(samples.L, tau_int=samples.tau_int, density=density, n_bootstrap=settings.n_bootstrap)
    packing, profile_source = _packing(run_dir, params, window, settings.n_bootstrap)
    structure, structure_source, structure_steps = _structure(run_dir, params, window)
    solid = None if structure is None else (np.asarray(structure_steps) * params.time_step, structure.solid_fraction)
    state = classify_state(samples.time, samples.L, tau_int=samples.tau_int, density=density, solid=solid)
    model = state.two_state

    not_computed = {}
    summary = {
        "run_id": params.run_id, "settings": settings.canonical(),
        "analysis_dir": f"{ANALYSIS_DIR}/{settings.key}", "definition": settings.definition, "discard_time": start,
        "window": [float(window["time"].iloc[0]), float(window["time"].iloc[-1])],
        "inelasticity_measured": settings.inelasticity, "inelasticity_closed_form": params.inelasticity,
        "state": state.state, "state_reason": model.reason, "separation": _number(model.separation),
        "modes": _number(state.modes), "peaks_of_P": _number(order.peaks),
        "gamma0": _number(order.half_normal.gamma0), "gamma1": _number(order.exponential.gamma1),
        "alpha": _number(order.gennorm.alpha), "alpha_interval": _number(order.gennorm.interval),
        "mean_cm_y": float(window["cm_y"].mean()), "mean_L": float(window[SERIES_COLUMN[settings.definition]].mean()),
    }
    summary.update(dwells_low=len(model.dwell_low), dwells_high=len(model.dwell_high),
                   dwell_low_mean=_number(model.mean_dwell_low), dwell_low_interval=_number(model.mean_dwell_low_interval),
                   dwell_high_mean=_number(model.mean_dwell_high),
                   dwell_high_interval=_number(model.mean_dwell_high_interval),
                   occupancy_low=_number(model.occupancy_low), occupancy_low_interval=_number(model.occupancy_low_interval),
                   switching_rate=_number(model.switching_rate),
                   switching_rate_interval=_number(model.switching_rate_interval),
                   **dict(zip(("period", "period_autocorrelation", "period_autocorrelation_error"),
                              _number(dominant_period(samples.L, float(samples.time[1] - samples.time[0]))))))
    _write_table(pd.DataFrame({"centre": order.histogram.centres, "density": order.histogram.density,
                               "error": order.histogram.error}), out / "p_of_L.parquet")
    figures = {"p_of_L": plots.plot_order_parameter(order, out / "p_of_L.png", settings.definition),
               "L_time": plots.plot_state(window, state, SERIES_COLUMN[settings.definition], out / "L_time.png", solid,
                                          title=f"run {params.run_id}: a = {params.width:g} d, b = {params.bed_height:g} d, "
                                                f"eta = {params.eta:g} 1/τ, g = {params.gravity:.4g} d/τ²")}
    if structure is not None:
        summary.update(structure_source=structure_source, n_structure_frames=len(structure.solid_fraction),
                       solid_fraction=structure.solid_fraction_mean,
                       solid_fraction_error=_number(structure.solid_fraction_error),
                       **dict(zip(("solid_fraction_low", "solid_fraction_high"),
                                  _number(state_means(model.block_start, model.states, *solid)))),
                       solid_separation=_number(model.solid_separation),
                       largest_solid_cluster=float(structure.largest_cluster.mean()), h=structure.h,
                       flat_region=structure.flat_region, plateau_level=_number(structure.plateau_level),
                       close_packed_level=structure.close_packed_level)
        _write_table(pd.DataFrame({"offset": structure.offset, "solid_row_fraction": structure.solid_row_fraction,
                                   "solid_density": structure.solid_density, "cell_profile": structure.cell_profile}),
                     out / "solid_structure.parquet")
        figures["solid_structure"] = plots.plot_solid_structure(structure, out / "solid_structure.png")
    else:
        for name in STRUCTURE_FIELDS:
            summary[name], not_computed[name] = None, structure_source
    sigma = math.nan
    if packing is not None:
        cells = packing.results.cells
        sigma = cells.sigma
        summary.update(profile_source=profile_source, n_profile_frames=int(packing.results.n_frames),
                       sigma=_number(cells.sigma), sigma_error=_number(cells.sigma_error),
                       smoothing=_number(cells.smoothing))
        _write_table(pd.DataFrame({"offset": cells.offset, "value": cells.value, "error": cells.error,
                                   "smoothed": cells.smoothed}), out / "packing_profile.parquet")
        figures["packing_profile"] = plots.plot_packing_profile(cells, structure, out / "packing_profile.png")
    else:
        for name in ("profile_source", "n_profile_frames", "sigma", "sigma_error", "smoothing"):
            summary[name], not_computed[name] = None, NO_PROFILE
    lengths = rescaled_lengths(math.nan if structure is None else structure.h, sigma,
                               math.nan if settings.inelasticity is None else settings.inelasticity,
                               params.bed_height, diameter=params.diameter)
    summary.update(eb=_number(lengths.eb), h_over_b2=_number(lengths.h_over_b2),
                   sigma_over_b=_number(lengths.sigma_over_b))
    for name, reason in UNDEFINED.items():
        value = summary[name]
        if name not in not_computed and (value is None or (name.endswith("_interval") and None in value)):
            not_computed[name] = reason
    for name, source in (("h_over_b2", "h"), ("sigma_over_b", "sigma")):
        if summary[name] is None and name not in not_computed:
            not_computed[name] = f"{source} is not defined: {not_computed[source]}"
    summary["figures"] = {name: str(fig) for name, fig in figures.items()}
    summary["not_computed"] = not_computed
    summary = {field.name: summary[field.name] for field in FIELDS}
    write_json(out / SUMMARY_FILE, summary)
    return summary


def _record_in_index(directory: Path, settings: AnalysisSettings) -> None:
    """Add ``settings`` to ``directory/index.json`` (key -> settings) and name it the latest."""
    try:
        index = json.loads((directory / INDEX_FILE).read_text())
    except (OSError, ValueError):
        index = {}
    analyses = index.get("analyses", {}) if isinstance(index, dict) else {}
    analyses[settings.key] = settings.canonical()
    write_json(directory / INDEX_FILE, {"latest": settings.key, "analyses": analyses})


def stored_summary(path: str | Path, settings: AnalysisSettings) -> dict | None:
    """The summary of the analysis of the run at ``path`` with ``settings`` if it is stored and
    not older than the run's inputs (:data:`INPUT_FILES`), else None; one stored that cannot be read
    or holds values of the wrong kind is refused (:class:`~lmpgran.errors.InputFileError`)."""
    directory = analysis_directory(path, settings)
    if not ((directory / SETTINGS_FILE).exists() and (directory / SUMMARY_FILE).exists()):
        return None
    fix = f"delete {directory} and analyse the run again (lmpgran analyze)"
    stored_settings = read_json(directory / SETTINGS_FILE, fix)
    summary = read_json(directory / SUMMARY_FILE, fix, SUMMARY_SCHEMA)
    written = (directory / SUMMARY_FILE).stat().st_mtime
    inputs = [Path(path) / name for name in INPUT_FILES]
    if stored_settings != settings.canonical() or any(p.exists() and p.stat().st_mtime > written for p in inputs):
        return None
    return summary


def stored_analysis(path: str | Path, settings: AnalysisSettings) -> tuple[str | None, dict | None]:
    """(None, the stored summary) of the run at ``path`` (:func:`stored_summary`), else (why there is
    none to use: not analysed, outdated, or the refusal of one that cannot be read, None)."""
    try:
        summary = stored_summary(path, settings)
    except InputFileError as exc:
        return str(exc), None
    return (None, summary) if summary is not None else ("not analysed (or its analysis is older than the run)", None)


def load_or_analyze(path: str | Path, settings: AnalysisSettings = AnalysisSettings()) -> dict:
    """The stored analysis of the run at ``path`` with ``settings`` (:func:`stored_summary`), else (none
    stored, or one that cannot be read) a new one."""
    try:
        stored = stored_summary(path, settings)
    except InputFileError:
        stored = None
    return stored or analyze_run(path, **asdict(settings))


def _fmt(value, spec: str) -> str:
    """``value`` formatted, or 'n/a' where an analysis could not give it (None)."""
    return "n/a" if value is None else format(value, spec)


def _pm(value, error, spec: str) -> str:
    """``value +- error`` formatted, the error left out where it is None."""
    return _fmt(value, spec) + ("" if error is None else f" +- {format(error, spec)}")


def _per_1000(rate):
    """A rate per tau as per 1000 tau (None stays None)."""
    return None if rate is None else 1000.0 * rate


def format_summary(summary: dict) -> str:
    """A few lines for the terminal."""
    interval = summary["alpha_interval"]
    lines = [f"state: {summary['state']} ({summary['state_reason'] or 'switches between two states'}; "
             f"L = {'|sum x v_y|/N' if summary['definition'] == 'net' else 'sum|x v_y|/N'})",
             f"two-state model: {summary['dwells_low']} and {summary['dwells_high']} complete dwells, means "
             f"{_fmt(summary['dwell_low_mean'], '.4g')} and {_fmt(summary['dwell_high_mean'], '.4g')} tau; "
             f"{_fmt(summary['occupancy_low'], '.2f')} of the time low; "
             f"{_fmt(_per_1000(summary['switching_rate']), '.3g')} switches per 1000 tau; "
             f"Ashman's D {_fmt(summary['separation'], '.3g')}; L recurs after {_fmt(summary['period'], '.4g')} tau "
             f"(autocorrelation {_fmt(summary['period_autocorrelation'], '.2f')} +- "
             f"{_fmt(summary['period_autocorrelation_error'], '.2f')})",
             f"window: {summary['window'][0]:.0f}-{summary['window'][1]:.0f} tau; <CM_y> = {summary['mean_cm_y']:.2f} d",
             "peaks of P(L): " + ", ".join(f"{p:.3g}" for p in summary["peaks_of_P"]) + " d^2/tau; "
             f"generalised-normal exponent alpha = {_fmt(summary['alpha'], '.2f')} "
             f"[{_fmt(interval[0], '.2f')}, {_fmt(interval[1], '.2f')}]"]
    if summary["profile_source"] is not None:
        lines.append(f"packing profile ({summary['profile_source']}, {summary['n_profile_frames']} frames): "
                     f"sigma = {_pm(summary['sigma'], summary['sigma_error'], '.2f')} d "
                     f"(smoothing {summary['smoothing']:g} d), sigma'/b' = {_fmt(summary['sigma_over_b'], '.3f')}")
    if summary["solid_fraction"] is not None:
        source = "in-situ samples" if summary["structure_source"] == "in-situ" else "dump frames"
        lines.append(f"solid structure ({summary['n_structure_frames']} {source}): solid fraction "
                     f"{_pm(summary['solid_fraction'], summary['solid_fraction_error'], '.3f')}, largest solid "
                     f"cluster {summary['largest_solid_cluster']:.1f} disks; h = {summary['h']:.2f} d "
                     f"({'a flat region' if summary['flat_region'] else 'no flat region'}), "
                     f"h'/b'^2 = {summary['h_over_b2']:.4f}; d x d plateau {_fmt(summary['plateau_level'], '.3f')} "
                     f"(close-packed {summary['close_packed_level']:.3f})")
    else:
        lines.append(f"solid structure: not measured ({summary['not_computed']['solid_fraction']})")
    lines.append(f"e'b' = {_fmt(summary['eb'], '.3f')}")
    lines.append(f"e' measured {_fmt(summary['inelasticity_measured'], '.5f')} "
                 f"(closed form {summary['inelasticity_closed_form']:.5f})")
    return "\n".join(lines)
