"""The stopping rule on synthetic series whose state is known by construction."""

import numpy as np
import pytest

from lmpgran.campaign.stopping import UNDECIDED, StoppingRule, judge
from lmpgran.errors import ParameterError

DT = 0.25           # sample interval [tau], as the paper-size presets


def ar1(n, correlation_time, rng):
    """Unit-variance AR(1) noise with the given correlation time [tau]."""
    phi = np.exp(-DT / correlation_time)
    noise = rng.normal(size=n) * np.sqrt(1 - phi ** 2)
    x = np.empty(n)
    x[0] = rng.normal()
    for i in range(1, n):
        x[i] = phi * x[i - 1] + noise[i]
    return x


def series(duration, rng, level=0.0, spread=1.0):
    """|level + spread AR(1)|: a 1D pipe (level 0: P(L) peaks at 0) or a 2D one (level >> spread)."""
    n = int(duration / DT)
    return np.arange(n) * DT, np.abs(level + spread * ar1(n, 2.0, rng))


def telegraph(duration, mean_dwell, rng):
    """Switching between the 1D series and a 2D one at level 6, exponential dwells of ``mean_dwell`` [tau]."""
    time, low = series(duration, rng)
    _, high = series(duration, rng, level=6.0)
    state, edges, t, s = np.zeros(len(time), dtype=int), [], 0.0, 0
    while t < duration:
        length = rng.exponential(mean_dwell)
        state[(time >= t) & (time < t + length)] = s
        t, s = t + length, 1 - s
        edges.append(t)
    return time, np.where(state == 1, high, low)


def test_a_1d_and_a_2d_pipe_are_decided_once_the_window_is_min_time_long():
    rng = np.random.default_rng(1)
    rule = StoppingRule(transient_time=500.0, min_time=2000.0)
    t, L = series(3000.0, rng)
    one = judge(t, L, rule)
    assert (one.state, one.decided, one.halves) == ("1D", True, ("1D", "1D"))
    assert one.main_mode == 0.0 and one.window == pytest.approx(2500.0 - DT)
    t, L = series(3000.0, rng, level=5.0)
    two = judge(t, L, rule)
    assert (two.state, two.decided) == ("2D", True)
    assert two.mean_L == pytest.approx(5.0, abs=0.2) and two.mean_L_error < 0.1
    short = judge(t[t < 2400.0], L[t < 2400.0], rule)          # a window of 1900 tau
    assert (short.state, short.decided) == (UNDECIDED, False) and "min_time" in short.reason


def test_a_bistable_pipe_waits_for_min_dwells_complete_dwells_in_each_state():
    """Dwells of mean 300 tau: after 1200 tau of window only a few are complete, after 12000 tau ~40."""
    rng = np.random.default_rng(2)
    t, L = telegraph(13000.0, 300.0, rng)
    rule = StoppingRule(transient_time=0.0, min_time=1000.0, min_dwells=5)
    early = judge(t[t < 1200.0], L[t < 1200.0], rule)
    late = judge(t, L, rule)
    assert not early.decided and min(early.dwells) < 5
    assert (late.state, late.decided) == ("bistable", True) and min(late.dwells) >= 5
    assert late.mean_dwells[0] == pytest.approx(300.0, rel=0.4) and late.mean_dwells[1] == pytest.approx(300.0, rel=0.4)
    assert 0.3 < late.occupancy_low < 0.7


def test_a_state_that_changes_during_the_run_is_not_decided():
    """1D for the first half of the window, then 2D: the halves disagree, whatever the whole says."""
    rng = np.random.default_rng(3)
    t, low = series(4000.0, rng)
    _, high = series(4000.0, rng, level=6.0)
    L = np.where(t < 2000.0, low, high)
    verdict = judge(t, L, StoppingRule(transient_time=0.0, min_time=1000.0))
    assert not verdict.decided and verdict.state == UNDECIDED
    assert verdict.halves == ("1D", "2D") and "halves" in verdict.reason


def test_a_mean_not_known_to_rel_error_keeps_the_run_going():
    """2D with slow fluctuations (correlation time 200 tau): after 2000 tau <L> is known to ~10 %, not 1 %."""
    rng = np.random.default_rng(4)
    n = int(2500.0 / DT)
    t = np.arange(n) * DT
    L = np.abs(5.0 + 2.0 * ar1(n, 200.0, rng))
    strict = judge(t, L, StoppingRule(transient_time=0.0, min_time=2000.0, rel_error=0.01))
    loose = judge(t, L, StoppingRule(transient_time=0.0, min_time=2000.0, rel_error=0.5))
    assert not strict.decided and "relative error" in strict.reason
    assert strict.mean_L_error > 0.01 * strict.mean_L
    assert loose.decided and loose.state == "2D"


@pytest.mark.parametrize("field, value", [("transient_time", -1.0), ("min_time", 0.0), ("min_dwells", 0),
                                          ("min_dwells", 2.5), ("rel_error", 1.0), ("rel_error", float("nan"))])
def test_bad_rule_settings_are_refused(field, value):
    with pytest.raises(ParameterError, match=field):
        StoppingRule(**{field: value})


def test_the_solid_fraction_of_a_run_decides_a_bistable_pipe_that_L_net_alone_cannot():
    """The two-signal telegraph of test_two_state (dwells of 2000 and 2500 tau, the 2D level drifting
    from dwell to dwell, a solid fraction of 0.3 in the 1D state and 0.05 in the 2D one): over 1.5e5
    tau L_net alone keeps the run going (its dwells fail persistence), with the solid fraction the
    rule decides it bistable; a solid fraction alike in both states leaves it undecided."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analysis"))
    from test_two_state import two_signals

    rule = StoppingRule(transient_time=0.0, min_time=2000.0)
    time, L, solid_time, solid = two_signals(1.5e5, np.random.default_rng(4), (0.3, 0.05))
    L = np.abs(L)                      # L_net is a modulus; the drifting 2D level dips below 0 now and then
    assert judge(time, L, rule).state != "bistable"
    verdict = judge(time, L, rule, solid=(solid_time, solid))
    assert verdict.decided and verdict.state == "bistable" and min(verdict.dwells) >= rule.min_dwells
    time, L, solid_time, solid = two_signals(1.5e5, np.random.default_rng(5), (0.15, 0.15))
    assert judge(time, np.abs(L), rule, solid=(solid_time, solid)).state != "bistable"
