"""The stopping rule on synthetic series whose state is known by construction."""

import numpy as np
import pytest

from lmpgran.campaign.stopping import UNDECIDED, StoppingRule, judge, settled_start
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


def settling_bed(duration, settled_at, rng, high=300.0, low=60.0):
    """CM_y [d] of a bed that floats at ``high`` until ``settled_at`` [tau], then sits at ``low``, with
    AR(1) noise of 2 d and 20 tau (the bed's rise and slow fall where the block forms, as a step)."""
    n = int(duration / DT)
    time = np.arange(n) * DT
    return time, np.where(time < settled_at, high, low) + 2.0 * ar1(n, 20.0, rng)


def test_the_window_starts_where_the_bed_has_settled():
    """A bed calibrated for CM_y = 60 d that settles there at 5000 tau: the window starts at the first
    point of the rule's grid (transient_time + k min_time / 4 = 1000 + 500 k) at or after 5000, by
    construction (from 4500 on, its first half still holds the floating bed: 53-88 % above the second);
    a shorter fall in a longer run: where its first min_time / 4 has settled too;
    settled from 0: at transient_time; still falling at the end, settled too recently, or floating
    steadily at three times the calibrated height: no start."""
    rng = np.random.default_rng(7)
    rule = StoppingRule(transient_time=1000.0, min_time=2000.0)
    time, cm = settling_bed(9000.0, 5000.0, rng)
    assert settled_start(time, cm, rule, 60.0) == 5000.0
    time, cm = settling_bed(9000.0, 4800.0, rng)
    assert settled_start(time, cm, rule, 60.0) == 5000.0
    time, steady = settling_bed(9000.0, 0.0, rng)
    assert settled_start(time, steady, rule, 60.0) == 1000.0
    falling = 300.0 - 0.03 * time + 2.0 * ar1(len(time), 20.0, rng)      # 300 to 30 d over the run
    assert settled_start(time, falling, rule, 60.0) is None
    _, floating = settling_bed(9000.0, 0.0, rng, low=180.0)
    assert settled_start(time, floating, rule, 60.0) is None
    assert settled_start(time, floating, rule, 180.0) == 1000.0
    assert settled_start(time, floating, rule) == 1000.0           # no target: drift alone
    # the last of the fall (146 d to 2500 tau) early in a long run: from 2000 the window averages
    # 65 d and its halves lie 16 % apart, but its first 500 tau float at 2.4 x 60 d: from 2500
    time, cm = settling_bed(11000.0, 2500.0, rng, high=146.0)
    assert settled_start(time, cm, rule, 60.0) == 2500.0
    time, cm = settling_bed(6500.0, 5000.0, rng)                           # settled, but only 1500 tau ago
    assert settled_start(time, cm, rule, 60.0) is None
    with pytest.raises(ParameterError, match="cm_y"):
        settled_start(time, cm[:-1], rule, 60.0)
    with pytest.raises(ParameterError, match="target_cm"):
        settled_start(time, cm, rule, 0.0)


def test_a_run_is_judged_on_its_settled_window_not_on_its_transient():
    """L_net of a 2D pipe while the bed floats (to 5000 tau), of a 1D one once it has settled: judged
    from transient_time the window is neither (its halves differ); judged from where the bed has
    settled it is 1D, its window starting at 5000 tau.  While the bed has not settled nothing is
    decided, whatever L_net says."""
    rng = np.random.default_rng(8)
    rule = StoppingRule(transient_time=1000.0, min_time=2000.0)
    time, cm = settling_bed(9000.0, 5000.0, rng)
    _, floating = series(9000.0, rng, level=5.0)
    _, settled = series(9000.0, rng)
    L = np.where(time < 5000.0, floating, settled)
    fixed = judge(time, L, rule)
    assert not fixed.decided and fixed.window_start == 1000.0
    verdict = judge(time, L, rule, cm_y=cm, target_cm=60.0)
    assert (verdict.state, verdict.decided, verdict.window_start) == ("1D", True, 5000.0)
    assert verdict.window == pytest.approx(4000.0 - DT)
    falling = 300.0 - 0.03 * time + 2.0 * ar1(len(time), 20.0, rng)
    unsettled = judge(time, settled, rule, cm_y=falling, target_cm=60.0)
    assert (unsettled.state, unsettled.decided) == (UNDECIDED, False) and "has not settled" in unsettled.reason
    with pytest.raises(ParameterError, match="target_cm"):
        judge(time, L, rule, target_cm=60.0)
