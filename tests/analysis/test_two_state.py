"""Tests of lmpgran.analysis.two_state on synthetic series whose states and dwell times are known by
construction.

The telegraph signal switches between a 1D-like level |0.03 + 0.02 x| and a 2D-like one
0.2 + 0.07 x (x unit-variance AR(1) noise with a correlation time of 3 tau, the levels and spreads of
L_net [d^2/tau] at b' = 20, a = 18 d, eta = 2.8 in 5 tau block means), with exponential dwells of
means 300 and 600 tau.  The single-state series are AR(1) noise, also skewed (|.|, exp), with
correlation times from 3 to 50 tau: a two-state model cuts them in two too, and the criteria must
not call them two states.
"""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from lmpgran.analysis import two_state as ts
from lmpgran.errors import ParameterError

DT = 0.25                    # sample interval [tau], as the presets
LOW_DWELL, HIGH_DWELL = 300.0, 600.0   # mean dwells of the telegraph [tau]


def ar1(n, correlation_time, rng):
    """Unit-variance AR(1) noise with the given correlation time [tau]."""
    phi = math.exp(-DT / correlation_time)
    x = lfilter([1.0], [1.0, -phi], rng.normal(size=n) * math.sqrt(1 - phi ** 2))
    return x / x.std()


def telegraph(duration, rng, means=(LOW_DWELL, HIGH_DWELL)):
    """(time [tau], L_net, state per sample, the dwells in order: state, start, length), exponential
    dwells of ``means`` [tau] (1D, 2D)."""
    time = np.arange(int(duration / DT)) * DT
    state = np.zeros(len(time), dtype=int)
    t, s, dwells = 0.0, 0, []
    while t < duration:
        length = rng.exponential(means[s])
        state[(time >= t) & (time < t + length)] = s
        dwells.append((s, t, length))
        t, s = t + length, 1 - s
    L = np.where(state == 1, 0.2 + 0.07 * ar1(len(time), 3.0, rng), np.abs(0.03 + 0.02 * ar1(len(time), 3.0, rng)))
    return time, L, state, dwells


def test_a_telegraph_signal_switches_with_its_dwell_times():
    rng = np.random.default_rng(1)
    time, L, truth, dwells = telegraph(5e4, rng)
    r = ts.fit_two_states(time, L)
    assert r.switching and r.reason == ""
    assert r.separation > 3
    assert r.level[0] == pytest.approx(0.03, abs=0.01) and r.level[1] == pytest.approx(0.2, abs=0.02)
    # the path agrees with the constructed states on all but the blocks that straddle a switch
    per_block = truth[::r.block][:len(r.states)]
    assert np.mean(per_block == r.states) > 0.97
    # every complete dwell of the construction is found but those shorter than two blocks, each of which
    # merges its neighbours into one (two dwells fewer)
    complete = [length for s, _, length in dwells[1:-1]]
    short = sum(length < 2 * r.block_time for length in complete)
    assert len(complete) - 2 * short - 2 <= len(r.dwell_low) + len(r.dwell_high) <= len(complete) + 2
    # the constructed means lie in the 95 % intervals, and the found means near the sample means
    truth_low = np.mean([length for s, _, length in dwells[1:-1] if s == 0])
    truth_high = np.mean([length for s, _, length in dwells[1:-1] if s == 1])
    assert r.mean_dwell_low == pytest.approx(truth_low, rel=0.1)
    assert r.mean_dwell_high == pytest.approx(truth_high, rel=0.1)
    assert r.mean_dwell_low_interval[0] < LOW_DWELL < r.mean_dwell_low_interval[1]
    assert r.mean_dwell_high_interval[0] < HIGH_DWELL < r.mean_dwell_high_interval[1]
    # the low state's share of the time: 300 / 900 = 1/3
    assert r.occupancy_low_interval[0] < 1 / 3 < r.occupancy_low_interval[1]
    assert r.occupancy_low == pytest.approx(np.mean(truth == 0), abs=0.02)
    # one switch per 450 tau on average: 2.2 per 1000 tau
    low, high = r.switching_rate_interval
    assert low < 1 / 450 < high and r.switches == np.count_nonzero(np.diff(r.states))


@pytest.mark.parametrize("name, make", [
    ("AR(1), 3 tau", lambda rng: np.abs(1 + 0.3 * ar1(200_000, 3.0, rng))),
    ("AR(1), 50 tau", lambda rng: np.abs(1 + 0.3 * ar1(200_000, 50.0, rng))),
    ("half-normal AR(1), 20 tau", lambda rng: np.abs(ar1(200_000, 20.0, rng))),
    ("log-normal AR(1), 30 tau", lambda rng: np.exp(0.8 * ar1(200_000, 30.0, rng))),
    ("2D for 8000 tau", lambda rng: np.abs(0.2 + 0.07 * ar1(32_000, 5.0, rng))),
])
def test_one_fluctuating_state_is_not_two(name, make):
    L = make(np.random.default_rng(2))
    r = ts.fit_two_states(np.arange(len(L)) * DT, L)
    assert not r.switching, f"{name}: {r.reason!r}"
    assert "overlap" in r.reason or "correlation times" in r.reason


def test_too_few_dwells_are_not_yet_two_states():
    """The same telegraph, 2500 tau of it (five dwells of each mean in all): fewer than 20 complete
    dwells a state, and nothing to tell two states from one fluctuating one by their persistence."""
    time, L, _, _ = telegraph(2500.0, np.random.default_rng(3))
    r = ts.fit_two_states(time, L, min_dwells=20)
    assert not r.switching and r.reason != ""


def test_dwells_and_rates_by_hand():
    states = np.array([0, 0, 1, 1, 1, 0, 1, 1])
    low, high = ts.dwell_times(np.arange(8.0), states)
    # dwells: 0 over [0, 2) cut at the start, 1 over [2, 5) = 3, 0 over [5, 6) = 1, 1 from 6 cut at the end
    np.testing.assert_array_equal(low, [1.0])
    np.testing.assert_array_equal(high, [3.0])
    # Garwood's 95 % interval of 10 events (textbook: 4.795 to 18.39)
    lo, hi = ts.rate_interval(10, 1.0)
    assert lo == pytest.approx(4.7954, abs=1e-3) and hi == pytest.approx(18.390, abs=1e-2)
    assert ts.rate_interval(0, 2.0)[0] == 0.0 and ts.rate_interval(0, 2.0)[1] == pytest.approx(3.689 / 2, abs=1e-3)
    # Ashman's D of two samples a known distance apart: sqrt(2) * 4 / sqrt(1 + 1) = 4
    a, b = np.array([-1.0, 1.0]), np.array([3.0, 5.0])
    assert ts.ashman_d(a, b) == pytest.approx(4.0 * math.sqrt(2) / math.sqrt(2 + 2))
    # no spread: apart if the means differ, else not at all (a solid fraction 0 in both states)
    assert ts.ashman_d(np.zeros(3), np.ones(3)) == math.inf and ts.ashman_d(np.zeros(3), np.zeros(3)) == 0.0
    # solid fraction of samples by the state of the block they fall in
    assert ts.state_means(np.array([0.0, 10.0, 20.0]), np.array([0, 1, 0]), [1.0, 5.0, 12.0, 25.0],
                          [0.4, 0.6, 0.1, 0.5]) == pytest.approx((0.5, 0.1))


@pytest.mark.parametrize("value", [0, -1, 2.5, True, "5"])
def test_bad_min_dwells_is_refused(value):
    with pytest.raises(ParameterError, match=r"'min_dwells' .*a whole number >= 1"):
        ts.fit_two_states(np.arange(10.0), np.ones(10), min_dwells=value)


#: mean dwells of the two-signal telegraph [tau], of the order of the runs above (e'b')*
SLOW_DWELLS = (2000.0, 2500.0)


def two_signals(duration, rng, solid_levels):
    """A telegraph with dwells of SLOW_DWELLS whose high state's L_net drifts from one dwell to the next
    (level 0.15-0.35), as the 2D epochs above (e'b')* do, sampled every DT, with a solid fraction every
    50 tau at the given (1D, 2D) levels (spread 0.08): (time, L, solid times, solid fractions)."""
    time, _, state, dwells = telegraph(duration, rng, SLOW_DWELLS)
    drift = np.zeros(len(time))
    for s, start, length in dwells:
        drift[(time >= start) & (time < start + length)] = rng.uniform(-0.1, 0.1) if s == 1 else 0.0
    L = np.where(state == 1, 0.25 + drift + 0.07 * ar1(len(time), 3.0, rng),
                 np.abs(0.03 + 0.02 * ar1(len(time), 3.0, rng)))
    solid_time = time[::200]
    solid = np.clip(np.where(state[::200] == 0, solid_levels[0], solid_levels[1])
                    + 0.08 * rng.normal(size=len(solid_time)), 0.0, 1.0)
    return time, L, solid_time, solid


def test_the_solid_fraction_tells_two_states_whose_L_drifts():
    """L_net alone fails persistence (each 2D dwell has its own level); a solid fraction that differs
    between the states (0.3 against 0.05) shows them, on blocks of its own spacing."""
    time, L, solid_time, solid = two_signals(1.5e5, np.random.default_rng(4), (0.3, 0.05))
    alone = ts.fit_two_states(time, L)
    both = ts.fit_two_states(time, L, solid=(solid_time, solid))
    assert not alone.switching and "correlation times" in alone.reason
    assert both.switching and both.block_time == pytest.approx(50.0) and both.solid_separation > 2
    assert ts.state_means(both.block_start, both.states, solid_time, solid) == pytest.approx((0.3, 0.05), abs=0.03)
    assert both.mean_dwell_low_interval[0] < SLOW_DWELLS[0] < both.mean_dwell_low_interval[1]
    assert both.mean_dwell_high_interval[0] < SLOW_DWELLS[1] < both.mean_dwell_high_interval[1]


def test_a_solid_fraction_the_same_in_both_states_adds_no_evidence():
    time, L, solid_time, solid = two_signals(1.5e5, np.random.default_rng(5), (0.15, 0.15))
    both = ts.fit_two_states(time, L, solid=(solid_time, solid))
    assert not both.switching and both.solid_separation < 1
