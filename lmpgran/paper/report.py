"""The reproduction's report: Markdown with the figures embedded and a table of the paper's claims.

Every number in the claims table is computed from the results table (itself read from each
run's ``analysis/<settings key>/summary.json``) by :mod:`lmpgran.paper.claims` and written, with the run ids
it came from, to ``claims.json`` beside ``report.md``; the estimators behind them are those of
:mod:`lmpgran.paper.estimators`.

Units: lengths [d], eta [1/tau], g [d/tau^2], L [d^2/tau], times [tau] or [s] (wall).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from lmpgran.analysis.two_state import MIN_DWELLS
from lmpgran.campaign import store
from lmpgran.campaign.calibrate import KEY_FIELDS
from lmpgran.errors import LmpgranError
from lmpgran.io.jsonfile import write_json
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model import contact
from lmpgran.paper.claims import claims
from lmpgran.paper.constants import (
    PAPER_BED_HEIGHT,
    PAPER_ETA_STAR,
    PAPER_FIG6_INELASTICITY,
    PAPER_FIG6_INELASTICITY_READ,
    PAPER_PLATEAU_CRITICAL,
)
from lmpgran.paper.estimators import (
    eb_of,
    k_for_inelasticity,
    narrowest_point,
)
from lmpgran.paper.formatting import duration, number, plus_minus

#: what to do about a timing.json that cannot be read back
_FIX = "delete it and run the preset again (its runs are kept and reused)"

# ----- Markdown ----------------------------------------------------------------------------

def _md(text) -> str:
    """Text safe inside Markdown: asterisks (eta*, a*) and pipes escaped."""
    return str(text).replace("*", "\\*").replace("|", "\\|")


def _table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(_md(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_md(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# ----- the report ---------------------------------------------------------------------------

CANNOT_SHOW = {
    "quick": ("**What this preset cannot show.** One bed height (b' = 15, half the paper's b' = 30), so "
              "the claim that (e'b')* and the rescaled curves do not depend on b is not tested: every point of "
              "Fig. 4 comes from one b'. eta* is bracketed at b' = 15 only, so the paper's eta* ≈ 0.38 (at b' = 30) "
              "is compared only through e'b'. The exponent of Eq. (3) rests on the few flat points of one search "
              "and two narrow sweep runs, so its interval is wide; the σ'/b' fit has one degree of freedom. "
              "Eight widths locate a* only to a bracket between neighbouring widths, and "
              "5000 τ runs hold few switches between coexisting states, so a bistable point may be classified "
              "1D or 2D when one state happens to dominate; the long runs beside a* (1.5e4 τ) hold the 20 dwells "
              "a state that claim II asks for only where dwells last a few hundred τ or less. Its g is calibrated to the paper's CM ≈ 60 d, which "
              "in so small a bed (b' = 15) is 4 b: a far more fluid bed than the paper's b' = 20-40."),
    "smoke": ("**What this preset cannot show.** Anything about the physics: it checks that every stage of "
              "the pipeline runs and writes its outputs. Its bed (b' = 10, held at CM = 0.75 b), runs (120 τ; "
              "400 τ in its eta* search) and calibrations "
              "(2 probes, 50 % tolerance) are far too small for any of the paper's numbers."),
}


def _workers_text(invocation: dict) -> str:
    """How an invocation ran its runs, from its timing record: "2 workers", "4 job steps", "Slurm job arrays"."""
    executor = invocation.get("executor", invocation["mode"])
    if executor == "slurm" or invocation["workers"] is None:
        return "Slurm job arrays"
    return f"{invocation['workers']} {'job steps' if executor == 'job steps' else 'workers'}"


def _timing_section(directory: Path, results: pd.DataFrame) -> str:
    path = directory / store.TIMING_FILE
    timing = store.read_timing(path, _FIX) if path.exists() else {}
    runs = [i for i in timing.get("invocations", []) if i["mode"] in ("run", "collect") and i["stages"]]
    lines = []
    if runs:
        total = sum(i.get("total_s", 0) for i in runs)
        stages = {}
        for invocation in runs:
            for name, seconds in invocation["stages"].items():
                stages[name] = stages.get(name, 0.0) + seconds
        stopped = [i for i in runs if "unfinished_stage" in i]
        lines.append(f"Wall time of the {len(runs)} invocation(s) that ran or analysed (the first started "
                     f"{runs[0]['started']}, the last {runs[-1]['started']}, {_workers_text(runs[-1])}): "
                     f"**{total / 3600:.2f} h** (" + ", ".join(f"{k} {v / 60:.1f} min" for k, v in stages.items())
                     + ")" + (f"; {len(stopped)} of them stopped in a stage ("
                              + ", ".join(i["unfinished_stage"] for i in stopped)
                              + "), counted to their last record" if stopped else "") + ".")
    wall = results["wall_time_s"].sum()
    atom_steps = float((results["n_atoms"] * results["steps"]).sum())
    if wall > 0:
        lines.append(f"The points' runs: {atom_steps:.3g} atom-steps in {wall:.0f} core-s of LAMMPS, "
                     f"{atom_steps / wall:.3g} atom-steps/s per core on average (run manifests).")
    return " ".join(lines) or "No timing recorded."


def _search_record(directory: Path) -> dict | None:
    """The boundary.json record of the preset's search of a*, None without one."""
    path = directory / "search" / "boundary.json"
    return json.loads(path.read_text()) if path.exists() else None


def crossing_text(found: dict) -> str:
    """One a*_p of boundary.json's ``a_star_p`` [d]: its estimate and 95 % interval; where the verdicts
    are separated, no estimate, the interval beside the bracket; a line not yet run, no verdicts."""
    if found.get("trials") == 0:
        return f"p = {found['level']:g}: no verdicts yet"
    low, high = (f"{v:.3g}" if v is not None else ("-∞" if i == 0 else "∞") for i, v in enumerate(found["interval"]))
    if found["separated"]:
        return f"p = {found['level']:g}: no estimate (verdicts separated) [{low}, {high}]"
    if found["estimate"] is None:
        return f"p = {found['level']:g}: no crossing (not 1D no likelier in wider pipes)"
    return f"p = {found['level']:g}: {found['estimate']:.3g} [{low}, {high}]"


def _search_section(directory: Path, record: dict | None) -> str:
    """The search of a* of a preset with search settings (its boundary.json ``record``): per (b, eta)
    its bracket and its widths' states."""
    if record is None:
        return ""
    rows = []
    for line in record["lines"]:
        low, high = line["a_star"]
        any_low, any_high = line.get("a_star_any_seed", line["a_star"])
        narrow = line["narrow"]
        rows.append([f"{line['bed_height']:g}", f"{line['eta']:g}", number(line["eb"]),
                     f"[{low:g}, {high:g})", f"[{low / line['bed_height']:.3g}, {high / line['bed_height']:.3g})",
                     f"[{any_low:g}, {any_high:g})",
                     "; ".join(crossing_text(c) for c in line.get("a_star_p", [])) or "-", line["note"],
                     " ".join(f"{w['width']:g}: {w['state']} ({w['run_time']:.0f} τ)" for w in line["widths"]),
                     "running" if narrow is None else f"{narrow['state']} ({narrow['run_time']:.0f} τ)",
                     " ".join(f"{r['width']:g} seed {r['seed']}: {r['state']} ({r['run_time']:.0f} τ)"
                              for r in line.get("replicates", [])) or "-"])
    timing = store.read_timing(directory / "search" / store.TIMING_FILE, _FIX)
    spent = ", ".join(f"{k} {v:.3g}" for k, v in timing["atom_steps"].items())
    return ("Each (b, eta) was searched for a*, the widest pipe whose state is 1D (bracket: widest 1D width, "
            "narrowest 2D or bistable one), from a first width of 0.9 b' to 1 d or 5 %; each width's run "
            "stopped once the stopping rule decided its state (at most the run time). The narrow pipe ran to "
            "the run time for h and σ. Replicates: runs with the next seeds, two a round, first at the bracket's "
            "ends, later (once seeds disagree) beside a*_0.5, by the "
            "same rule; they do not move the bracket, the search column says whether they agree with it, and "
            "\"any seed\" is the bracket over every seed run by the paper's definition (a width where some seed "
            "is 2D or bistable is not 1D). a*_p is where the probability that a width is not 1D crosses p, "
            "from a binomial GLM (logit in a) over every decided verdict of every seed, with its 95 % "
            "profile-likelihood interval; where the verdicts are separated (every 1D width below every other) "
            "there is no estimate (any a* in the bracket fits them perfectly) and the interval is the profile "
            "likelihood's against that perfect fit, wider than the bracket where few seeds ran near it. "
            "Fig. 7 plots the bracket and these intervals. "
            "Details: `search/boundary.json`, `search/points.csv`.\n\n"
            + _table(["b [d]", "eta [1/τ]", "e'b'", "a* [d]", "a*/b'", "a* [d], any seed", "a*_p [d] (95 %)", "search",
                      "widths: state (run time)", "narrow pipe", "replicates"], rows)
            + f"\n\nThe search's cost: {timing['total_s'] / 3600:.2f} h of wall time over "
              f"{len(timing['invocations'])} invocation(s); atom-steps {spent}.")


def _long_runs_section(preset, long: pd.DataFrame | None) -> str:
    """Claim II's long runs: one row per run with the two-state model's dwell statistics, and how the
    dwells above eta* compare with the runs of the widths' stage."""
    if preset.long_runs is None:
        return ""
    if long is None or not len(long):
        return ("None were made: no (b, eta) beside eta* had both ends of a*'s bracket measured (or the widths "
                "were exported as job arrays).")
    rows, cycles = [], []
    for r in long.sort_values(["bed_height", "side", "width"]).itertuples():
        if r.state is None or (isinstance(r.state, float) and math.isnan(r.state)):
            reached = f"{r.run_time:g}" if math.isfinite(r.run_time) else "-"      # NaN: not started
            rows.append([f"{r.bed_height:g}", f"{r.eta:g}", r.side, f"{r.width:g}", reached,
                         f"no analysis ({r.analysis_error})", *["-"] * 6, f"`{r.run_id}`"])
            continue
        rows.append([f"{r.bed_height:g}", f"{r.eta:g}", r.side, f"{r.width:g}", f"{r.run_time:g}",
                     r.state if r.state == "bistable" or not isinstance(r.state_reason, str)
                     else f"{r.state} ({r.state_reason})",
                     f"{number(r.switching_rate * 1000, 2)} [{number(r.switching_rate_low * 1000, 2)}, "
                     f"{number(r.switching_rate_high * 1000, 2)}]",
                     f"{duration(r.dwell_low_mean)} [{duration(r.dwell_low_low)}, {duration(r.dwell_low_high)}] "
                     f"({r.dwells_low:g})",
                     f"{duration(r.dwell_high_mean)} [{duration(r.dwell_high_low)}, {duration(r.dwell_high_high)}] "
                     f"({r.dwells_high:g})",
                     number(r.occupancy_low, 2),
                     f"{number(r.solid_fraction_low, 2)} / {number(r.solid_fraction_high, 2)}",
                     "-" if not math.isfinite(r.period) else
                     f"{duration(r.period)} ({number(r.period_autocorrelation, 2)} ± {number(r.period_autocorrelation_error, 1)})",
                     f"`{r.run_id}`"])
        if r.side == "above" and math.isfinite(r.dwell_low_mean) and math.isfinite(r.dwell_high_mean):
            cycles.append(f"a = {r.width:g} d at b' = {r.bed_height:g}: "
                          f"{preset.run_time / (r.dwell_low_mean + r.dwell_high_mean):.2g}")
    settings = preset.long_runs
    seen = ("Cycles of one 1D and one 2D dwell that a width run of the widths' stage (at most "
            f"{preset.run_time:g} τ) holds, above eta*: " + "; ".join(cycles) + ". Where that is about one or "
            "less, a run there that was decided 1D or 2D saw one dwell, not a state."
            if cycles else "No long run above eta* has complete dwells in both states to compare with the "
                           "widths' runs.")
    return (f"At b' = {', '.join(f'{b:g}' for b in settings.bed_heights)}, for the sweep eta just below and just "
            "above eta*, both ends of a*'s bracket run again from the start for "
            f"{settings.run_time:g} τ, going on by as much again (to at most {settings.longest:g} τ) while they "
            f"switch with fewer than {settings.target_dwells} complete dwells in a state (otherwise the width run "
            "they repeat, `repeats` in `long_runs.csv`), and "
            "segmented by the two-state hidden Markov model: bistable means it switches between two separated "
            f"levels with at least {MIN_DWELLS} complete dwells in each (the one definition every analysis "
            "uses). Intervals are 95 % (Poisson for "
            "the rate, bootstrap over the dwells for their means); dwell columns give the count in brackets. "
            "The period is L's strongest recurrence with its autocorrelation there and Bartlett's error. "
            "The figures below show each run.\n\n"
            + _table(["b [d]", "eta [1/τ]", "side of eta*", "a [d]", "run [τ]", "state",
                      "switches per 1000 τ", "1D dwell [τ] (n)", "2D dwell [τ] (n)", "1D occupancy",
                      "solid fraction 1D / 2D", "period [τ] (autocorrelation)", "run"], rows)
            + "\n\n" + seen)


def _parameters_section(preset, results: pd.DataFrame) -> str:
    b_text = ", ".join(f"{b:g}" for b in preset.bed_heights)
    rows = [["b (bed height)", f"{b_text} d"],
            ["eta", "; ".join(f"b = {b:g}: " + ", ".join(f"{e:g}" for e in preset.etas_for(b)) for b in preset.bed_heights)
             + " 1/τ (" + ", ".join(f"{m:g}" for m in preset.eta_multiples)
             + " × the measured eta*, the geometric middle of its bracket, to 3 significant digits)"],
            ["widths a", "; ".join(f"b = {b:g}: " + (", ".join(f"{a:g}" for a in widths) + " d" if widths else "none yet")
                                   for b in preset.bed_heights
                                   for widths in [sorted(set(results.loc[results["bed_height"] == b, "width"]))])
             + (" (those of the search of a*)" if results["search_state"].notna().any() else "")],
            ["k, V, d", f"{preset.k:g} m/τ², 2 d/τ, 1 d; dt = t_c/50"],
            ["run time", f"{preset.run_time:g} τ" + (" at most, averaged over each run's verdict window (from where its bed "
                                                     "settled; else the transient dropped by MSER-5, at least 10 %)"
                                                     if results["search_state"].notna().any() else
                                                     " (transient dropped by MSER-5, at least 10 %)")],
            ["sampling", f"series every {preset.sample_interval:g} τ, profile every {preset.profile_interval:g} τ, "
                         f"dump every {preset.dump_interval:g} τ"],
            ["g", f"calibrated per (b, eta) at a = {preset.narrow_width:g} d to {preset.cm_rule.text()} "
                  f"(probes: {preset.calibration_transient:g} τ transient + {preset.calibration_average:g} τ average, "
                  f"tolerance {preset.calibration_tolerance:.0%} or 2 standard errors)"],
            ["points", f"{len(results)} ({(results['status'] == 'complete').sum()} complete, "
                       f"{(results['status'] == 'stopped').sum()} stopped by the search once decided)"],
            ["L", "L_net = |Σ x v_y|/N (docs/analysis.md, 'Which L')"]]
    return _table(["parameter", "value"], rows)


def _restitution_section(results: pd.DataFrame, preset) -> str:
    rows = []
    for eta in preset.etas:
        group = results[results["eta"] == eta]
        if group.empty:
            continue
        closed = float(group["inelasticity_closed_form"].iloc[0])
        measured = group["inelasticity_measured"].dropna()
        printed = math.exp(math.pi * eta / math.sqrt(preset.k - eta * eta))
        m = float(measured.iloc[0]) if len(measured) else math.nan
        rows.append([f"{eta:g}", f"{printed:.5f}", f"{1 - printed:.5f}", f"{closed:.5f}", number(m, 5),
                     number((m / closed - 1) * 100, 2) + " %" if math.isfinite(m) else "n/a",
                     "; ".join(f"{closed * b:.3f}" for b in preset.bed_heights)])
    k_needed = k_for_inelasticity(PAPER_PLATEAU_CRITICAL / PAPER_BED_HEIGHT, PAPER_ETA_STAR)
    k_fig6 = k_for_inelasticity(PAPER_FIG6_INELASTICITY, 1.0)
    k_fig6_read = k_for_inelasticity(PAPER_FIG6_INELASTICITY_READ, 1.0)
    return (
        "The paper prints e = exp(π η / (k − η²)^½). For two unit masses under its force law the overlap obeys "
        "δ'' + 2η δ' + 2k δ = 0, so e = exp(−π η / (2k − η²)^½) (docs/model.md §2): the printed form has lost its sign "
        "(e > 1) and has k where the model gives 2k. lmpgran uses the derived form, and reports against e' measured "
        "from a head-on collision in LAMMPS at the production dt:\n\n"
        + _table(["eta", "e printed", "e' printed", "e' derived (closed form)", "e' measured (LAMMPS)",
                  "measured / closed − 1", "e'b' (closed form)"], rows)
        + "\n\n**Choice of k** " + _md(
        f"(docs/model.md §3; the paper states neither k nor dt). The paper's (e'b')* ≈ 0.282 at "
        f"eta* ≈ 0.38 with b' = 30 needs e' = 0.0094, i.e. 2k − η² = (π η / −ln(1 − e'))², k ≈ {k_needed:.0f}: "
        f"hence k = {preset.k:g}. The Fig. 6 caption's e' ≈ {PAPER_FIG6_INELASTICITY:g} at η = 1.0, read literally, "
        f"would need k ≈ {k_fig6:.0f}, which contradicts η* ≈ 0.38. lmpgran reads it as "
        f"{PAPER_FIG6_INELASTICITY_READ:g}, a dropped zero (docs/model.md §9): that needs k ≈ {k_fig6_read:.0f}, and "
        f"at k = {preset.k:g}, e'(1.0) = {1 - contact.restitution(preset.k, 1.0):.4f}, so the paper's three numbers "
        "agree with one another. k = 8000 is an inference from the paper's numbers, not a stated value."))


def _which_L_section(results: pd.DataFrame, preset) -> str:
    b = preset.figure3_bed_height
    row = narrowest_point(results, b, max(preset.etas_for(b)), preset.narrow_width)
    text = ("The paper defines L = Σ|x_i v_yi|/N, a sum of positive terms: it cannot peak at L = 0, yet the paper's "
            "1D state is a peak at 0 (Fig. 2a). The analyses here use L_net = |Σ x_i v_yi|/N, the strength of one "
            "convection roll, which vanishes without convection (docs/analysis.md, 'Which L'). States, P(L) and α in this "
            "report are of L_net.")
    if row is not None and row["status"] == "complete" and math.isfinite(row["discard_time"]):
        series = RunDirectory(row["run_path"]).series()
        window = series[series["time"] >= row["discard_time"]]
        text += (f" In the narrow pipe at eta = {row['eta']:g} (a = {row['width']:g} d, run {row['run_id']}), the "
                 f"printed L has mean {window['L'].mean():.3g} ± {window['L'].std():.2g} (std) d²/τ, far from 0, while "
                 f"L_net has mean {window['L_net'].mean():.3g} ± {window['L_net'].std():.2g} d²/τ and P(L_net) "
                 f"peaks at {json.loads(row['peaks_of_P'])[0]:.3g}.")
    return text


def _calibration_section(directory: Path, preset) -> str:
    path = directory / "calibrations.csv"
    if not path.exists():
        return "No calibration table."
    frame = pd.read_csv(path)
    rows = []
    for r in frame.itertuples():
        if r.eta in preset.etas and r.bed_height in preset.bed_heights and r.width == preset.narrow_width:
            hold_time = getattr(r, "hold_time", float("nan"))
            rows.append([f"{r.bed_height:g}", f"{r.eta:g}", f"{r.gravity:.5g}", f"{r.cm:.2f} ± {r.cm_error:.2f}",
                         f"{r.target_cm:g}", "probe window" if pd.isna(hold_time) else f"{hold_time:g}",
                         "yes" if r.converged else "**no** (best probe used)", r.n_probes,
                         f"{r.atom_steps:.3g}", f"{r.wall_time_s:.0f}"])
    return (f"g per (b, eta), found by `lmpgran.campaign.calibrate` at a = {preset.narrow_width:g} d (keys: "
            f"{', '.join(KEY_FIELDS)}); the CM reached is the steady mean of the accepted probe with its batch-means "
            "standard error, averaged from the transient to the time g was held to (the run time of the narrow "
            "pipe, so that its averaged CM is the calibrated one), and the cost is that of all probes:\n\n"
            + _table(["b [d]", "eta [1/τ]", "g [d/τ²]", "CM reached [d]", "target [d]", "held to [τ]", "converged",
                      "probes", "atom-steps", "wall [s]"], rows))


def _solid_transition_answer(preset, measured) -> str:
    """The section's first paragraph: eta* and (e'b')* per b under the preset's calibration rule, against
    the paper's, and the reading of the paper's numbers it rests on."""
    brackets = "; ".join(
        f"b' = {b:g}: eta* in ({number(search['eta_bracket'][0], 4)}, {number(search['eta_bracket'][1], 4)}], "
        f"(e'b')* in ({number(search['eb_bracket'][0], 3)}, {number(search['eb_bracket'][1], 3)}]"
        + ("" if search["converged"] else " (not converged)")
        for b, search in sorted(measured.searches.items()))
    ratio = ""
    at_paper = measured.searches.get(PAPER_BED_HEIGHT)
    if at_paper is not None and 0 < at_paper["eb_bracket"][0] and math.isfinite(at_paper["eb_bracket"][1]):
        low, high = (x / PAPER_PLATEAU_CRITICAL for x in at_paper["eb_bracket"])
        ratio = f" At the paper's b' = {PAPER_BED_HEIGHT:g} ours is {low:.2g}-{high:.2g} times its (e'b')*."
    return "**The answer.** " + _md(f"Under {preset.cm_rule.text()} (a = {preset.narrow_width:g} d, k = {preset.k:g}): "
               f"{brackets}. The paper: eta* ≈ {PAPER_ETA_STAR:g} and (e'b')* ≈ {PAPER_PLATEAU_CRITICAL:g} at b' = "
               f"{PAPER_BED_HEIGHT:g}, the same at every b.{ratio} The paper's three k-dependent numbers (eta*, "
               f"(e'b')* and Fig. 6's e' = {PAPER_FIG6_INELASTICITY:g} at eta = 1) agree with one another at k ≈ 8000 if "
               f"that e' is read as {PAPER_FIG6_INELASTICITY_READ:g}, which lmpgran does (docs/model.md §9), so k is "
               "not what separates the two.")


def _solid_transition_section(preset, measured, found: list[dict]) -> str:
    """The eta* searches: a table per b of brackets and points, and the exponent fits of Eq. (3)."""
    if not measured.searches:
        return "No transition search."
    t = preset.transition
    by_id = {c["id"]: c for c in found}
    fits = by_id["plateau_exponent"]["values"]
    rows = []
    for b, search in sorted(measured.searches.items()):
        (low, high), (eb_low, eb_high) = search["eta_bracket"], search["eb_bracket"]
        n_flat = sum(p["flat"] for p in search["points"])
        fit = fits.get(f"{b:g}", {})
        beta = (f"{number(fit['exponent'])} [{number(fit['interval'][0])}, {number(fit['interval'][1])}] "
                f"({fit['n_points']} points, (e'b')* = {number(fit['critical'])}"
                + (", at its bound: the smallest flat e'b'" if fit["critical_at_bound"] else "") + ")"
                if "exponent" in fit
                else f"not measurable ({fit.get('n_points', 0)} flat points, 4 needed)")
        rows.append([f"{b:g}", f"({number(low, 4)}, {number(high, 4)}]", f"({number(eb_low, 4)}, {number(eb_high, 4)}]",
                     f"{len(search['points'])} ({n_flat} flat)",
                     ("yes" if search["converged"] else "no") + ("" if search["monotonic"] else ", NOT monotonic"),
                     beta])
    point_rows = [[f"{r.bed_height:g}", f"{r.eta:.4g}", f"{r.gravity:.4g}", f"{r.search_eb:.3f}",
                   _cm_against_target(r.search_run_cm if pd.notna(r.search_run_cm) else r.mean_cm_y, r.target_cm,
                                      t.calibration_tolerance),
                   plus_minus(r.solid_fraction, r.solid_fraction_error), f"{r.search_h:.2f}",
                   "yes" if r.search_flat else "no", f"`{r.run_id}`"]
                  for r in measured.points.sort_values(["bed_height", "eta"]).itertuples()]
    return (_solid_transition_answer(preset, measured) + "\n\n"
            + _md(f"Before the sweeps, eta* is bracketed at a = {preset.narrow_width:g} d "
            "(`lmpgran.campaign.transition.locate_transition`): at every eta g is calibrated to "
            f"{preset.cm_rule.text()} (probes of {t.calibration_times[0]:g} + {t.calibration_times[1]:g} τ, the chosen "
            f"one continued over the measured run and g corrected until that run's CM is on target, tolerance "
            f"{t.calibration_tolerance:.0%}), the pipe runs {t.transient_time:g} τ + {t.average_time:g} τ with a dump "
            f"every {t.dump_interval:g} τ, and its solid structure over the averaged window (from where its CM, "
            f"then its solid fraction, stops drifting, MSER-5) decides: a flat region is h ≥ {t.min_flat_length:g} d. The bracket (start " + "; ".join(
                f"b = {b:g}: [{lo:g}, {hi:g}]" for b, lo, hi in t.start_brackets)
            + f") is k-sected in log eta ({t.per_round} etas per round) until its ends are within a factor "
              f"{1 + t.rel_tolerance:g}. e'b' uses e' "
              "measured in LAMMPS. The exponent β of h'/b'² = h0 (e'b' − (e'b')*)^β is fitted with h0, (e'b')* and β "
              "free to the flat points above the bracket (the search's and the narrow sweep runs'), with a 95 % "
              "profile-likelihood interval on β.") + "\n\n"
            + _table(["b [d]", "eta* bracket [1/τ]", "(e'b')* bracket", "points", "converged", "β [95 % interval]"], rows)
            + "\n\n" + _table(["b [d]", "eta [1/τ]", "g [d/τ²]", "e'b'", "CM averaged [d] (target)", "solid fraction",
                                 "h [d]", "flat region", "run"], point_rows)
            + "\n\nThe CM is that of the averaged window of the measured run, not of the calibration probe; "
              "**off** marks a point whose CM misses its target by more than the calibration tolerance "
              f"({t.calibration_tolerance:.0%}): there the calibrated g did not hold once the run was averaged.")


def _cm_against_target(cm: float, target: float, tolerance: float) -> str:
    """'58.3 (60)', with **off** where |cm - target| > tolerance x target."""
    if pd.isna(cm):
        return f"n/a ({target:g})"
    return f"{cm:.1f} ({target:g})" + (" **off**" if abs(cm - target) > tolerance * target else "")


def _points_section(results: pd.DataFrame) -> str:
    rows = []
    for r in results.sort_values(["bed_height", "eta", "width"]).itertuples():
        flat = "n/a" if pd.isna(r.flat_region) else ("yes" if r.flat_region else "no")
        rows.append([f"{r.bed_height:g}", f"{r.eta:g}", f"{r.width:g}", r.status, r.state or "n/a", number(r.alpha),
                     number(r.mean_cm_y), plus_minus(r.solid_fraction, r.solid_fraction_error), number(r.h), flat,
                     plus_minus(r.sigma, r.sigma_error), number(eb_of(r._asdict())), f"`{r.run_id}`"])
    return _table(["b", "eta", "a", "status", "state", "α", "CM [d]", "solid fraction", "h [d]", "flat region",
                   "σ [d]", "e'b'", "run"], rows)


def _lost_section(found: list[dict], lost: Sequence[dict]) -> str:
    """The runs left out of the claims (no analysis: missing, unfinished or unreadable), and the
    claims that lost each."""
    if not lost:
        return ""
    rows = [[f"`{r['run_id']}`", r["kind"], f"{r['bed_height']:g}", f"{r['eta']:g}", f"{r['width']:g}", r["reason"]]
            for r in lost]
    hit = [f"- {c['claim']}: lost " + ", ".join(f"`{run}`" for run in c["lost_runs"]) for c in found if c["lost_runs"]]
    return (f"{len(lost)} runs have no analysis (missing, unfinished, or none that can be read) and are left out "
            "of every claim:\n\n" + _table(["run", "kind", "b [d]", "eta [1/τ]", "a [d]", "why"], rows)
            + "\n\nClaims that lost runs (`lost_runs` in `claims.json`):\n\n" + ("\n".join(hit) or "None."))


def write_report(results: pd.DataFrame, preset, directory: str | Path,
                 figures: Mapping[str, tuple[str, Sequence[Path]]], measured, lost: Sequence[dict] = (),
                 long: pd.DataFrame | None = None) -> Path:
    """Write ``report.md`` and ``claims.json`` into ``directory``; returns the report's path.

    Parameters
    ----------
    figures : mapping
        Figure name -> (caption, [PNG path, SVG path]) under ``directory``, as
        :func:`lmpgran.paper.figures.draw_all` returns them.
    measured : TransitionResults
        The transition stage's searches and points (:mod:`lmpgran.paper.solid_transition`).
    lost : sequence of dict
        The runs without an analysis (:func:`lmpgran.paper.reproduce.lost_runs`): the report
        lists them and the claims that lost each.
    long : pandas.DataFrame, optional
        Claim II's long runs (:func:`lmpgran.paper.long_runs.long_table`).
    """
    directory = Path(directory)
    if results.empty:
        raise LmpgranError(f"no points in the results of {directory}")
    search = _search_record(directory)
    found = claims(results, preset, measured, search, lost, long)
    write_json(directory / "claims.json", found, default=float)
    claim_rows = [[c["claim"], c["paper"], c["ours"], c["verdict"], c["used"]] for c in found]
    disagreements = [c for c in found if not c["verdict"].startswith("agrees")]
    figure_text = "\n\n".join(f"![{caption}]({paths[0].relative_to(directory)})\n\n{_md(caption)} "
                              f"([SVG]({paths[1].relative_to(directory)}))" for caption, paths in figures.values())
    sections = [
        f"# Reproduction of Awazu, *Effective dimension transition of granular materials in the pipe*: "
        f"preset `{preset.name}`",
        f"{preset.description}. Generated by `lmpgran reproduce --{preset.name}` from stored results "
        "(`--report-only` rewrites this file without running anything).",
        CANNOT_SHOW.get(preset.name, ""),
        "## Parameters\n\n" + _parameters_section(preset, results),
        "## Cost\n\n" + _timing_section(directory, results),
        "## The paper's claims\n\n" + _table(["claim", "paper", "ours", "verdict", "parameters used"], claim_rows)
        + "\n\nThe values behind every row, with the runs they come from, are in `claims.json`; each run's "
          "`analysis/<settings key>/summary.json` (its `analysis_dir` in `results.csv`) holds its analysis.",
        "### Disagreements and untested claims\n\n" + ("\n".join(_md(f"- {c['claim']}: {c['verdict']}. Ours: {c['ours']}.")
                                                                 for c in disagreements) or "None."),
        ("### Runs left out\n\n" + section) if (section := _lost_section(found, lost)) else "",
        "## Solid transition\n\n" + _solid_transition_section(preset, measured, found),
        ("## The search of a*\n\n" + section) if (section := _search_section(directory, search)) else "",
        ("## Claim II: long runs beside a*\n\n" + section) if (section := _long_runs_section(preset, long)) else "",
        "## Figures\n\n" + figure_text,
        "## Restitution: the printed formula and the one used\n\n" + _restitution_section(results, preset),
        "## Which L\n\n" + _which_L_section(results, preset),
        "## Calibration of g\n\n" + _calibration_section(directory, preset),
        "## Every point\n\n" + _points_section(results),
    ]
    path = directory / "report.md"
    path.write_text("\n\n".join(s for s in sections if s) + "\n")
    return path
