"""Each claim check of lmpgran.paper.claims on a made-up results table whose verdict is known.

The transition searches are made up too (:func:`search`): brackets chosen here, h'/b'^2 of their
flat points from Eq. (3) with a made-up amplitude, critical point and exponent.

The table: b' = 30, k = 8000, eta = 0.25 and 1.0, widths 9-90 d, sigma = 30 d at the narrow
a = 9 d.  It is built to look like the paper's picture: no flat region at eta = 0.25 (h = 0,
flat_region false, as analyze_run writes a run without solid rows), one at eta = 1.0 (h = 24 d,
flat_region true); 1D up to a = 30 d, 2D above at eta = 0.25, bistable
at a = 45 d = 1.5 sigma at eta = 1.0; alpha 1.9 at a = 15 d and 1.1 at a = 30 d; CM 60 d at
every width.  e'b' is the closed form, 1 - exp(-pi eta / sqrt(2k - eta^2)) times b' (0.1857 and
0.7359, computed here from lmpgran.model.contact), so (e'b')* = 0.282 lies between them.
"""

import json
import math
from dataclasses import replace

import pandas as pd
import pytest

from lmpgran.model import contact
from lmpgran.paper import claims
from lmpgran.paper.constants import paper_cluster_length, plateau_law
from lmpgran.paper.reproduce import PRESETS
from lmpgran.paper.solid_transition import TransitionResults

#: two flat points fit the two parameters of Eq. (3) at exponent 0.3 exactly: scipy finds no covariance
#: and says so; the estimator reports the error as NaN
pytestmark = pytest.mark.filterwarnings("ignore:Covariance of the parameters could not be estimated")
B, K, LOW, HIGH, SIGMA = 30.0, 8000.0, 0.25, 1.0, 30.0
PRESET = replace(PRESETS["quick"], name="test", bed_heights=(B,), sweep_etas=((B, (LOW, HIGH)),), k=K,
                 widths=(9.0, 15.0, 30.0, 45.0, 90.0), narrow_width=9.0, figure3_bed_height=B, figure5_bed_height=B)
STATES = {LOW: ["1D", "1D", "1D", "2D", "2D"], HIGH: ["1D", "1D", "1D", "bistable", "2D"]}
ALPHAS = [2.0, 1.9, 1.1, 1.0, 1.0]


def eb(eta: float) -> float:
    """Closed-form e'b' at b' = 30 [-]."""
    return (1 - contact.restitution(K, eta)) * B


#: h of a flat narrow point [d]: 0.8 sigma, a flat region over most of the cluster
FLAT_H = 0.8 * SIGMA


def paper_like(flat=None) -> pd.DataFrame:
    """The table of the module notes; ``flat`` maps eta -> whether the narrow width has a flat region."""
    flat = flat or {LOW: False, HIGH: True}
    rows = []
    for eta, states in STATES.items():
        for width, state, alpha in zip(sorted(PRESET.widths), states, ALPHAS):
            narrow = width == PRESET.narrow_width
            h, sigma = ((FLAT_H if flat[eta] else 0.0), SIGMA) if narrow else (math.nan, math.nan)
            flat_region = flat[eta] if narrow else math.nan
            rows.append({"bed_height": B, "eta": eta, "width": width, "state": state, "alpha": alpha,
                         "alpha_low": alpha - 0.1, "alpha_high": alpha + 0.1, "run_id": f"eta{eta:g}-a{width:g}",
                         "status": "complete", "h": h, "flat_region": flat_region, "sigma": sigma, "sigma_error": 0.1,
                         "eb": eb(eta), "inelasticity_measured": eb(eta) / B,
                         "inelasticity_closed_form": eb(eta) / B, "h_over_b2": h / B ** 2,
                         "sigma_over_b": sigma / B, "peaks_of_P": json.dumps([0.0 if state == "1D" else 2.0]),
                         "mean_cm_y": 60.0})
    return pd.DataFrame(rows)


def set_point(results: pd.DataFrame, eta: float, width: float, **values) -> pd.DataFrame:
    for name, value in values.items():
        results.loc[(results["eta"] == eta) & (results["width"] == width), name] = value
    return results


def search(b: float, etas, eta_star: float, law=(0.05, None, 0.3), monotonic=True) -> dict:
    """A stored search at b: flat above ``eta_star``; e'b' the closed form at b; h'/b'^2 of a flat point
    from Eq. (3) with ``law`` = (amplitude, critical (default: e'b' of the bracket's low end), exponent),
    times 1 + 2 % or 1 - 2 % alternately (made-up scatter: exact points would collapse the interval)."""
    eb_of = [(1 - contact.restitution(K, e)) * b for e in etas]
    flat = [e > eta_star for e in etas]
    low = max(e for e, f in zip(etas, flat) if not f)
    high = min(e for e, f in zip(etas, flat) if f)
    eb_low, eb_high = eb_of[list(etas).index(low)], eb_of[list(etas).index(high)]
    amplitude, critical, exponent = law[0], eb_low if law[1] is None else law[1], law[2]
    points = [{"eta": e, "eb": x, "flat": f, "h": 0.0, "run_id": f"t{b:g}-{e:g}", "gravity": 0.001,
               "inelasticity": x / b,
               "h_over_b2": float(plateau_law(x, amplitude, critical, exponent)) * (1 + 0.02 * (-1) ** i) if f else 0.0}
              for i, (e, x, f) in enumerate(zip(etas, eb_of, flat))]
    return {"eta_bracket": [low, high], "eb_bracket": [eb_low, eb_high], "points": points, "monotonic": monotonic,
            "converged": True}


def measured_of(*searches) -> TransitionResults:
    """TransitionResults of stored searches given as (b, search)."""
    rows = [{"bed_height": b, "eta": p["eta"], "width": 9.0, "run_id": p["run_id"], "run_path": "/nowhere",
             "search_flat": p["flat"], "search_h": p["h"], "search_h_over_b2": p["h_over_b2"], "search_eb": p["eb"]}
            for b, s in searches for p in s["points"]]
    return TransitionResults(dict(searches), pd.DataFrame(rows, columns=TransitionResults.empty().points.columns))


#: the paper's picture at b' = 30: eta* in (0.35, 0.4] contains 0.38, and Eq. (3) with exponent 0.3 through
#: the flat narrow sweep run of paper_like (h = FLAT_H at eta = 1.0), (e'b')* = e'b' at 0.35
PAPER_AMPLITUDE = FLAT_H / B ** 2 / (eb(HIGH) - eb(0.35)) ** 0.3
PAPER_SEARCH = (B, search(B, (0.25, 0.35, 0.4, 0.5, 0.6, 0.8), 0.38, law=(PAPER_AMPLITUDE, None, 0.3)))


def check(name: str, results: pd.DataFrame, measured: TransitionResults | None = None,
          search: dict | None = None) -> claims.Finding:
    measured = measured_of(PAPER_SEARCH) if measured is None else measured
    return claims.CHECKS[name](claims.ClaimContext.of(results, PRESET, measured, search))


def test_every_claim_has_one_check_in_the_same_order():
    assert list(claims.CHECKS) == list(claims.CLAIMS)


def test_the_paper_like_table_agrees_where_it_can_be_tested():
    verdicts = {c["id"]: c["verdict"] for c in claims.claims(paper_like(), PRESET, measured_of(PAPER_SEARCH))}
    assert verdicts.pop("eb_star_size_independent").startswith("inconclusive: 1 bed height")
    assert all(v.startswith("agrees") for v in verdicts.values()), verdicts


def test_nothing_analysed_tests_nothing():
    found = claims.claims(paper_like().assign(state=None), PRESET, measured_of(PAPER_SEARCH))
    assert [c["id"] for c in found] == list(claims.CLAIMS)
    assert {(c["ours"], c["verdict"]) for c in found} == {("no analysed run", "not tested")}


def test_eta_star_is_the_searchs_bracket_against_038_at_b30():
    found = check("eta_star", paper_like())
    assert found.verdict == "agrees: 0.38 lies in (0.35, 0.4]"
    assert found.values["30"]["eta_bracket"] == [0.35, 0.4] and found.values["30"]["points"] == 6
    assert found.runs == [f"t30-{e:g}" for e in (0.25, 0.35, 0.4, 0.5, 0.6, 0.8)]
    ours = measured_of((B, search(B, (1.0, 1.26, 1.361, 1.6), 1.3)))         # a bracket like b' = 30's (made up)
    assert check("eta_star", paper_like(), ours).verdict.startswith("disagrees: 0.38 lies outside (1.26, 1.36]")
    interleaved = measured_of((B, search(B, (0.25, 0.35, 0.4, 0.6), 0.38, monotonic=False)))
    assert check("eta_star", paper_like(), interleaved).verdict.startswith("inconclusive")


def test_eta_star_elsewhere_than_b30_is_inconclusive_and_mapped_through_eb():
    found = check("eta_star", paper_like(), measured_of((15.0, search(15.0, (3.5, 4.0, 4.6, 6.0), 4.3))))
    assert found.verdict == "inconclusive: eta* not located at b' = 30 (the paper's bed)"
    # size independence would put (e'b')* at b' = 30 on the etas whose closed-form e'b' at 30 are the bracket's
    eb_low, eb_high = ((1 - contact.restitution(K, e)) * 15.0 for e in (4.0, 4.6))
    for eta, eb_target in zip(found.values["mapped_to_b30"], (eb_low, eb_high)):
        assert (1 - contact.restitution(K, eta)) * 30 == pytest.approx(eb_target, rel=1e-9)


def test_eb_star_brackets_against_0282():
    found = check("eb_star", paper_like())
    assert found.verdict == "agrees: 0.282 lies in every bracket"
    assert found.values["30"] == pytest.approx([eb(0.35), eb(0.4)])
    assert found.values["30"] == pytest.approx([0.2597, 0.2966], abs=1e-4)    # 30 (x - x²/2 + x³/6), x = π η / 126.49
    above = measured_of((B, search(B, (1.0, 1.26, 1.361, 1.6), 1.3)))
    assert check("eb_star", paper_like(), above).verdict.startswith("disagrees: 0.282 lies outside every bracket")
    assert check("eb_star", paper_like(), TransitionResults.empty()).verdict == claims.NO_SEARCH


def test_eb_star_is_size_independent_only_when_the_brackets_overlap():
    b20 = (20.0, search(20.0, (2.55, 2.63, 2.71, 2.8), 2.67))              # docs/results.md §4's b = 20 d points
    b30 = (B, search(B, (1.0, 1.26, 1.361, 1.6), 1.3))
    found = check("eb_star_size_independent", paper_like(), measured_of(b20, b30))
    assert found.verdict == "disagrees: the brackets of b' = 20 and 30 do not overlap"       # (1.27, 1.31] vs (0.93, 1.0]
    # b' = 20 at the etas whose e'b' straddle those of b' = 30: e'(eta) b' = const, e' ~ pi eta / sqrt(2k)
    b20_overlapping = (20.0, search(20.0, (1.5, 1.9, 2.05, 2.4), 2.0))
    assert (check("eb_star_size_independent", paper_like(), measured_of(b20_overlapping, b30)).verdict
            == "agrees: every pair of brackets overlaps")


def test_plateau_exponent_is_fitted_with_a_profile_likelihood_interval():
    etas = (1.0, 1.26, 1.4, 1.6, 1.9, 2.3, 2.8)
    steep = measured_of((B, search(B, etas, 1.3, law=(0.02, 0.9, 0.8))))   # Eq. (3) points, exponent 0.8, ± 2 %
    found = check("plateau_exponent", paper_like({LOW: False, HIGH: False}), steep)
    fit = found.values["30"]
    assert fit["n_points"] == 5 and fit["interval"][0] <= 0.8 <= fit["interval"][1] and fit["bounded"]
    assert fit["exponent"] == pytest.approx(0.8, abs=0.2)
    assert found.verdict == "disagrees: 0.3 lies outside the interval at 1 b"
    paper = measured_of((B, search(B, etas, 1.3, law=(0.02, 0.9, 0.3))))
    assert check("plateau_exponent", paper_like({LOW: False, HIGH: False}), paper).verdict.startswith("agrees")
    few = check("plateau_exponent", paper_like({LOW: False, HIGH: False}),
                measured_of((B, search(B, (1.0, 1.26, 1.4, 1.6), 1.3))))
    assert few.verdict == "not tested: too few flat points at every b"
    assert few.ours.startswith("b' = 30: not measurable: 2 flat points")


def test_the_narrow_sweep_runs_count_towards_the_exponent():
    """3 flat search points and the sweep's flat narrow run at eta = 1.0 make the 4 a fit needs."""
    search_only = measured_of((B, search(B, (0.25, 0.35, 0.4, 0.5, 0.7), 0.38)))
    assert check("plateau_exponent", paper_like({LOW: False, HIGH: False}), search_only).values["30"] == {"n_points": 3}
    found = check("plateau_exponent", paper_like(), search_only)
    assert found.values["30"]["n_points"] == 4 and "eta1-a9" in found.runs


def test_cluster_coefficients_compare_our_sigma_with_eq4():
    results = paper_like()
    for eta in (LOW, HIGH):
        sigma = float(paper_cluster_length(eb(eta))) * B                    # exactly the paper's curve
        results = set_point(results, eta, 9.0, sigma=sigma, sigma_over_b=sigma / B)
    assert check("cluster_coefficients", results).verdict == "agrees: our σ'/b' is 1 × the paper's curve on average"
    results["sigma_over_b"] *= 1.5
    assert check("cluster_coefficients", results).verdict.startswith("disagrees: our σ'/b' is 1.5 ×")


def test_narrow_1d_wide_2d():
    assert check("narrow_1d_wide_2d", paper_like()).verdict == "agrees"
    found = check("narrow_1d_wide_2d", set_point(paper_like(), LOW, 90.0, state="1D"))
    assert found.verdict == "disagrees for some eta"
    assert found.runs == ["eta0.25-a9", "eta1-a9", "eta0.25-a90", "eta1-a90"]


def test_a_star_is_compared_with_sigma():
    found = check("a_star_sigma", paper_like())
    assert found.verdict == "agrees (a* bracket within a factor 1.5 of σ)"
    assert [v["a_star"] for v in found.values] == [[30.0, 45.0], [30.0, 45.0]]      # last 1D, first not 1D
    small = set_point(set_point(paper_like(), LOW, 9.0, sigma=5.0), HIGH, 9.0, sigma=5.0)
    assert check("a_star_sigma", small).verdict == "disagrees for 2 of 2 eta (a* bracket within a factor 1.5 of σ)"


def test_a_star_of_a_search_is_the_searchs_bracket():
    """Where a search judged the widths (``search_state``), its verdicts place a*, undecided widths take
    no part (as in the search), and the analysis's state is shown where it differs."""
    results = paper_like()
    results["search_state"] = None
    results = set_point(results, LOW, 15.0, search_state="1D", state="2D")     # stopped early as 1D
    results = set_point(results, LOW, 30.0, search_state="undecided")          # analysed 1D over its cap
    results = set_point(results, LOW, 45.0, search_state="2D")
    found = check("a_star_sigma", results)
    assert [v["a_star"] for v in found.values] == [[15.0, 45.0], [30.0, 45.0]]
    text = check("continuous_below", results).ours
    assert "eta 0.25: 9:1D 15:1D (analysis: 2D) 30:undecided (analysis: 1D) 45:2D@2 90:2D" in text


def test_continuous_below():
    assert check("continuous_below", paper_like()).verdict == "agrees"
    bistable = set_point(paper_like(), LOW, 30.0, state="bistable")         # below eta*: no flat region at 0.25
    found = check("continuous_below", bistable)
    assert found.verdict == "disagrees: bistable points below eta*" and found.values["n_bistable"] == 1


def test_coexistence_above():
    assert check("coexistence_above", paper_like()).values == {"bistable_widths": {"1.0": [45.0]},
                                                               "seed_flips": {"1.0": []}}
    assert check("coexistence_above", paper_like()).verdict == "agrees"
    moved = set_point(set_point(paper_like(), HIGH, 45.0, state="2D"), HIGH, 15.0, state="bistable")
    assert check("coexistence_above", moved).verdict == "disagrees: no bistable point at a ≳ σ for eta 1"  # 15 < 0.75 σ


def test_coexistence_across_seeds_is_inconclusive_not_a_disagreement():
    """No bistable run above eta*, but a search whose second seed is 2D at a width (30 d = σ) that the
    search's seed found 1D: the two states coexist without a run switching, "inconclusive"; the
    same flip at 15 d < 0.75 σ leaves "disagrees"."""
    no_bistable = set_point(paper_like(), HIGH, 45.0, state="2D")

    def search_with_flip(width):
        line = {"bed_height": B, "eta": HIGH, "widths": [{"width": w, "state": s} for w, s in
                                                        zip(sorted(PRESET.widths), STATES[HIGH])],
                "replicates": [{"width": width, "state": "2D", "seed": 2, "run_id": "r2"}],
                "replicates_against": ["r2"]}
        return {"lines": [line]}

    found = check("coexistence_above", no_bistable, search=search_with_flip(30.0))
    assert found.verdict.startswith("inconclusive: no bistable run at a ≳ σ for eta 1, but there a width is 1D")
    assert "30 d is 1D for the search's seed, 2D for seed 2" in found.ours
    assert found.values["seed_flips"] == {"1.0": [{"width": 30.0, "state": "1D", "seed": 2, "other": "2D"}]}
    assert check("coexistence_above", no_bistable, search=search_with_flip(15.0)).verdict.startswith("disagrees")
    # below eta* the flip is shown, and the verdict (no bistable run) is unchanged
    below = check("continuous_below", paper_like(), search={"lines": [{
        "bed_height": B, "eta": LOW, "widths": [{"width": 45.0, "state": "2D"}],
        "replicates": [{"width": 45.0, "state": "1D", "seed": 2, "run_id": "r2"}], "replicates_against": ["r2"]}]})
    assert below.verdict == "agrees" and "45 d is 2D for the search's seed, 1D for seed 2" in below.ours
    # "above eta*" is above the search's bracket: here eta* in (1.26, 1.36] lies above both sweep etas
    higher = measured_of((B, search(B, (1.0, 1.26, 1.361, 1.6), 1.3)))
    assert check("coexistence_above", paper_like(), higher).verdict == "not tested (no flat region)"
    # without a search at that b, the narrowest sweep width's flat region decides
    assert check("coexistence_above", paper_like({LOW: False, HIGH: False}),
                 TransitionResults.empty()).verdict == "not tested (no flat region)"


def test_shape_sequence_at_half_one_and_one_and_a_half_sigma():
    found = check("shape_sequence", paper_like())
    assert found.verdict == "agrees"                                      # alpha 1.9, 1.1, then bistable
    assert [v["width"] for v in found.values.values()] == [15.0, 30.0, 45.0]
    assert check("shape_sequence", set_point(paper_like(), HIGH, 30.0, alpha=2.5)).verdict == "disagrees (see values)"


def test_cm_independent_of_a():
    assert check("cm_independent_of_a", paper_like()).verdict == "agrees (largest spread 0%)"
    found = check("cm_independent_of_a", set_point(paper_like(), LOW, 15.0, mean_cm_y=80.0))
    assert found.verdict == "disagrees (spread up to 33%)"                # 80 / 60 - 1; only a = 9, 15 < b
    assert found.values["spreads"] == pytest.approx([1 / 3, 0.0])


def test_a_fit_whose_critical_point_is_its_first_flat_point_is_inconclusive():
    """h jumps at the first flat point (Eq. 3 with its (e'b')* 1e-4 below it, exponent 0.05): the data hold
    no point between (e'b')* and the jump, so beta is not measured there."""
    etas = (1.0, 1.26, 1.4, 1.6, 1.9, 2.3, 2.8)
    first_flat = (1 - contact.restitution(K, 1.4)) * B
    jump = measured_of((B, search(B, etas, 1.3, law=(0.02, first_flat - 1e-4, 0.05))))
    found = check("plateau_exponent", paper_like({LOW: False, HIGH: False}), jump)
    assert found.values["30"]["critical_at_bound"]
    assert found.verdict.startswith("inconclusive: at some b the fitted (e'b')* sits at the smallest flat e'b'")


def long_run(side: str, eta: float, width: float, state: str, **values) -> dict:
    """A row of the long runs' table (lmpgran.paper.long_runs.long_table) with made-up dwell statistics."""
    row = {"bed_height": B, "eta": eta, "width": width, "side": side, "state": state, "run_id": f"long-{eta:g}-{width:g}",
           "run_time": 50000.0, "target_dwells": 20, "analysis_error": None,
           "state_reason": "" if state == "bistable" else "the two states overlap (Ashman's D = 1.2 < 2)",
           "switching_rate": 0.00059, "switching_rate_low": 0.0004, "switching_rate_high": 0.0008,
           "dwells_low": 14, "dwells_high": 13, "dwell_low_mean": 700.0, "dwell_low_low": 560.0,
           "dwell_low_high": 850.0, "dwell_high_mean": 1000.0, "dwell_high_low": 800.0, "dwell_high_high": 1200.0,
           "occupancy_low": 0.41, "solid_fraction_low": 0.096, "solid_fraction_high": 0.009}
    return {**row, **values}


def check_with_long(name: str, rows: list[dict]) -> claims.Finding:
    context = claims.ClaimContext.of(paper_like(), PRESET, measured_of(PAPER_SEARCH), None, pd.DataFrame(rows))
    return claims.CHECKS[name](context)


def test_long_runs_above_eta_star_decide_the_coexistence():
    """Above eta* (1.0 here) the long runs decide: one bistable run agrees, none disagrees, whatever the
    short runs said (paper_like has a bistable width above eta*); the statistics are quoted."""
    switching = [long_run("above", HIGH, 30.0, "bistable"), long_run("above", HIGH, 45.0, "2D")]
    found = check_with_long("coexistence_above", switching)
    assert found.verdict == "agrees: 1 of 2 long runs above eta* switch between the 1D and 2D states, at every (b, eta)"
    assert ("a = 30 d (50000 τ): bistable; 0.59 [0.4, 0.8] switches per 1000 τ; 1D dwells 700 [560, 850] τ "
            "(n = 14), 2D 1000 [800, 1200] τ (n = 13); 1D occupancy 0.41; solid fraction 0.096 in 1D, "
            "0.009 in 2D (fewer than the 20 dwells a state asked for: run longer)") in found.ours
    assert found.values["bistable_long_widths"] == [30.0] and "long-1-30" in found.runs
    none = check_with_long("coexistence_above", [long_run("above", HIGH, 30.0, "1D", dwells_low=0, dwells_high=0)])
    assert none.verdict == "disagrees: no long run switches between the 1D and 2D states at b' = 30, eta = 1"
    assert "the two states overlap" in none.ours and "run longer" not in none.ours   # no dwells: not a matter of time
    # at a second b one run switches: the verdict names the (b, eta) where none does, and the other
    other_b = long_run("above", HIGH, 40.0, "bistable", bed_height=40.0)
    mixed = check_with_long("coexistence_above", [long_run("above", HIGH, 30.0, "2D"), other_b])
    assert mixed.verdict == ("disagrees: no long run switches between the 1D and 2D states at b' = 30, eta = 1 "
                             "(one does at b' = 40, eta = 1)")
    # an unanalysed long run takes no part: the short runs decide again
    unanalysed = long_run("above", HIGH, 30.0, None, analysis_error="its run is running")
    assert check_with_long("coexistence_above", [unanalysed]).verdict == "agrees"


def test_a_bistable_long_run_below_eta_star_disagrees_with_a_continuous_transition():
    assert check_with_long("continuous_below", [long_run("below", LOW, 30.0, "1D")]).verdict == "agrees"
    found = check_with_long("continuous_below", [long_run("below", LOW, 30.0, "bistable")])
    assert found.verdict == "disagrees: bistable points below eta*" and found.values["n_bistable_long"] == 1
