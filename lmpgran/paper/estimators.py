"""Estimators of the paper's phase diagram from a reproduction's results table.

The results table has one row per point (:func:`lmpgran.paper.reproduce.collect_results`).

* **flat region**: the summary's ``flat_region``, from the solid structure of the run's dump
  (:mod:`lmpgran.analysis.flat_region`: h >= ``MIN_FLAT_LENGTH`` = 3 d); a point whose
  structure was not measured (no dump) has neither a flat region nor its absence;
* **(e'b')***: bracketed by the transition searches (:mod:`lmpgran.paper.solid_transition`);
  the law ``h'/b'^2 = h0 (e'b' - c)^beta`` is fitted (:func:`fit_exponent`, all three free,
  with a profile-likelihood interval on beta) to the flat points above it (:func:`flat_points`);
* **eta***: the eta whose closed-form e' gives that e'b' (at b' = 30 to compare with the paper);
* **a***: per (b, eta), the widest width below the first width whose state is not 1D, and
  that width: a* lies between them.

Units: lengths [d], eta [1/tau], k [m/tau^2], L [d^2/tau]; e'b', h'/b'^2 and sigma'/b' [-].
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import optimize, stats

from lmpgran.campaign import stopping
from lmpgran.errors import ParameterError
from lmpgran.model.params import SimulationParams
from lmpgran.paper.constants import (
    PAPER_PLATEAU_CRITICAL,
    PAPER_PLATEAU_EXPONENT,
    paper_cluster_length,
    plateau_law,
)

# ----- per-point helpers --------------------------------------------------------------------

def run_params(row) -> SimulationParams:
    """The parameters of a results row's run (its params.json)."""
    return SimulationParams.from_json(Path(row["run_path"]) / "params.json")


def eb_of(row) -> float:
    """e'b' of a point with e' measured in LAMMPS (closed form when the run was not analysed) [-]."""
    eb = row.get("eb")
    if eb is not None and math.isfinite(eb):
        return float(eb)
    measured = row.get("inelasticity_measured")
    inelasticity = measured if measured is not None and math.isfinite(measured) else row["inelasticity_closed_form"]
    return float(inelasticity) * row["bed_height"]


def is_flat(row) -> bool:
    """The summary's ``flat_region`` of a results row: False when it was not measured (None or NaN)."""
    flag = row["flat_region"]
    return bool(pd.notna(flag) and flag)


def narrowest_point(results: pd.DataFrame, b: float, eta: float, width: float | None = None):
    """The results row of (b [d], eta [1/tau]) at ``width`` [d] (default: its narrowest), or None."""
    rows = results[(results["bed_height"] == b) & (results["eta"] == eta)]
    if rows.empty:
        return None
    width = width if width is not None else rows["width"].min()
    rows = rows[rows["width"] == width]
    return rows.iloc[0] if len(rows) else None


def cluster_length(results: pd.DataFrame, b: float, eta: float) -> float:
    """sigma [d] of (b, eta) at its narrowest width (NaN when not measured)."""
    row = narrowest_point(results, b, eta)
    return float(row["sigma"]) if row is not None and row["sigma"] is not None else math.nan


def flat_at(results: pd.DataFrame, b: float, eta: float) -> bool:
    """Whether (b, eta) has a flat region at its narrowest width."""
    row = narrowest_point(results, b, eta)
    return row is not None and is_flat(row)


def inelasticity_of(results: pd.DataFrame, b: float, eta: float) -> float:
    """e' of (b, eta): measured in LAMMPS if any run has it, else the closed form [-]."""
    rows = results[(results["bed_height"] == b) & (results["eta"] == eta)]
    measured = rows["inelasticity_measured"].dropna()
    return float(measured.iloc[0]) if len(measured) else float(rows["inelasticity_closed_form"].iloc[0])


def narrow_rows(results: pd.DataFrame, preset) -> pd.DataFrame:
    """Analysed points at the narrow width whose solid structure was measured, with e'b', the flat flag
    (``flat``) and the error of sigma'/b'."""
    rows = results[(results["width"] == preset.narrow_width) & results["flat_region"].notna()].copy()
    rows["eb_used"] = rows.apply(eb_of, axis=1) if len(rows) else []
    rows["flat"] = [is_flat(row) for _, row in rows.iterrows()]
    rows["sigma_over_b_error"] = rows["sigma_error"] / rows["bed_height"]
    return rows.sort_values("eb_used").reset_index(drop=True)


# ----- closed-form restitution, inverted ----------------------------------------------------

def eta_for_eb(eb: float, bed_height: float, k: float) -> float:
    """eta [1/tau] whose closed-form e' = 1 - exp(-pi eta / sqrt(2k - eta^2)) equals eb / b'."""
    if eb == math.inf:
        return math.inf
    if not (math.isfinite(eb) and 0 < eb < bed_height):
        return math.nan
    q = -math.log(1.0 - eb / bed_height)
    return q * math.sqrt(2.0 * k) / math.sqrt(math.pi ** 2 + q * q)


def k_for_inelasticity(inelasticity: float, eta: float) -> float:
    """k [m/tau^2] whose closed-form e' = 1 - exp(-pi eta / sqrt(2k - eta^2)) equals ``inelasticity`` at eta."""
    q = -math.log(1.0 - inelasticity)
    return 0.5 * ((math.pi * eta / q) ** 2 + eta * eta)


# ----- (e'b')* and the lengths' laws --------------------------------------------------------

def fit_plateau_law(eb, h_over_b2, error=None, *, guess=(1.0, PAPER_PLATEAU_CRITICAL, PAPER_PLATEAU_EXPONENT)):
    """Fit amplitude, critical e'b' and exponent of :func:`~lmpgran.paper.constants.plateau_law` together.

    Least squares over runs on the flat side only (e'b' > critical).

    Returns
    -------
    tuple
        (parameters, covariance), each ordered (amplitude, critical, exponent); the covariance is
        scaled by the reduced chi^2 when no ``error`` (standard errors of h'/b'^2) is given.
    """
    x, y = np.asarray(eb, dtype=np.float64), np.asarray(h_over_b2, dtype=np.float64)
    if len(x) < 4:
        raise ParameterError("eb", f"{len(x)} points", ">= 4 points for three parameters")
    upper = float(np.min(x))
    lower = (0.0, -np.inf, 0.0)
    start = (guess[0], min(guess[1], upper * (1 - 1e-6)), guess[2])
    return optimize.curve_fit(plateau_law, x, y, p0=start, sigma=error, absolute_sigma=error is not None,
                              bounds=(lower, (np.inf, upper, np.inf)))


#: exponents of the profile likelihood of :func:`fit_exponent` [-]
EXPONENT_GRID = np.linspace(0.02, 3.0, 150)
#: chi^2 quantile (1 degree of freedom, 95 %) bounding the profile-likelihood interval
PROFILE_THRESHOLD = float(stats.chi2.ppf(0.95, 1))


def _best_at_exponent(x: np.ndarray, y: np.ndarray, exponent: float) -> tuple[float, float, float]:
    """(rss, amplitude, critical) of h = A (x - c)^exponent at a fixed exponent, c in [0, min x)."""
    def rss_at(c: float) -> tuple[float, float]:
        f = (x - c) ** exponent
        amplitude = float(np.sum(f * y) / np.sum(f * f))
        return float(np.sum((y - amplitude * f) ** 2)), amplitude

    top = float(x.min()) * (1 - 1e-9)
    found = optimize.minimize_scalar(lambda c: rss_at(c)[0], bounds=(0.0, top), method="bounded",
                                     options={"xatol": 1e-9 * top})
    candidates = [(rss_at(c)[0], c) for c in (float(found.x), 0.0)]      # the bounded search may miss c = 0
    rss, c = min(candidates)
    return rss, rss_at(c)[1], c


@dataclass(frozen=True)
class ExponentFit:
    """h'/b'^2 = h0 (e'b' - (e'b')*)^beta fitted with all three free, and a profile-likelihood interval on beta.

    Attributes
    ----------
    n_points : int
        Points fitted.
    amplitude, critical, exponent : float
        h0 [-], (e'b')* [-] and beta [-] of the least-squares fit.
    interval : tuple of float
        95 % profile-likelihood interval of beta (Gaussian errors of unknown variance: the betas
        whose best (h0, (e'b')*) give n ln(RSS / RSS_min) <= chi^2_1(0.95) = 3.84) [-].
    bounded : bool
        The interval ends inside :data:`EXPONENT_GRID` (else it reaches the grid's end, and the
        data do not bound beta there).
    critical_at_bound : bool
        The fitted (e'b')* sits at its upper bound, the smallest e'b' fitted (within 0.1 %): the
        data put the transition at their first point, and beta describes how h rises from it.
    """

    n_points: int
    amplitude: float
    critical: float
    exponent: float
    interval: tuple[float, float]
    bounded: bool
    critical_at_bound: bool


def fit_exponent(eb, h_over_b2) -> ExponentFit:
    """Fit h'/b'^2 = h0 (e'b' - c)^beta (h0, c in [0, min e'b'), beta free) to points above the transition.

    The exponent is profiled on :data:`EXPONENT_GRID`; the best grid point is refined by
    :func:`fit_plateau_law`.  Refused with fewer than 4 points (3 parameters) or non-positive h.
    """
    x, y = np.asarray(eb, dtype=np.float64), np.asarray(h_over_b2, dtype=np.float64)
    if len(x) < 4 or len(np.unique(x)) < 4:
        raise ParameterError("eb", f"{len(np.unique(x))} distinct points", ">= 4 distinct points for three parameters")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(y > 0)):
        raise ParameterError("h_over_b2", y.tolist(), "finite h'/b'^2 > 0 at finite e'b' (points with a flat region)")
    profile = np.array([_best_at_exponent(x, y, beta) for beta in EXPONENT_GRID])
    best = int(np.argmin(profile[:, 0]))
    rss_min = max(float(profile[best, 0]), 1e-300)
    amplitude, critical, exponent = profile[best, 1], profile[best, 2], float(EXPONENT_GRID[best])
    try:
        params, _ = fit_plateau_law(x, y, guess=(amplitude, critical, exponent))
        if float(np.sum((y - plateau_law(x, *params)) ** 2)) <= rss_min:
            amplitude, critical, exponent = (float(v) for v in params)
            rss_min = max(float(np.sum((y - plateau_law(x, *params)) ** 2)), 1e-300)
    except (RuntimeError, ValueError):        # no convergence from the grid's best: keep the grid point
        pass
    def excess(beta: float) -> float:       # > 0 outside the interval
        return len(x) * math.log(max(_best_at_exponent(x, y, beta)[0], 1e-300) / rss_min) - PROFILE_THRESHOLD

    inside = np.flatnonzero(len(x) * np.log(np.maximum(profile[:, 0], 1e-300) / rss_min) <= PROFILE_THRESHOLD)
    if len(inside):                          # each end refined between its grid point and the next one out
        first, last = int(inside.min()), int(inside.max())
        low, high = float(EXPONENT_GRID[first]), float(EXPONENT_GRID[last])
        if first > 0:
            low = optimize.brentq(excess, float(EXPONENT_GRID[first - 1]), min(low, exponent))
        if last < len(EXPONENT_GRID) - 1:
            high = optimize.brentq(excess, max(high, exponent), float(EXPONENT_GRID[last + 1]))
    else:
        low, high = exponent, exponent
    bounded = low > EXPONENT_GRID[0] and high < EXPONENT_GRID[-1]
    return ExponentFit(n_points=len(x), amplitude=float(amplitude), critical=float(critical), exponent=float(exponent),
                       interval=(min(low, exponent), max(high, exponent)), bounded=bool(bounded),
                       critical_at_bound=bool(critical >= 0.999 * float(x.min())))


def flat_points(results: pd.DataFrame, points: pd.DataFrame, preset) -> pd.DataFrame:
    """Every measured point with a flat region at the narrow width: the transition searches' points
    (``points``, :func:`lmpgran.paper.solid_transition.points_table`; their own h and e'b') and the
    narrow sweep points of ``results``.  Columns bed_height, eta, eb, h_over_b2, source, run_id."""
    rows = [{"bed_height": r.bed_height, "eta": r.eta, "eb": r.search_eb, "h_over_b2": r.search_h_over_b2,
             "source": "transition", "run_id": r.run_id} for r in points.itertuples() if r.search_flat]
    narrow = narrow_rows(results, preset) if "flat_region" in results else pd.DataFrame()
    rows += [{"bed_height": r.bed_height, "eta": r.eta, "eb": r.eb_used, "h_over_b2": r.h_over_b2,
              "source": "sweep", "run_id": r.run_id} for r in narrow.itertuples() if r.flat]
    return pd.DataFrame(rows, columns=["bed_height", "eta", "eb", "h_over_b2", "source", "run_id"])


def exponent_fits(flat: pd.DataFrame, searches: dict) -> dict[float, ExponentFit | int]:
    """Per b: :func:`fit_exponent` on its rows of ``flat`` (:func:`flat_points`) above the lower end of
    its (e'b')* bracket (``searches``: b -> stored search), or the number of those rows when fewer
    than 4 distinct e'b'."""
    fits = {}
    for b, group in flat.groupby("bed_height"):
        search = searches.get(b)
        if search is not None:
            group = group[group["eb"] > search["eb_bracket"][0]]
        fits[b] = fit_exponent(group["eb"], group["h_over_b2"]) if group["eb"].nunique() >= 4 else len(group)
    return fits


@dataclass(frozen=True)
class ClusterFit:
    """sigma'/b' = c2/x^2 + c1/x + c0 (x = e'b') fitted to the narrow runs.

    Attributes
    ----------
    coefficients, errors : tuple of float or None
        (c2, c1, c0) and their standard errors [-]; None with fewer than 4 points.
    rms_paper : float
        rms deviation of our sigma'/b' from the paper's Eq. (4) [-].
    note : str
        Points and degrees of freedom, or why there is no fit.
    """

    coefficients: tuple[float, float, float] | None
    errors: tuple[float, float, float] | None
    rms_paper: float
    note: str


def cluster_fit(narrow: pd.DataFrame) -> ClusterFit:
    """Least-squares fit of Eq. (4)'s form over the rows of :func:`narrow_rows`, when >= 4 of them."""
    rows = narrow[narrow["sigma_over_b"].notna()]
    x, y = rows["eb_used"].to_numpy(), rows["sigma_over_b"].to_numpy()
    rms = float(np.sqrt(np.mean((y - paper_cluster_length(x)) ** 2))) if len(x) else math.nan
    if len(x) < 4:
        return ClusterFit(coefficients=None, errors=None, rms_paper=rms,
                          note=f"not fitted: {len(x)} points for 3 coefficients (>= 4 needed)")
    design = np.column_stack([1 / x ** 2, 1 / x, np.ones_like(x)])
    coefficients, *_ = np.linalg.lstsq(design, y, rcond=None)
    variance = float(np.sum((y - design @ coefficients) ** 2)) / (len(x) - 3)
    errors = np.sqrt(np.diag(variance * np.linalg.inv(design.T @ design)))
    return ClusterFit(coefficients=tuple(float(c) for c in coefficients), errors=tuple(float(e) for e in errors),
                      rms_paper=rms, note=f"{len(x)} points, {len(x) - 3} degree(s) of freedom")


# ----- a* -----------------------------------------------------------------------------------

def verdict(row) -> str | None:
    """The state a point counts as: the search's verdict where a search judged it (``search_state``:
    1D, 2D, bistable or undecided), else its analysis's state (None when not analysed)."""
    judged = row.get("search_state")
    return judged if isinstance(judged, str) else row["state"]


def transition_widths(results: pd.DataFrame) -> pd.DataFrame:
    """Per (b, eta): sigma, the bracket of a* (last 1D width, first 2D or bistable width; undecided
    widths of a search take no part, as in the search), states (:func:`verdict`) and highest peak of
    P(L) [d^2/tau] by width, and ``analysed``: the analysis's state of the widths where it differs from
    the search's verdict."""
    rows = []
    for (b, eta), group in results.groupby(["bed_height", "eta"]):
        group = group.sort_values("width")
        states = dict(zip(group["width"], (verdict(row) for _, row in group.iterrows())))
        decided = [(w, s) for w, s in states.items() if s != stopping.UNDECIDED]
        first = next((i for i, (_, s) in enumerate(decided) if s is not None and s != "1D"), None)
        unknown = any(s is None for _, s in decided[: (first if first is not None else len(decided))])
        widths = [w for w, _ in decided]
        low = widths[first - 1] if first not in (None, 0) else (widths[-1] if first is None and widths else 0.0)
        high = widths[first] if first is not None else math.inf
        peaks = [max(json.loads(p)) if isinstance(p, str) else math.nan for p in group.get("peaks_of_P", [None] * len(group))]
        analysed = {w: s for w, s in zip(group["width"], group["state"]) if s != states[w]}
        rows.append({"bed_height": b, "eta": eta, "sigma": cluster_length(results, b, eta), "a_star_low": low,
                     "a_star_high": high, "states": states, "analysed": analysed,
                     "peaks": dict(zip(group["width"], peaks)), "unknown": unknown, "flat": flat_at(results, b, eta),
                     "run_ids": group["run_id"].tolist()})
    return pd.DataFrame(rows)
