"""Two coexisting states of a run, from a two-state hidden Markov model of L_net(t).

The series is averaged over blocks, standardised, and fitted by a two-state Gaussian hidden Markov
model (hmmlearn's ``GaussianHMM``, EM from a k-means start, a fixed seed so that a fit is
reproducible); the most likely state path (Viterbi) cuts the series into dwells.  The state with
the lower mean of L_net is the low (1D) state.  Blocks are as short as :data:`MAX_BLOCKS` allows;
where the run's solid fraction is measured it is the model's second signal (on blocks of its
sample spacing), which cuts the series into far fewer and longer dwells than L_net alone, whose
short excursions the model otherwise counts as dwells.

The run **switches between two states** (is *bistable*: docs/model.md, "Two states") when

1. the two states are separated: Ashman's D = sqrt(2) |mu_1 - mu_0| / sqrt(s_0^2 + s_1^2) of the
   blocks in each state is at least :data:`MIN_SEPARATION` (D > 2 is the usual criterion of a
   mixture of two normals that separates cleanly; Ashman, Bird & Zepf 1994);
2. each state holds at least ``min_dwells`` complete dwells (the first and the last dwell are cut
   by the ends of the series and are not counted);
3. the states are more than a cut through one fluctuating state, which a two-state model makes of
   any slowly fluctuating series: either they differ in structure as well, Ashman's D of the solid
   fraction between them at least :data:`MIN_SEPARATION` (where it is the second signal: the
   paper's 1D state carries the solid block, its 2D state does not), or they persist, each state's
   mean dwell at least :data:`DWELL_FACTOR` times the integrated autocorrelation time of L_net's
   deviations from the level of the state it is in, counted over pairs of samples inside one dwell
   (a single fluctuating state's "dwells" last about one correlation time, and a dwell whose own
   level is off its state's counts as slow fluctuation).  L_net alone is strict: in the runs
   above (e'b')* the 2D epochs' L_net drifts within an epoch, so persistence fails where the solid
   fraction shows the two states plainly (docs/results.md §16).

Units: L [d^2/tau]; times as the ``time`` given (tau or steps); rates per unit of time.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from scipy import stats

from lmpgran.analysis.base import Results, check_setting
from lmpgran.analysis.timeseries import pooled_autocorrelation_time
from lmpgran.optional import require

#: most blocks the model is fitted to (blocks of one sample or more)
MAX_BLOCKS = 5000
#: least Ashman's D between the two states
MIN_SEPARATION = 2.0
#: least mean dwell of each state, in autocorrelation times of the fluctuations within the states
DWELL_FACTOR = 10.0
#: complete dwells each state needs by default
MIN_DWELLS = 5
#: confidence level of the intervals [-]
CONFIDENCE = 0.95
#: seed of the model's k-means start and of the bootstrap of dwell means
SEED = 0
#: bootstrap resamples of the dwell means and the occupancy
N_RESAMPLES = 2000


def check_min_dwells(min_dwells) -> None:
    """Validate the fewest complete dwells per state."""
    check_setting("min_dwells", min_dwells, "a whole number >= 1",
                  lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1)


def block_means(time: np.ndarray, values: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(start times, means) of the blocks of ``size`` samples of ``values``; a tail shorter than a block
    is dropped."""
    n = len(values) // size
    return time[: n * size: size], values[: n * size].reshape(n, size).mean(axis=1)


def _fit(time: np.ndarray, L: np.ndarray, size: int, solid) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(block starts, block signals (L's block means, and with ``solid`` = (times, values) the solid
    fraction at each block's centre: the model's second signal), state path, integrated
    autocorrelation time of L's deviations from its state's level [samples]) of the model on blocks
    of ``size`` samples."""
    start, means = block_means(time, L, size)
    signals = means.reshape(-1, 1)
    if solid is not None:
        centre = start + 0.5 * size * (time[1] - time[0])
        signals = np.column_stack([means, np.interp(centre, *solid)])
    states = viterbi_states(signals) if len(means) >= 4 else np.zeros(len(means), dtype=int)
    level = np.array([means[states == s].mean() if np.any(states == s) else math.nan for s in (0, 1)])
    per_sample = np.repeat(states, size)
    deviation = L[: len(per_sample)] - level[per_sample]
    cuts = np.flatnonzero(np.diff(per_sample)) + 1
    within = pooled_autocorrelation_time(np.split(deviation, cuts)) if deviation.std() > 0 else math.nan
    return start, signals, states, within


def viterbi_states(signals: np.ndarray) -> np.ndarray:
    """The most likely path of a two-state Gaussian HMM fitted to ``signals`` (n blocks, k signals, each
    standardised); state 0 has the lower mean of the first signal."""
    hmm = require("hmmlearn.hmm", extra="analysis")
    spread = signals.std(axis=0)
    x = (signals - signals.mean(axis=0)) / np.where(spread > 0, spread, 1.0)
    model = hmm.GaussianHMM(n_components=2, covariance_type="diag", n_iter=200, tol=1e-4, random_state=SEED)
    monitor = logging.getLogger("hmmlearn.base")
    level = monitor.level
    monitor.setLevel(logging.ERROR)     # EM's last steps may lose ~1e-7 of log-likelihood to rounding: not news
    try:
        model.fit(x)
    finally:
        monitor.setLevel(level)
    path = model.predict(x)
    return path if model.means_[0, 0] <= model.means_[1, 0] else 1 - path


def dwell_times(time: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Complete dwell times in state 0 and in state 1 [unit of ``time``] of a state path.

    A dwell runs from the first sample of a state to the first sample of the next state;
    the first and the last (cut by the ends of the series) are dropped.
    """
    starts = np.flatnonzero(np.diff(state) != 0) + 1
    durations = np.diff(time[starts])
    kinds = state[starts[:-1]]
    return durations[kinds == 0], durations[kinds == 1]


def ashman_d(a: np.ndarray, b: np.ndarray) -> float:
    """Ashman's D of two samples [-]; NaN when either has fewer than two values."""
    if min(len(a), len(b)) < 2:
        return math.nan
    spread = math.sqrt(a.var(ddof=1) + b.var(ddof=1))
    if spread == 0:
        return math.inf if a.mean() != b.mean() else 0.0
    return math.sqrt(2.0) * abs(b.mean() - a.mean()) / spread


def mean_interval(values: np.ndarray) -> tuple[float, float]:
    """Bootstrap (BCa) interval at :data:`CONFIDENCE` of the mean of ``values``; NaNs below 3 values."""
    if len(values) < 3 or np.ptp(values) == 0:
        return math.nan, math.nan
    found = stats.bootstrap((values,), np.mean, confidence_level=CONFIDENCE, n_resamples=N_RESAMPLES,
                            random_state=SEED, method="BCa")
    return float(found.confidence_interval.low), float(found.confidence_interval.high)


def occupancy_interval(low: np.ndarray, high: np.ndarray) -> tuple[float, float]:
    """Bootstrap (percentile) interval at :data:`CONFIDENCE` of the low state's share of time,
    sum(low) / (sum(low) + sum(high)), resampling the dwells of each state; NaNs below 3 of each."""
    if min(len(low), len(high)) < 3:
        return math.nan, math.nan
    found = stats.bootstrap((low, high), lambda a, b, axis=-1: a.mean(axis) * len(low) /
                            (a.mean(axis) * len(low) + b.mean(axis) * len(high)),
                            confidence_level=CONFIDENCE, n_resamples=N_RESAMPLES, random_state=SEED,
                            method="percentile", paired=False)
    return float(found.confidence_interval.low), float(found.confidence_interval.high)


def rate_interval(count: int, duration: float) -> tuple[float, float]:
    """Exact (Garwood) interval at :data:`CONFIDENCE` of a Poisson rate: ``count`` events in ``duration``."""
    alpha = 1.0 - CONFIDENCE
    low = stats.chi2.ppf(alpha / 2, 2 * count) / 2 if count > 0 else 0.0
    high = stats.chi2.ppf(1 - alpha / 2, 2 * count + 2) / 2
    return float(low / duration), float(high / duration)


def fit_two_states(time, L, *, min_dwells: int = MIN_DWELLS, solid=None) -> Results:
    """The two-state model of L(t) and whether the run switches between two states (module notes).

    Parameters
    ----------
    time : array_like
        Times of the samples, equally spaced [any unit: dwell times and rates come in it].
    L : array_like
        L_net at those times [d^2/tau].
    min_dwells : int
        Fewest complete dwells in each state of a switching run [-].
    solid : tuple of array_like, optional
        (times, solid fractions) of the run's structure samples, ascending in time: the model's second
        signal (the 1D state carries the solid block), its blocks then no shorter than the samples'
        median spacing (and at most a quarter of the series); criterion 3 may rest on it.

    Returns
    -------
    Results
        ``switching`` (bool: criteria 1-3 of the module notes hold) and ``reason`` (which fails, or
        ""); ``block`` [samples] and ``block_time`` of the fit, ``block_start``, ``states``
        (per block: 0 low, 1 high); ``level`` (mean L of each state) [d^2/tau], ``separation`` (Ashman's D);
        ``dwell_low``, ``dwell_high`` (complete dwells), ``mean_dwell_low``, ``mean_dwell_high``
        and their ``..._interval`` (95 %); ``occupancy_low`` (share of the blocks in the low state)
        and ``occupancy_low_interval`` (from the complete dwells); ``switches`` (state changes),
        ``switching_rate`` (per unit of time) and its ``switching_rate_interval``;
        ``within_correlation_time`` (of the fluctuations about the states' levels);
        ``solid_separation`` (Ashman's D of the solid fraction between the states; NaN without it).
    """
    check_min_dwells(min_dwells)
    time = np.asarray(time, dtype=np.float64).reshape(-1)
    L = np.asarray(L, dtype=np.float64).reshape(-1)
    step = float(time[1] - time[0]) if len(time) > 1 else math.nan
    size = max(1, math.ceil(len(L) / MAX_BLOCKS))
    if solid is not None:
        solid = tuple(np.asarray(v, dtype=np.float64).reshape(-1) for v in solid)
        if len(solid[0]) >= 2 and len(time) > 1:
            size = min(max(size, int(round(float(np.median(np.diff(solid[0]))) / step))), max(1, len(L) // 4))
        else:
            solid = None
    start, signals, r_states, within = _fit(time, L, size, solid)
    means = signals[:, 0]
    r = Results(block=size, block_time=size * step, block_start=start, states=r_states)
    groups = [means[r.states == s] for s in (0, 1)]
    r.level = tuple(float(g.mean()) if len(g) else math.nan for g in groups)
    r.separation = ashman_d(*groups)
    r.solid_separation = (ashman_d(*(signals[r.states == s, 1] for s in (0, 1))) if signals.shape[1] > 1
                          else math.nan)
    r.dwell_low, r.dwell_high = dwell_times(start, r.states)
    r.mean_dwell_low, r.mean_dwell_high = (float(d.mean()) if len(d) else math.nan for d in (r.dwell_low, r.dwell_high))
    r.mean_dwell_low_interval, r.mean_dwell_high_interval = mean_interval(r.dwell_low), mean_interval(r.dwell_high)
    r.occupancy_low = float(np.mean(r.states == 0)) if len(r.states) else math.nan
    r.occupancy_low_interval = occupancy_interval(r.dwell_low, r.dwell_high)
    r.switches = int(np.count_nonzero(np.diff(r.states)))
    duration = float(start[-1] - start[0]) + r.block_time if len(start) > 1 else math.nan
    r.switching_rate = r.switches / duration if duration > 0 else math.nan
    r.switching_rate_interval = rate_interval(r.switches, duration) if duration > 0 else (math.nan, math.nan)
    r.within_correlation_time = within * step
    r.switching, r.reason = _criteria(r, min_dwells)
    return r


def _criteria(r: Results, min_dwells: int) -> tuple[bool, str]:
    """(criteria 1-3 of the module notes hold, the first that fails or "")."""
    if not r.separation >= MIN_SEPARATION:
        return False, f"the two states overlap (Ashman's D = {r.separation:.3g} < {MIN_SEPARATION:g})"
    dwells = (len(r.dwell_low), len(r.dwell_high))
    if min(dwells) < min_dwells:
        return False, f"{dwells[0]} and {dwells[1]} complete dwells in the two states (< {min_dwells} in a state)"
    if r.solid_separation >= MIN_SEPARATION:
        return True, ""
    least = DWELL_FACTOR * max(r.within_correlation_time, r.block_time)
    if min(r.mean_dwell_low, r.mean_dwell_high) < least:
        solid = ("" if math.isnan(r.solid_separation) else
                 f", and the states overlap in the solid fraction (Ashman's D = {r.solid_separation:.3g})")
        return False, (f"dwells of {min(r.mean_dwell_low, r.mean_dwell_high):.3g} on average, shorter than "
                       f"{DWELL_FACTOR:g} correlation times of the fluctuations ({least:.3g}){solid}")
    return True, ""


def state_of_samples(state_times: np.ndarray, states: np.ndarray, time) -> np.ndarray:
    """The state (0 low, 1 high) of the block each time falls in; -1 before the first block or without one."""
    time = np.asarray(time, dtype=float)
    if len(states) == 0:
        return np.full(len(time), -1)
    index = np.clip(np.searchsorted(state_times, time, side="right") - 1, 0, len(states) - 1)
    return np.where(time >= state_times[0], states[index], -1)


def state_means(state_times: np.ndarray, states: np.ndarray, time, values) -> tuple[float, float]:
    """Mean of ``values`` (sampled at ``time``) over the samples that fall in the low and in the high
    state of the block path ``states`` starting at ``state_times`` [unit of ``values``]."""
    which = state_of_samples(state_times, states, time)
    values = np.asarray(values, dtype=float)
    return tuple(float(values[which == s].mean()) if np.any(which == s) else math.nan for s in (0, 1))
