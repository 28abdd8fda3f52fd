"""a*_p from seeded verdicts (lmpgran.campaign.crossing) on synthetic lines whose crossing is known by
construction: P(not 1D | a) = expit((a - A_STAR) / SCALE), so a*_p = A_STAR + SCALE logit(p)."""

import math

import numpy as np
import pytest
from scipy import optimize
from scipy.special import expit, logit

from lmpgran.campaign import crossing as cr
from lmpgran.errors import ParameterError

A_STAR, SCALE = 15.0, 0.8           # [d]
WIDTHS = np.arange(12.0, 18.5, 1.0)  # seven widths [d]


def verdicts(seeds, rng):
    """(widths, not_1d) of ``seeds`` trials at each width."""
    widths = np.repeat(WIDTHS, seeds)
    return widths, (rng.random(len(widths)) < expit((widths - A_STAR) / SCALE)).astype(int)


def test_the_estimate_is_the_maximum_likelihood_one():
    """Against an independent fit: the binomial log-likelihood minimised by scipy."""
    widths, y = verdicts(6, np.random.default_rng(1))

    def negative_log_likelihood(beta):
        eta = beta[0] + beta[1] * widths
        return float(np.sum(np.logaddexp(0.0, eta) - y * eta))

    beta = optimize.minimize(negative_log_likelihood, [0.0, 1.0], method="Nelder-Mead",
                             options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 20000}).x
    for level in (0.5, 0.1):
        found = cr.crossing(widths, y, level)
        assert not found.separated and found.trials == len(y)
        assert found.estimate == pytest.approx((logit(level) - beta[0]) / beta[1], abs=1e-3)
        assert found.interval[0] < found.estimate < found.interval[1]


def test_the_profile_interval_covers_the_true_crossing_about_95_percent_of_the_time():
    """60 synthetic lines of 6 seeds a width: a 95 % interval misses a*_0.5 = 15 d in about 3 of them;
    50 or fewer covering has probability 7e-4 for an exact 95 % interval (binomial, n = 60), so the
    test fails only for an interval that undercovers clearly (the profile interval is approximate
    with 42 trials a line)."""
    rng = np.random.default_rng(2)
    covered = 0
    for _ in range(60):
        low, high = cr.crossing(*verdicts(6, rng), 0.5).interval
        covered += low < A_STAR < high
    assert covered >= 51


def test_the_low_level_lies_below_the_median_crossing():
    widths, y = verdicts(10, np.random.default_rng(3))
    median, low = cr.crossing(widths, y, 0.5), cr.crossing(widths, y, 0.1)
    assert low.estimate < median.estimate
    # the constructed a*_0.1 = 15 + 0.8 logit(0.1) = 13.24 d lies in its interval
    assert low.interval[0] < A_STAR + SCALE * logit(0.1) < low.interval[1]


def brute_force_interval(widths, y, level, lowest, highest, step=2e-3):
    """The 95 % profile-likelihood interval of a*_p of separated verdicts, computed independently: the
    log-likelihood maximised over a grid of slopes from 0 to 1e4 (l -> 0 within the bracket at 1e4), on
    a grid of a* [d]; its ends are the grid points where 2 (0 - l_profile) first and last drops to the
    chi2 quantile."""
    from scipy import stats

    slopes = np.concatenate([[0.0], np.logspace(-2, 4, 800)])
    candidates = np.arange(lowest, highest, step)
    llf = np.empty(len(candidates))
    for chunk in np.array_split(np.arange(len(candidates)), 20):
        eta = slopes[:, None, None] * (widths[None, None, :] - candidates[None, chunk, None]) + logit(level)
        llf[chunk] = np.max(-np.sum(np.logaddexp(0.0, eta) - y * eta, axis=2), axis=0)
    inside = np.flatnonzero(-2.0 * llf <= stats.chi2.ppf(0.95, 1))
    return candidates[inside[0]], candidates[inside[-1]]


def test_separated_verdicts_have_no_estimate_and_a_profile_interval_against_the_supremum():
    """Separated verdicts (every 1D width below every other): no estimate; the interval is the profile
    likelihood's against the supremum l = 0, the same as a brute-force profile's to its grid.  One or two
    trials at a bracket end do not pin a*_p there (the interval reaches beyond the bracket); ten do: at
    each end 2 (0 - l) = -2 n log(1 - p), resp. -2 n log p, is then above the chi2 quantile 3.84."""
    widths = np.array([12.0, 13.0, 14.0, 14.0, 15.0, 16.0])
    y = np.array([0, 0, 0, 0, 1, 1])
    for level in (0.5, 0.1):
        found = cr.crossing(widths, y, level)
        assert found.separated and math.isnan(found.estimate) and found.bracket == (14.0, 15.0)
        expected = brute_force_interval(widths, y, level, 10.0, 18.0)
        assert found.interval == pytest.approx(expected, abs=5e-3)
    # p = 0.5: 2 ln 2 n = 2.77 (n = 2 at 14 d) and 1.39 (n = 1 at 15 d), both under 3.84: beyond both ends
    median = cr.crossing(widths, y, 0.5)
    assert median.interval[0] < 14.0 and median.interval[1] > 15.0
    # p = 0.1: -2 ln 0.1 = 4.61 at the 2D end (one trial) stops the interval there
    assert cr.crossing(widths, y, 0.1).interval[1] == 15.0
    many = np.repeat([13.0, 14.0, 15.0, 16.0], 10)
    assert cr.crossing(many, (many >= 15.0).astype(int), 0.5).interval == (14.0, 15.0)
    assert cr.crossing([], [], 0.5).interval == (-math.inf, math.inf)          # no verdict yet: nothing known
    # all 1D: the narrowest width not 1D is unknown, so the interval is open upwards, closed below
    all_1d = cr.crossing(widths, np.zeros(6), 0.5)
    assert all_1d.bracket == (16.0, math.inf) and all_1d.interval[1] == math.inf
    assert all_1d.interval[0] == pytest.approx(brute_force_interval(widths, np.zeros(6), 0.5, 12.0, 20.0)[0], abs=5e-3)


def test_one_seed_a_width_covers_the_crossing_far_more_often_than_its_bracket():
    """200 synthetic lines of one seed a width (the search's own verdicts, mostly separated): the profile
    interval covers a*_0.5 = 15 d in about 85 % (measured: 169; the likelihood-ratio interval is
    approximate with 7 trials), the bracket alone in about 60 % (122).  The bounds are 3 standard
    deviations of a binomial count at those rates (n = 200)."""
    rng = np.random.default_rng(5)
    interval = bracket = 0
    for _ in range(200):
        found = cr.crossing(*verdicts(1, rng), 0.5)
        interval += found.interval[0] < A_STAR < found.interval[1]
        bracket += found.bracket[0] < A_STAR <= found.bracket[1]
    assert interval >= 154 and bracket <= 143


def test_verdicts_falling_with_the_width_have_no_crossing():
    widths = np.repeat(WIDTHS, 3)
    y = (widths < 15.0).astype(int)
    y[0] = 0                                  # not separated, and not 1D likelier in narrow pipes
    found = cr.crossing(widths, y, 0.5)
    assert math.isnan(found.estimate) and found.interval == (-math.inf, math.inf)


@pytest.mark.parametrize("level", [0.0, 1.0, -0.5, float("nan"), "half"])
def test_a_level_outside_0_1_is_refused(level):
    with pytest.raises(ParameterError, match=r"'level' .*a probability in \(0, 1\)"):
        cr.crossing(WIDTHS, np.ones(len(WIDTHS)), level)


def test_a_line_gives_a_star_p_from_every_decided_verdict_of_every_seed():
    """The search's widths (seed 1) and its replicates (seeds 2, 3) with the undecided one left out:
    the verdicts at 14 and 15 d disagree across seeds, so the GLM has a maximum."""
    from lmpgran.campaign.boundary import LineResult, WidthResult

    def run(width, state, seed):
        return WidthResult(width, f"{width}-{seed}", state, 3000.0, {}, 1.0, seed)

    widths = (run(12.0, "1D", 1), run(14.0, "1D", 1), run(15.0, "2D", 1), run(18.0, "2D", 1))
    replicates = (run(14.0, "2D", 2), run(14.0, "1D", 3), run(15.0, "1D", 2), run(15.0, "bistable", 3),
                  run(15.0, "undecided", 4))
    line = LineResult(20.0, 2.8, 0.001, True, widths, (14.0, 15.0), True, "resolved", replicates=replicates)
    median, low = line.a_star_p
    expected = cr.crossing([12, 14, 15, 18, 14, 14, 15, 15], [0, 0, 1, 1, 1, 0, 0, 1], 0.5)
    assert median == expected and median.trials == 8 and not median.separated
    assert (median.level, low.level) == cr.LEVELS and low.estimate < median.estimate
    record = line.to_json()["a_star_p"][0]
    assert record["estimate"] == pytest.approx(median.estimate) and record["separated"] is False
