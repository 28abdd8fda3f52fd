"""The phase-diagram estimators of lmpgran.paper.estimators on inputs whose answers are known."""

import math

import numpy as np
import pandas as pd
import pytest

from lmpgran.errors import ParameterError
from lmpgran.model import contact
from lmpgran.paper import estimators
from lmpgran.paper.constants import (
    PAPER_CLUSTER_COEFFICIENTS,
    paper_cluster_length,
    plateau_law,
)
from lmpgran.paper.estimators import fit_plateau_law


def test_fit_plateau_law_recovers_made_up_parameters():
    eb = np.linspace(0.3, 1.2, 12)
    (amplitude, critical, exponent), _ = fit_plateau_law(eb, plateau_law(eb, 0.05, 0.27, 0.35))
    assert (amplitude, critical, exponent) == pytest.approx((0.05, 0.27, 0.35), rel=1e-4)
    with pytest.raises(ParameterError, match=">= 4 points"):
        fit_plateau_law(eb[:3], plateau_law(eb[:3], 0.05, 0.27, 0.35))


def test_eta_for_eb_inverts_the_closed_form():
    for eta in (0.25, 0.38, 1.0, 4.0):
        eb = (1 - contact.restitution(8000.0, eta)) * 30
        assert estimators.eta_for_eb(eb, 30.0, 8000.0) == pytest.approx(eta, rel=1e-12)
    # docs/model.md §3: (e'b')* = 0.282 at b' = 30 and k = 8000 is eta ~ 0.38
    assert estimators.eta_for_eb(0.282, 30.0, 8000.0) == pytest.approx(0.38, abs=0.005)


def test_k_for_inelasticity_inverts_the_closed_form():
    for k, eta in ((8000.0, 0.38), (8000.0, 1.0), (500.0, 4.0)):
        assert estimators.k_for_inelasticity(1 - contact.restitution(k, eta), eta) == pytest.approx(k, rel=1e-12)


def _narrow(eb, h_over_b2, sigma_over_b, flat):
    return pd.DataFrame({"eb_used": eb, "h_over_b2": h_over_b2, "sigma_over_b": sigma_over_b, "flat": flat})


def test_fit_exponent_recovers_a_known_law_and_its_interval_narrows_with_less_scatter():
    eb = np.array([1.1, 1.25, 1.4, 1.6, 1.9, 2.3])
    truth = (0.03, 0.95, 0.5)                      # h0, (e'b')*, exponent: made up
    exact = estimators.fit_exponent(eb, plateau_law(eb, *truth))
    assert (exact.amplitude, exact.critical, exact.exponent) == pytest.approx(truth, rel=1e-3)
    scatter = np.array([1, -1, 1, -1, 1, -1])      # alternating relative scatter of the made-up points
    wide = estimators.fit_exponent(eb, plateau_law(eb, *truth) * (1 + 0.05 * scatter))
    narrow = estimators.fit_exponent(eb, plateau_law(eb, *truth) * (1 + 0.01 * scatter))
    assert wide.interval[0] <= narrow.interval[0] <= 0.5 <= narrow.interval[1] <= wide.interval[1]
    assert narrow.bounded and narrow.n_points == 6


def test_fit_exponent_interval_ends_where_the_profile_crosses_its_threshold_not_on_the_grid():
    """With 1 % scatter the interval on beta is far narrower than the grid's 0.02 steps; its ends are the
    betas whose profiled RSS gives n ln(RSS / RSS_min) = chi^2_1(0.95) = 3.84 (the interval's definition)."""
    eb = np.array([1.1, 1.25, 1.4, 1.6, 1.9, 2.3])
    scatter = np.array([1, -1, 1, -1, 1, -1])
    h = plateau_law(eb, 0.03, 0.95, 0.5) * (1 + 0.01 * scatter)       # made-up law, as above
    fit = estimators.fit_exponent(eb, h)
    rss_min = float(np.sum((h - plateau_law(eb, fit.amplitude, fit.critical, fit.exponent)) ** 2))
    for end in fit.interval:
        rss = estimators._best_at_exponent(eb, h, end)[0]
        assert len(eb) * np.log(rss / rss_min) == pytest.approx(3.841458820694124, rel=1e-4)
    assert fit.interval[0] < fit.exponent < fit.interval[1]


def test_fit_exponent_refuses_too_few_or_unflat_points():
    with pytest.raises(ParameterError, match=">= 4 distinct points"):
        estimators.fit_exponent([1.0, 1.0, 1.2, 1.3], [0.01, 0.01, 0.02, 0.03])
    with pytest.raises(ParameterError, match="h'/b'"):
        estimators.fit_exponent([1.0, 1.1, 1.2, 1.3], [0.0, 0.01, 0.02, 0.03])


def test_flat_points_join_the_searches_and_the_narrow_sweep_runs():
    preset = type("Preset", (), {"narrow_width": 9.0})()
    points = pd.DataFrame({"bed_height": 15.0, "eta": [3.5, 6.0], "run_id": ["s1", "s2"], "search_flat": [False, True],
                           "search_eb": [1.25, 2.09], "search_h_over_b2": [0.0, 0.022]})
    results = pd.DataFrame({"bed_height": 15.0, "eta": [9.0, 9.0], "width": [9.0, 20.0], "flat_region": [True, True],
                            "h_over_b2": [0.05, 0.06], "eb": [3.0, 3.0], "sigma_error": 1.0, "run_id": ["w1", "w2"]})
    flat = estimators.flat_points(results, points, preset)
    assert flat[["run_id", "source", "eb", "h_over_b2"]].values.tolist() == [["s2", "transition", 2.09, 0.022],
                                                                             ["w1", "sweep", 3.0, 0.05]]
    fits = estimators.exponent_fits(flat, {15.0: {"eb_bracket": [1.25, 2.09]}})
    assert fits == {15.0: 2}                       # fewer than 4 points: their count


def test_cluster_fit_recovers_the_papers_coefficients():
    eb = np.array([0.12, 0.18, 0.26, 0.44, 0.74])
    fit = estimators.cluster_fit(_narrow(eb, np.zeros_like(eb), paper_cluster_length(eb), np.ones_like(eb, bool)))
    assert fit.coefficients == pytest.approx(PAPER_CLUSTER_COEFFICIENTS, rel=1e-9)
    assert fit.rms_paper == pytest.approx(0.0, abs=1e-12)
    few = estimators.cluster_fit(_narrow(eb[:3], np.zeros(3), paper_cluster_length(eb[:3]), np.ones(3, bool)))
    assert few.coefficients is None and "3 points" in few.note


def test_the_flat_flag_is_the_summarys_and_unmeasured_points_are_left_out():
    """narrow_rows and flat_at read flat_region as analyze_run wrote it (h >= MIN_FLAT_LENGTH of solid rows); a
    point without a dump has flat_region NaN in the table: neither flat nor counted as not flat."""
    preset = type("Preset", (), {"narrow_width": 9.0})()
    results = pd.DataFrame({
        "bed_height": 30.0, "eta": [0.25, 0.5, 1.0, 2.0, 1.0], "width": [9.0, 9.0, 9.0, 9.0, 20.0],
        "flat_region": [False, math.nan, True, True, False], "h": [0.0, math.nan, 12.0, 20.0, 0.0],
        "h_over_b2": [0.0, math.nan, 12.0 / 900, 20.0 / 900, 0.0], "sigma": 25.0, "sigma_error": 1.0,
        "sigma_over_b": 25.0 / 30, "eb": [0.1, 0.2, 0.7, 1.4, 0.7], "run_id": list("abcde")})
    narrow = estimators.narrow_rows(results, preset)
    assert narrow["run_id"].tolist() == ["a", "c", "d"]                  # by e'b'; not the wide one, not the NaN
    assert narrow["flat"].tolist() == [False, True, True]
    assert [estimators.flat_at(results, 30.0, eta) for eta in (0.25, 0.5, 1.0)] == [False, False, True]
    # a flag read back from Parquet is an object column of True, False and None
    results["flat_region"] = pd.Series([False, None, True, True, False], dtype=object)
    assert estimators.narrow_rows(results, preset)["flat"].tolist() == [False, True, True]

def test_the_bracket_of_a_star_of_each_line_including_one_never_decided():
    """Made-up search verdicts per width: a resolved line [widest 1D below the first not-1D, that
    width); all 1D: [widest, inf); the first width already 2D: [0, it); every width undecided (a
    study whose beds have not settled): [0, inf), where the widths' states are still listed."""
    lines = {1.0: ["1D", "undecided", "1D", "2D", "2D"], 2.0: ["1D"] * 5, 3.0: ["2D", "bistable", "2D", "2D", "2D"],
             4.0: ["undecided"] * 5}
    widths = [6.0, 8.0, 10.0, 12.0, 14.0]
    results = pd.DataFrame([{"bed_height": 10.0, "eta": eta, "width": a, "search_state": state, "state": "1D",
                             "sigma": 9.0, "flat_region": False, "run_id": f"{eta:g}-{a:g}"}
                            for eta, states in lines.items() for a, state in zip(widths, states)])
    found = estimators.transition_widths(results).set_index("eta")
    assert [tuple(found.loc[eta, ["a_star_low", "a_star_high"]]) for eta in lines] == \
        [(10.0, 12.0), (14.0, math.inf), (0.0, 6.0), (0.0, math.inf)]
    assert found.loc[4.0, "states"] == dict.fromkeys(widths, "undecided")
