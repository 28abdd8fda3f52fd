"""Tests of lmpgran.analysis.dimension_state on synthetic L(t) whose state is known.

The telegraph signal switches between a 1D state (L = |N(0, 0.1)|) and a 2D state
(L = N(1, 0.1)) with geometric dwell times of means T_low and T_high samples (a geometric law
of parameter p has mean 1/p), long against the blocks of the two-state model.
"""

import numpy as np
import pandas as pd
import pytest

from lmpgran.analysis import dimension_state as ds
from lmpgran.analysis.two_state import fit_two_states
from lmpgran.errors import ParameterError
from lmpgran.io.dumps import Frame

INTERVAL = 0.05          # sample interval [tau]
T_LOW, T_HIGH = 3000, 2000  # mean dwell times [samples]


def series(L):
    """A run's series holding L in the column of the default definition, |sum x v_y|/N (L_net)."""
    return pd.DataFrame({"time": INTERVAL * np.arange(len(L)), "L_net": L})


def telegraph(n, rng):
    """L(t) starting in the low state, and the dwell times in order (low, high, low, ...) [samples]."""
    state, dwells, i, s = np.empty(n, dtype=int), [], 0, 0
    while i < n:
        d = int(rng.geometric(1.0 / (T_LOW, T_HIGH)[s]))
        state[i:i + d] = s
        dwells.append(min(d, n - i))
        i, s = i + d, 1 - s
    L = np.where(state == 0, np.abs(rng.normal(0.0, 0.1, n)), rng.normal(1.0, 0.1, n))
    return L, dwells


def test_telegraph_signal_is_bistable_by_the_two_state_model():
    L, dwells = telegraph(400_000, np.random.default_rng(11))
    r = ds.DimensionState(series(L)).run().results
    assert r.state == "bistable" and r.two_state.switching
    assert r.n_modes == 2
    assert r.modes[0] == 0.0                                        # the 1D state's |N(0, 0.1)| peaks at 0
    assert r.modes[1] == pytest.approx(1.0, abs=r.density.bandwidth)
    # the analysis's model is the two-state fit of the same series
    alone = fit_two_states(INTERVAL * np.arange(len(L)), L)
    np.testing.assert_array_equal(r.two_state.states, alone.states)
    # every complete dwell is found but those shorter than two blocks (80 samples), each of which merges
    # its neighbours into one; the found mean dwells are the constructed ones within 15 %
    complete = INTERVAL * np.array(dwells[1:-1])
    short = int(np.sum(complete < 2 * r.two_state.block_time))
    found = len(r.two_state.dwell_high) + len(r.two_state.dwell_low)
    assert len(complete) - 2 * short - 2 <= found <= len(complete) + 2
    assert r.two_state.mean_dwell_high == pytest.approx(complete[0::2].mean(), rel=0.15)
    assert r.two_state.mean_dwell_low == pytest.approx(complete[1::2].mean(), rel=0.15)


def test_half_normal_is_one_dimensional_and_unimodal():
    r = ds.DimensionState(series(np.abs(np.random.default_rng(12).normal(0.0, 0.5, 20_000)))).run().results
    assert r.state == "1D" and not r.two_state.switching
    assert r.n_modes == 1 and r.main_mode == 0.0


def test_convecting_state_is_two_dimensional():
    r = ds.DimensionState(series(np.abs(np.random.default_rng(13).normal(1.0, 0.2, 20_000)))).run().results
    assert r.state == "2D" and not r.two_state.switching
    assert r.main_mode == pytest.approx(1.0, abs=r.density.bandwidth)


def test_frames_are_accepted():
    rng = np.random.default_rng(14)
    frames = []
    for i in range(200):
        x = rng.uniform(-4, 4, 30)
        positions = np.column_stack([x, rng.uniform(0, 20, 30)])
        velocities = np.column_stack([np.zeros(30), rng.normal(0, 1, 30)])
        frames.append(Frame(step=i, ids=np.arange(1, 31), positions=positions, velocities=velocities,
                            box=np.array([[-4.5, 4.5], [0.0, 20.0]])))
    r = ds.DimensionState(frames, time_step=0.01).run().results
    assert r.time_unit == "tau" and len(r.L) == 200
    assert r.state in ds.STATES


def test_bad_settings_are_named():
    L = np.abs(np.random.default_rng(15).normal(size=100))
    with pytest.raises(ParameterError, match=r"'min_dwells' = 0 .*a whole number >= 1"):
        ds.DimensionState(series(L), min_dwells=0)
    with pytest.raises(ParameterError, match=r"'min_prominence'"):
        ds.DimensionState(series(L), min_prominence=-1)


def test_classify_state_on_arrays_is_the_analysis():
    L = np.abs(np.random.default_rng(16).normal(0.0, 0.5, 20_000))
    time = INTERVAL * np.arange(len(L))
    r = ds.classify_state(time, L)
    alone = ds.DimensionState(series(L)).run().results
    assert r.state == alone.state == "1D" and r.tau_int == alone.tau_int
    assert r.two_state.reason == alone.two_state.reason != ""
    with pytest.raises(ParameterError, match=r"'time' = '3 values' .*one per sample of L \(20000\)"):
        ds.classify_state(time[:3], L)
