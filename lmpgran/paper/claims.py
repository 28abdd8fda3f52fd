"""The paper's quantitative claims, each checked against the reproduction by a function of its own.

:data:`CLAIMS` names every claim and the paper's value; :data:`CHECKS` maps the same ids, in
the same order, to a function of a :class:`ClaimContext` (what several checks share, computed
once) returning a :class:`Finding`.  :func:`claims` runs them all on a results table
(:func:`lmpgran.paper.reproduce.collect_results`) and the transition stage's searches
(:class:`lmpgran.paper.solid_transition.TransitionResults`); only analysed sweep points count.
eta* and (e'b')* are the searches' brackets; the exponent of Eq. (3) is fitted to the flat
points of the searches and of the narrow sweep runs.  The estimators are those of
:mod:`lmpgran.paper.estimators`.

Units: lengths [d], eta [1/tau], L [d^2/tau], times [tau]; e'b' and the rescaled lengths [-].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from lmpgran.campaign.stopping import UNDECIDED
from lmpgran.paper.constants import (
    PAPER_BED_HEIGHT,
    PAPER_CLUSTER_COEFFICIENTS,
    PAPER_ETA_STAR,
    PAPER_PLATEAU_CRITICAL,
    PAPER_PLATEAU_EXPONENT,
    paper_cluster_length,
)
from lmpgran.paper.estimators import (
    cluster_fit,
    cluster_length,
    eta_for_eb,
    exponent_fits,
    flat_points,
    narrow_rows,
    transition_widths,
)
from lmpgran.paper.formatting import duration, number, plus_minus

#: the paper's quantitative claims: id -> (claim, the paper's value)
CLAIMS = {
    "eta_star": ("a flat region (solid structure) exists only for eta > eta*",
                 f"eta* ≈ {PAPER_ETA_STAR} (b' = {PAPER_BED_HEIGHT:g}, a = 9 d)"),
    "eb_star": ("the solid structure appears at a critical (e'b')*", f"(e'b')* ≈ {PAPER_PLATEAU_CRITICAL}"),
    "eb_star_size_independent": ("(e'b')* is independent of the system size", "one (e'b')* at b' = 20, 30, 40"),
    "plateau_exponent": ("h'/b'^2 = h0 |e'b' - (e'b')*|^0.3 near (e'b')*", f"exponent {PAPER_PLATEAU_EXPONENT}"),
    "cluster_coefficients": ("σ'/b' = c2/(e'b')² + c1/(e'b') + c0", str(PAPER_CLUSTER_COEFFICIENTS)),
    "narrow_1d_wide_2d": ("P(L) peaks at L = 0 for a << b (1D), at L > 0 for a >> b (2D)", "1D / 2D"),
    "a_star_sigma": ("the transition width a* (widest a without a 2D state) equals the cluster length σ", "a* ≈ σ"),
    "continuous_below": ("below eta*: a continuous 1D -> 2D transition (one peak, moving with a)", "no coexistence"),
    "coexistence_above": ("above eta*: 1D and 2D coexist (bistable P(L)) for a a little above σ",
                          "two peaks of P(L) at a ≳ σ"),
    "shape_sequence": ("P(L) ∝ exp(-γ0 L²) for a < σ, ∝ exp(-γ1 L) near σ, two peaks above (largest eta)",
                       "α = 2, then 1, then bimodal"),
    "cm_independent_of_a": ("at fixed g, CM is almost independent of a for a << b", "CM(a) ≈ const"),
}
#: verdict of a claim about eta* or (e'b')* without any transition search
NO_SEARCH = "not tested (no transition search)"


@dataclass(frozen=True)
class Finding:
    """What the check of one claim found.

    Attributes
    ----------
    ours : str
        Our value, as the report's table shows it.
    verdict : str
        "agrees", "disagrees ...", "inconclusive ..." or "not tested ...".
    values : dict
        The numbers behind ``ours`` (claims.json).
    runs : list of str
        Run ids of the points used.
    used : str
        The parameters of those points, in words.
    """

    ours: str
    verdict: str
    values: dict
    runs: list[str]
    used: str


@dataclass(frozen=True, eq=False)
class ClaimContext:
    """What several checks share, computed once from the analysed points of one preset.

    Attributes
    ----------
    results : pandas.DataFrame
        The analysed points (a state) of the results table.
    preset : lmpgran.paper.reproduce.Preset
        The preset they belong to.
    narrow : pandas.DataFrame
        :func:`~lmpgran.paper.estimators.narrow_rows` of ``results``.
    transitions : pandas.DataFrame
        :func:`~lmpgran.paper.estimators.transition_widths` of ``results``; its ``flat`` column
        says whether eta lies above the measured eta* bracket of its b (where a search exists;
        else whether the narrowest width has a flat region).
    measured : TransitionResults
        The transition stage's searches and points.
    flat : pandas.DataFrame
        :func:`~lmpgran.paper.estimators.flat_points`: the flat points of searches and sweeps.
    long : pandas.DataFrame
        Claim II's analysed long runs (:func:`lmpgran.paper.long_runs.long_table`, those with a
        state); empty without any.
    """

    results: pd.DataFrame
    preset: Any
    narrow: pd.DataFrame
    transitions: pd.DataFrame
    measured: Any
    flat: pd.DataFrame
    long: pd.DataFrame

    @classmethod
    def of(cls, results: pd.DataFrame, preset, measured, search: dict | None = None,
           long: pd.DataFrame | None = None) -> ClaimContext:
        """The context of the analysed points ``results`` (none of them without a state), the searches
        of eta*, the search of a* (its boundary.json record, for its replicates) if there is one, and
        the long runs' table if there is one."""
        transitions = transition_widths(results)
        if len(transitions):
            transitions["flat"] = [eta >= measured.searches[b]["eta_bracket"][1] if b in measured.searches else flat
                                   for b, eta, flat in zip(transitions["bed_height"], transitions["eta"],
                                                           transitions["flat"])]
            transitions["seed_flips"] = [_seed_flips(search, b, eta) for b, eta in
                                         zip(transitions["bed_height"], transitions["eta"])]
        long = pd.DataFrame() if long is None or not len(long) else long[long["state"].notna()]
        return cls(results=results, preset=preset, narrow=narrow_rows(results, preset), transitions=transitions,
                   measured=measured, flat=flat_points(results, measured.points, preset), long=long)

    def long_runs(self, side: str) -> pd.DataFrame:
        """The analysed long runs on ``side`` of eta* ("below" or "above"), by b, eta and a."""
        if self.long.empty:
            return self.long
        return self.long[self.long["side"] == side].sort_values(["bed_height", "eta", "width"])

    def searched(self) -> list[tuple[float, dict]]:
        """(b, search) of every transition search, by b."""
        return sorted(self.measured.searches.items())

    @property
    def search_ids(self) -> list[str]:
        """Run ids of every point of every search."""
        return [p["run_id"] for _, s in self.searched() for p in s["points"]]

    @property
    def at_searches(self) -> str:
        """The parameters of the searches, in words."""
        t = self.preset.transition
        return (f"a = {self.preset.narrow_width:g} d; b' = " + ", ".join(f"{b:g}" for b, _ in self.searched())
                + f"; k = {self.preset.k:g}; {self.preset.cm_rule.text()}; {t.transient_time:g} τ transient + "
                  f"{t.average_time:g} τ averaged; dump every {t.dump_interval:g} τ; flat: h ≥ {t.min_flat_length:g} d")

    @property
    def narrow_ids(self) -> list[str]:
        """Run ids of the narrow points."""
        return self.narrow["run_id"].tolist()

    @property
    def bed_heights_text(self) -> str:
        """The preset's b', e.g. "20, 30, 40"."""
        return ", ".join(f"{b:g}" for b in self.preset.bed_heights)

    @property
    def etas_text(self) -> str:
        """The preset's sweep etas, e.g. "0.5, 2" (per b when it has several)."""
        if len(self.preset.bed_heights) == 1:
            return ", ".join(f"{e:g}" for e in self.preset.etas_for(self.preset.bed_heights[0]))
        return "; ".join(f"b' = {b:g}: " + ", ".join(f"{e:g}" for e in self.preset.etas_for(b))
                         for b in self.preset.bed_heights)

    @property
    def widths_text(self) -> str:
        """The range and count of the widths run per b, e.g. "5-40 d (8) at b' = 20"."""
        parts = []
        for b in self.preset.bed_heights:
            widths = sorted(self.results.loc[self.results["bed_height"] == b, "width"].unique())
            if widths:
                parts.append(f"{min(widths):g}-{max(widths):g} d ({len(widths)}) at b' = {b:g}")
        return "; ".join(parts)

    @property
    def at_narrow(self) -> str:
        """The parameters of the narrow points, in words."""
        return (f"a = {self.preset.narrow_width:g} d; b' = {self.bed_heights_text}; eta = {self.etas_text}; "
                f"{self.preset.run_time:g} τ")

    @property
    def all_points(self) -> str:
        """The parameters of all points, in words."""
        return f"b' = {self.bed_heights_text}; eta = {self.etas_text}; a = {self.widths_text}; {self.preset.run_time:g} τ"


# ----- eta*, (e'b')* and Eq. (3): the transition searches -----------------------------------

def _bracket_text(low: float, high: float) -> str:
    return f"({number(low)}, {number(high)}]"


def _brackets(context: ClaimContext, key: str) -> list[tuple[float, float, float, dict]]:
    """(b, low, high, search) of every search with a finite bracket of ``key`` ("eta_bracket" or "eb_bracket")."""
    return [(b, *s[key], s) for b, s in context.searched() if s[key][0] > 0 and math.isfinite(s[key][1])]


def _search_notes(context: ClaimContext) -> list[str]:
    """Why a search's bracket cannot be read: none found, or flat and non-flat points interleaving."""
    notes = []
    for b, s in context.searched():
        low, high = s["eta_bracket"]
        if not (low > 0 and math.isfinite(high)):
            notes.append(f"b' = {b:g}: no bracket (eta from {s['points'][0]['eta']:.3g} to "
                         f"{s['points'][-1]['eta']:.3g} all {'flat' if low == 0 else 'without a flat region'})")
        elif not s["monotonic"]:
            notes.append(f"b' = {b:g}: flat and non-flat points interleave in eta")
    return notes


def eta_star(context: ClaimContext) -> Finding:
    """eta* per b from the searches; at b' = 30 against the paper's 0.38 (inside our bracket: agrees)."""
    if not context.measured.searches:
        return Finding("no transition search", NO_SEARCH, {}, [], "")
    k = context.preset.k
    found = _brackets(context, "eta_bracket")
    parts = [f"b' = {b:g}: eta* in {_bracket_text(low, high)} ({len(s['points'])} etas"
             + ("" if s["converged"] else ", not converged") + ")" for b, low, high, s in found]
    notes = _search_notes(context)
    values = {f"{b:g}": {"eta_bracket": [low, high], "eb_bracket": s["eb_bracket"], "points": len(s["points"]),
                         "monotonic": s["monotonic"], "converged": s["converged"]} for b, low, high, s in found}
    at_paper = [(low, high, s) for b, low, high, s in found if b == PAPER_BED_HEIGHT]
    if at_paper:
        low, high, s = at_paper[0]
        inside = low < PAPER_ETA_STAR <= high
        verdict = ("inconclusive: flat and non-flat points interleave" if not s["monotonic"] else
                   f"agrees: {PAPER_ETA_STAR} lies in {_bracket_text(low, high)}" if inside else
                   f"disagrees: {PAPER_ETA_STAR} lies outside {_bracket_text(low, high)} at b' = {PAPER_BED_HEIGHT:g}"
                   + f" (ours is {number(math.sqrt(low * high) / PAPER_ETA_STAR)} × the paper's)")
    elif found:
        s = found[0][3]
        mapped = [eta_for_eb(v, PAPER_BED_HEIGHT, k) for v in s["eb_bracket"]]
        parts.append(f"if (e'b')* were size independent, b' = {PAPER_BED_HEIGHT:g} would give eta* in "
                     f"{_bracket_text(*mapped)}")
        values["mapped_to_b30"] = mapped
        verdict = f"inconclusive: eta* not located at b' = {PAPER_BED_HEIGHT:g} (the paper's bed)"
    else:
        verdict = "inconclusive: no search bracketed eta*"
    return Finding("; ".join(parts + notes) or "no bracket", verdict, values, context.search_ids, context.at_searches)


def eb_star(context: ClaimContext) -> Finding:
    """(e'b')* per b from the searches (e' measured in LAMMPS) against the paper's 0.282."""
    if not context.measured.searches:
        return Finding("no transition search", NO_SEARCH, {}, [], "")
    found = _brackets(context, "eb_bracket")
    parts = [f"b' = {b:g}: (e'b')* in {_bracket_text(low, high)}" for b, low, high, _ in found]
    inside = [low < PAPER_PLATEAU_CRITICAL <= high for _, low, high, _ in found]
    if not found:
        verdict = "inconclusive: no search bracketed (e'b')*"
    elif not all(s["monotonic"] for *_, s in found):
        verdict = "inconclusive: flat and non-flat points interleave"
    elif all(inside):
        verdict = f"agrees: {PAPER_PLATEAU_CRITICAL} lies in every bracket"
    elif not any(inside):
        lowest = min(low for _, low, _, _ in found)
        verdict = (f"disagrees: {PAPER_PLATEAU_CRITICAL} lies outside every bracket (ours ≥ {number(lowest)}, "
                   f"{number(lowest / PAPER_PLATEAU_CRITICAL)} × the paper's)")
    else:
        verdict = f"inconclusive: {PAPER_PLATEAU_CRITICAL} lies in {inside.count(True)} of {len(found)} brackets"
    return Finding("; ".join(parts + _search_notes(context)) or "no bracket", verdict,
                   {f"{b:g}": [low, high] for b, low, high, _ in found}, context.search_ids, context.at_searches)


def eb_star_size_independent(context: ClaimContext) -> Finding:
    """The (e'b')* brackets of all b overlap (agrees) or some pair does not (disagrees); one b: inconclusive."""
    if not context.measured.searches:
        return Finding("no transition search", NO_SEARCH, {}, [], "")
    found = _brackets(context, "eb_bracket")
    parts = [f"b' = {b:g}: {_bracket_text(low, high)}" for b, low, high, _ in found]
    disjoint = [(b1, b2) for i, (b1, l1, h1, _) in enumerate(found) for b2, l2, h2, _ in found[i + 1:]
                if h1 <= l2 or h2 <= l1]
    if len(found) < 2:
        verdict = f"inconclusive: {len(found)} bed height(s) with a bracket (2 or more needed)"
    elif disjoint:
        verdict = "disagrees: the brackets of " + ", ".join(f"b' = {a:g} and {b:g}" for a, b in disjoint) + " do not overlap"
    else:
        verdict = "agrees: every pair of brackets overlaps"
    return Finding("; ".join(parts) or "no bracket", verdict,
                   {"brackets": {f"{b:g}": [low, high] for b, low, high, _ in found},
                    "disjoint": [[a, b] for a, b in disjoint]}, context.search_ids, context.at_searches)


def plateau_exponent(context: ClaimContext) -> Finding:
    """beta of h'/b'^2 = h0 (e'b' - (e'b')*)^beta per b, 95 % profile-likelihood interval against the paper's 0.3."""
    fits = exponent_fits(context.flat, context.measured.searches)
    parts, verdicts, values = [], [], {}
    for b, fit in sorted(fits.items()):
        if isinstance(fit, int):
            parts.append(f"b' = {b:g}: not measurable: {fit} flat points (>= 4 needed for 3 parameters)")
            values[f"{b:g}"] = {"n_points": fit}
            continue
        low, high = fit.interval
        parts.append(f"b' = {b:g}: β = {number(fit.exponent)} [{number(low)}, {number(high)}], (e'b')* = "
                     f"{number(fit.critical)}" + (" (at its bound, the smallest flat e'b')" if fit.critical_at_bound else "")
                     + f", h0 = {number(fit.amplitude)} ({fit.n_points} points)")
        values[f"{b:g}"] = {"exponent": fit.exponent, "interval": [low, high], "critical": fit.critical,
                            "amplitude": fit.amplitude, "n_points": fit.n_points, "bounded": fit.bounded,
                            "critical_at_bound": fit.critical_at_bound}
        inside = low <= PAPER_PLATEAU_EXPONENT <= high
        if fit.critical_at_bound or not fit.bounded:
            verdicts.append("inconclusive")
        else:
            verdicts.append("agrees" if inside else "disagrees")
    if not verdicts:
        verdict = "not tested: too few flat points at every b"
    elif all(v == "agrees" for v in verdicts):
        verdict = f"agrees: {PAPER_PLATEAU_EXPONENT} lies in every interval"
    elif "disagrees" in verdicts:
        verdict = f"disagrees: {PAPER_PLATEAU_EXPONENT} lies outside the interval at {verdicts.count('disagrees')} b"
    else:
        verdict = ("inconclusive: at some b the fitted (e'b')* sits at the smallest flat e'b' or the interval "
                   "reaches the end of the exponent grid (more points just above (e'b')* needed)")
    ours = ("; ".join(parts) + " (β: 95 % profile-likelihood interval)") if parts else "not measurable: no flat point"
    return Finding(ours, verdict, values, context.flat["run_id"].tolist(),
                   context.at_searches + "; and the narrow sweep runs with a flat region")


def cluster_coefficients(context: ClaimContext) -> Finding:
    """Our fit of Eq. (4)'s form, and our sigma'/b' against the paper's curve (agrees within 20 % on average)."""
    narrow = context.narrow
    cluster = cluster_fit(narrow)
    if cluster.coefficients is not None:
        ours = ", ".join(plus_minus(c, e) for c, e in zip(cluster.coefficients, cluster.errors)) + f" ({cluster.note})"
    else:
        ours = cluster.note
    ours += f"; rms of our σ'/b' from the paper's curve: {number(cluster.rms_paper)}"
    mean_ratio = (float(np.mean(narrow["sigma_over_b"] / paper_cluster_length(narrow["eb_used"])))
                  if len(narrow) else math.nan)
    if math.isfinite(mean_ratio):
        verdict = (("agrees" if abs(mean_ratio - 1) < 0.2 else "disagrees")
                   + f": our σ'/b' is {number(mean_ratio)} × the paper's curve on average")
    else:
        verdict = "not tested"
    return Finding(ours, verdict, {"coefficients": cluster.coefficients, "errors": cluster.errors,
                                   "rms_paper": cluster.rms_paper, "mean_ratio": mean_ratio},
                   context.narrow_ids, context.at_narrow)


# ----- the states of P(L) across widths ------------------------------------------------------

def narrow_1d_wide_2d(context: ClaimContext) -> Finding:
    """The state at the narrowest width of every (b, eta) is 1D, at the widest 2D or bistable."""
    narrowest, widest = [], []
    for _, group in context.results.groupby(["bed_height", "eta"]):
        group = group.sort_values("width")
        narrowest.append(group.iloc[0])
        widest.append(group.iloc[-1])
    good = all(r["state"] == "1D" for r in narrowest) and all(r["state"] in ("2D", "bistable") for r in widest)
    ours = ("narrowest: " + ", ".join(f"eta {r['eta']:g}: {r['state']} (α = {number(r['alpha'])})" for r in narrowest)
            + "; widest: " + ", ".join(f"eta {r['eta']:g}: {r['state']}" for r in widest))
    values = {"narrow": [{"width": r["width"], "eta": r["eta"], "state": r["state"], "alpha": r["alpha"],
                          "run_id": r["run_id"]} for r in narrowest],
              "wide": [{"width": r["width"], "eta": r["eta"], "state": r["state"], "run_id": r["run_id"]}
                       for r in widest]}
    return Finding(ours, "agrees" if good else "disagrees for some eta", values,
                   [r["run_id"] for r in narrowest + widest],
                   f"narrowest and widest a at b' = {context.bed_heights_text}; eta = {context.etas_text}; "
                   f"{context.preset.run_time:g} τ")


def a_star_sigma(context: ClaimContext) -> Finding:
    """The a* bracket of every (b, eta) within a factor 1.5 of its sigma."""
    parts, consistent, values = [], [], []
    for t in context.transitions.itertuples():
        parts.append(f"eta {t.eta:g}: a* in [{number(t.a_star_low)}, {number(t.a_star_high)}) d, σ = {number(t.sigma)} d")
        if math.isfinite(t.sigma):
            consistent.append(t.a_star_low <= 1.5 * t.sigma and t.a_star_high >= t.sigma / 1.5)
        values.append({"bed_height": t.bed_height, "eta": t.eta, "a_star": [t.a_star_low, t.a_star_high],
                       "sigma": t.sigma})
    if consistent:
        verdict = (("agrees" if all(consistent) else f"disagrees for {consistent.count(False)} of {len(consistent)} eta")
                   + " (a* bracket within a factor 1.5 of σ)")
    else:
        verdict = "not tested (no σ)"
    return Finding("; ".join(parts), verdict, values, context.results["run_id"].tolist(), context.all_points)


def _states_text(transition, peaks: bool = False) -> str:
    """"width:state" of one (b, eta) of :func:`~lmpgran.paper.estimators.transition_widths`, the analysis's
    state in brackets where it differs from the search's verdict, and with ``peaks`` "@" the peak of P(L)
    of 2D states."""
    return " ".join(f"{w:g}:{s}" + (f"@{transition.peaks[w]:.2g}" if peaks and s == "2D" else "")
                    + (f" (analysis: {transition.analysed[w]})" if w in transition.analysed else "")
                    for w, s in transition.states.items())


def _seed_flips(search: dict | None, b: float, eta: float) -> list[dict]:
    """Widths [d] of the search's line (b, eta) where a replicate against the bracket
    (:func:`lmpgran.campaign.boundary.against_bracket`, its ``replicates_against``) is decided, i.e.
    the other way from the search's own seed: each {width, state, seed, other}."""
    line = next((l for l in (search or {}).get("lines", []) if (l["bed_height"], l["eta"]) == (b, eta)), None)
    if line is None:
        return []
    first = {w["width"]: w["state"] for w in line["widths"]}
    against = set(line.get("replicates_against", []))
    return [{"width": r["width"], "state": first[r["width"]], "seed": r["seed"], "other": r["state"]}
            for r in line.get("replicates", []) if r["run_id"] in against and r["state"] != UNDECIDED]


def _flips_text(flips: list[dict]) -> str:
    """"; 19 d is 1D for the search's seed, 2D for seed 2" for each of :func:`_seed_flips`."""
    return "".join(f"; {f['width']:g} d is {f['state']} for the search's seed, {f['other']} for seed {f['seed']}"
                   for f in flips)


def _bistable_widths(transition) -> list[float]:
    """Widths [d] of one (b, eta) of :func:`~lmpgran.paper.estimators.transition_widths` whose state is bistable."""
    return [w for w, s in transition.states.items() if s == "bistable"]


def _interval_text(low, high, form=duration) -> str:
    return f" [{form(low)}, {form(high)}]" if math.isfinite(low) and math.isfinite(high) else ""


def long_run_text(run) -> str:
    """What the two-state model found in one long run (a row of the long runs' table): its state, the
    switching rate, the mean complete dwells of each state with their 95 % intervals and counts, the
    1D occupancy and the solid fraction in each state."""
    rate = run.switching_rate * 1000
    text = (f"a = {run.width:g} d ({run.run_time:g} τ): {run.state}"
            + ("" if run.state == "bistable" or not isinstance(run.state_reason, str) else f" ({run.state_reason})")
            + f"; {number(rate, 2)}"
            + _interval_text(run.switching_rate_low * 1000, run.switching_rate_high * 1000, lambda v: number(v, 2))
            + f" switches per 1000 τ; 1D dwells {duration(run.dwell_low_mean)}"
            f"{_interval_text(run.dwell_low_low, run.dwell_low_high)} τ (n = {run.dwells_low:g}), 2D "
            f"{duration(run.dwell_high_mean)}{_interval_text(run.dwell_high_low, run.dwell_high_high)} τ "
            f"(n = {run.dwells_high:g}); 1D occupancy {number(run.occupancy_low, 2)}")
    if math.isfinite(run.solid_fraction_low):
        text += f"; solid fraction {number(run.solid_fraction_low, 2)} in 1D, {number(run.solid_fraction_high, 2)} in 2D"
    if 0 < min(run.dwells_low, run.dwells_high) < run.target_dwells:
        text += f" (fewer than the {run.target_dwells:g} dwells a state asked for: run longer)"
    return text


def _long_text(runs: pd.DataFrame) -> str:
    """"; long runs at b' = 30, eta = 2.28: ..." for the long runs of one side, by (b, eta)."""
    if not len(runs):
        return ""
    parts = [f"long runs at b' = {b:g}, eta {eta:g}: " + "; ".join(long_run_text(r) for r in group.itertuples())
             for (b, eta), group in runs.groupby(["bed_height", "eta"])]
    return "".join(f"; {p}" for p in parts)


def _long_values(runs: pd.DataFrame) -> list[dict]:
    """The numbers behind :func:`long_run_text` of each long run, for claims.json."""
    keep = ["bed_height", "eta", "width", "run_id", "run_time", "state", "state_reason", "switching_rate",
            "switching_rate_low", "switching_rate_high", "dwells_low", "dwells_high", "dwell_low_mean", "dwell_low_low",
            "dwell_low_high", "dwell_high_mean", "dwell_high_low", "dwell_high_high", "occupancy_low",
            "solid_fraction_low", "solid_fraction_high"]
    return runs[[c for c in keep if c in runs]].to_dict("records") if len(runs) else []


def continuous_below(context: ClaimContext) -> Finding:
    """No bistable point, nor bistable long run, at any (b, eta) without a flat region."""
    below = context.transitions[~context.transitions["flat"]]
    long = context.long_runs("below")
    text = "; ".join(f"eta {t.eta:g}: " + _states_text(t, peaks=True) + _flips_text(t.seed_flips)
                     for t in below.itertuples())
    n_bistable = sum(len(_bistable_widths(t)) for t in below.itertuples())
    n_long = int((long["state"] == "bistable").sum()) if len(long) else 0
    verdict = ("agrees" if n_bistable + n_long == 0 else "disagrees: bistable points below eta*") if len(below) else "not tested"
    return Finding((text or "no eta without a flat region")
                   + f" (width a [d]:state, @ the peak of P(L) [d²/τ] of 2D states; {n_bistable} bistable)"
                   + _long_text(long) + (f" ({n_long} bistable)" if len(long) else ""),
                   verdict, {"n_bistable": n_bistable, "n_bistable_long": n_long, "etas": below["eta"].tolist(),
                             "long_runs": _long_values(long)},
                   [r for ids in below["run_ids"] for r in ids] + (long["run_id"].tolist() if len(long) else []),
                   context.all_points)


def coexistence_above(context: ClaimContext) -> Finding:
    """A bistable point at a >= 0.75 sigma for every (b, eta) with a flat region.  Where a search ran
    replicates, a width there that is 1D for one seed and 2D (or bistable) for another may be the
    two states coexisting without a run switching between them: "inconclusive", not "disagrees".
    Where long runs were made above eta*, they decide: "agrees" when at every (b, eta) of them one
    switches between the states (the two-state model calls it bistable), else "disagrees", naming
    the (b, eta) without one."""
    above = context.transitions[context.transitions["flat"]]
    long = context.long_runs("above")
    if len(long):
        switching = long[long["state"] == "bistable"]
        lines = {key: (group["state"] == "bistable").any() for key, group in long.groupby(["bed_height", "eta"])}

        def named(keys) -> str:
            return ", ".join(f"b' = {b:g}, eta = {eta:g}" for b, eta in keys)

        missing = [key for key, found in lines.items() if not found]
        verdict = (f"agrees: {len(switching)} of {len(long)} long runs above eta* switch between the 1D and 2D "
                   "states, at every (b, eta)" if not missing else
                   f"disagrees: no long run switches between the 1D and 2D states at {named(missing)}"
                   + (f" (one does at {named(k for k, found in lines.items() if found)})" if len(missing) < len(lines)
                      else ""))
        text = "; ".join(f"eta {t.eta:g} (σ = {number(t.sigma)} d): " + _states_text(t) for t in above.itertuples())
        return Finding((text or "no eta with a flat region") + _long_text(long), verdict,
                       {"long_runs": _long_values(long), "bistable_long_widths": switching["width"].tolist()},
                       [r for ids in above["run_ids"] for r in ids] + long["run_id"].tolist(), context.all_points)

    def near(t, w) -> bool:
        return math.isfinite(t.sigma) and w >= t.sigma * 0.75

    found = {t.eta: [w for w in _bistable_widths(t) if near(t, w)] for t in above.itertuples()}
    flips = {t.eta: [f for f in t.seed_flips if near(t, f["width"])] for t in above.itertuples()}
    text = "; ".join(f"eta {t.eta:g} (σ = {number(t.sigma)} d): " + _states_text(t) + _flips_text(t.seed_flips)
                     for t in above.itertuples())
    missing = [e for e, w in found.items() if not w]
    if not found:
        verdict = "not tested (no flat region)"
    elif not missing:
        verdict = "agrees"
    elif all(flips.get(e) for e in missing):
        verdict = ("inconclusive: no bistable run at a ≳ σ for eta " + ", ".join(f"{e:g}" for e in missing)
                   + ", but there a width is 1D for one seed and 2D for another (the state depends on the "
                   "seed; no run switches between states)")
    else:
        verdict = "disagrees: no bistable point at a ≳ σ for eta " + ", ".join(f"{e:g}" for e in missing)
    return Finding(text or "no eta with a flat region", verdict,
                   {"bistable_widths": {str(e): w for e, w in found.items()},
                    "seed_flips": {str(e): f for e, f in flips.items()}},
                   [r for ids in above["run_ids"] for r in ids], context.all_points)


def shape_sequence(context: ClaimContext) -> Finding:
    """At the largest eta and Fig. 5's b: alpha > 1.5 at a ~ sigma/2, smaller at a ~ sigma, bistable at a ~ 1.5 sigma."""
    preset, results = context.preset, context.results
    b, eta = preset.figure5_bed_height, max(preset.etas)
    sigma = cluster_length(results, b, eta)
    group = results[(results["bed_height"] == b) & (results["eta"] == eta)].sort_values("width")
    picks = {}
    if math.isfinite(sigma):
        for f in (0.5, 1.0, 1.5):
            picks[f] = group.iloc[int(np.argmin(np.abs(group["width"].to_numpy() - f * sigma)))]
    if len({r["width"] for r in picks.values()}) == 3:
        text = "; ".join(f"a = {r['width']:g} d (a/σ = {r['width'] / sigma:.2f}): α = {number(r['alpha'])} "
                         f"[{number(r.get('alpha_low'))}, {number(r.get('alpha_high'))}], {r['state']}"
                         for r in picks.values())
        a_lo, a_mid, a_hi = (picks[f] for f in (0.5, 1.0, 1.5))
        ok = (a_lo["alpha"] > 1.5) and (a_mid["alpha"] < a_lo["alpha"]) and a_hi["state"] == "bistable"
        verdict = "agrees" if ok else "disagrees (see values)"
        values = {str(f): {"width": r["width"], "alpha": r["alpha"], "state": r["state"], "run_id": r["run_id"]}
                  for f, r in picks.items()}
        runs = [r["run_id"] for r in picks.values()]
    else:
        text, verdict, values, runs = "no three distinct widths near σ/2, σ and 1.5 σ", "not tested", {}, []
    return Finding(f"eta = {eta:g}: " + text + " (α: generalised-normal exponent, 95 % bootstrap interval)",
                   verdict, values, runs,
                   f"b' = {b:g}; eta = {eta:g}; a = {context.widths_text}; {preset.run_time:g} τ")


def cm_independent_of_a(context: ClaimContext) -> Finding:
    """CM_y of the widths a < b of every (b, eta) within 15 % of each other."""
    parts, spreads, runs = [], [], []
    for (b, eta), group in context.results.groupby(["bed_height", "eta"]):
        group = group[(group["width"] < b) & group["mean_cm_y"].notna()].sort_values("width")
        if len(group) >= 2:
            spreads.append(float(group["mean_cm_y"].max() / group["mean_cm_y"].min() - 1))
            runs += group["run_id"].tolist()
            parts.append(f"eta {eta:g}: CM = " + ", ".join(f"{c:.1f}" for c in group["mean_cm_y"]) + " d at a = "
                         + ", ".join(f"{w:g}" for w in group["width"]))
    if not spreads:
        verdict = "not tested"
    elif max(spreads) < 0.15:
        verdict = f"agrees (largest spread {max(spreads):.0%})"
    else:
        verdict = f"disagrees (spread up to {max(spreads):.0%})"
    return Finding("; ".join(parts) + " (a < b)" if parts else "fewer than 2 widths with a < b", verdict,
                   {"spreads": spreads}, runs,
                   f"a < b at b' = {context.bed_heights_text}; eta = {context.etas_text}; g fixed per eta")


#: claim id -> its check, in the order of CLAIMS
CHECKS: dict[str, Callable[[ClaimContext], Finding]] = {
    "eta_star": eta_star, "eb_star": eb_star, "eb_star_size_independent": eb_star_size_independent,
    "plateau_exponent": plateau_exponent,
    "cluster_coefficients": cluster_coefficients, "narrow_1d_wide_2d": narrow_1d_wide_2d,
    "a_star_sigma": a_star_sigma, "continuous_below": continuous_below, "coexistence_above": coexistence_above,
    "shape_sequence": shape_sequence, "cm_independent_of_a": cm_independent_of_a,
}


def _of_searches(run: dict, preset) -> bool:
    return run["kind"] == "transition"


def _of_widths(run: dict, preset) -> bool:
    return run["kind"] == "width"


#: claim id -> whether a run left out of the report (a record of
#: :func:`lmpgran.paper.reproduce.lost_runs`) is one of those its check reads
SCOPES: dict[str, Callable[[dict, Any], bool]] = {
    "eta_star": _of_searches, "eb_star": _of_searches, "eb_star_size_independent": _of_searches,
    "plateau_exponent": lambda run, preset: _of_searches(run, preset) or run["width"] == preset.narrow_width,
    "cluster_coefficients": lambda run, preset: _of_widths(run, preset) and run["width"] == preset.narrow_width,
    "narrow_1d_wide_2d": _of_widths, "a_star_sigma": _of_widths,
    "continuous_below": lambda run, preset: _of_widths(run, preset) or run["kind"] == "long",
    "coexistence_above": lambda run, preset: _of_widths(run, preset) or run["kind"] == "long",
    "shape_sequence": lambda run, preset: (_of_widths(run, preset) and run["bed_height"] == preset.figure5_bed_height
                                           and run["eta"] == max(preset.etas)),
    "cm_independent_of_a": lambda run, preset: _of_widths(run, preset) and run["width"] < run["bed_height"],
}
#: the finding of every claim when no point was analysed
NOTHING_ANALYSED = Finding("no analysed run", "not tested", {}, [], "")


def claim_entry(claim_id: str, finding: Finding) -> dict:
    """The claims.json entry of one claim: id, claim, paper, ours, verdict, used, values, runs."""
    claim, paper = CLAIMS[claim_id]
    return {"id": claim_id, "claim": claim, "paper": paper, "ours": finding.ours, "verdict": finding.verdict,
            "used": finding.used, "values": finding.values, "runs": list(finding.runs)}


def claims(results: pd.DataFrame, preset, measured, search: dict | None = None,
           lost: Sequence[dict] = (), long: pd.DataFrame | None = None) -> list[dict]:
    """One entry per claim of :data:`CLAIMS`: the paper's value, ours, a verdict, the runs used and
    ``lost_runs``, the ids of the runs of ``lost`` (runs without an analysis) in its scope (:data:`SCOPES`).

    ``measured`` is the transition stage's :class:`~lmpgran.paper.solid_transition.TransitionResults`;
    ``search`` the boundary.json record of a search of a* (its replicates), if one was run; ``long``
    the long runs' table (:func:`lmpgran.paper.long_runs.long_table`), if any were made.
    Only analysed points (with a state) count; without any, every claim is "not tested".
    """
    analysed = results[results["state"].notna()]
    if analysed.empty:
        found = {claim_id: NOTHING_ANALYSED for claim_id in CLAIMS}
    else:
        context = ClaimContext.of(analysed, preset, measured, search, long)
        found = {claim_id: check(context) for claim_id, check in CHECKS.items()}
    return [{**claim_entry(claim_id, finding),
             "lost_runs": [run["run_id"] for run in lost if SCOPES[claim_id](run, preset)]}
            for claim_id, finding in found.items()]
