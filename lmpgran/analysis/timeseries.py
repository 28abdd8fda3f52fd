"""Statistics of correlated time series: transients, steady means, autocorrelation, block bootstrap."""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from lmpgran.errors import ParameterError

#: batch size of the MSER-5 rule (White 1997; the size recommended by Spratt 1998)
MSER_BATCH = 5
#: fewest blocks a batch-means error is computed from
MIN_BLOCKS = 8
#: Sokal's window constant c of the integrated autocorrelation time (M >= c tau_int)
SOKAL_WINDOW = 5.0
#: separation of thinned samples [integrated autocorrelation times]
THINNING_FACTOR = 2.0
#: length of the bootstrap blocks [integrated autocorrelation times]
BLOCK_FACTOR = 5.0


def mser_truncation(values: np.ndarray, batch: int = MSER_BATCH) -> int:
    """Index where the initial transient ends, by the MSER-``batch`` rule.

    The series is cut into batches of ``batch`` samples; the truncation d (in batches) minimises
    the squared standard error of the remaining batch means, ``sum_(i>=d) (m_i - mean_d)^2 / (n-d)^2``,
    over the first half of the batches only, so that at least half of the series is always kept.
    """
    x = np.asarray(values, dtype=float)
    n_batches = len(x) // batch
    if n_batches < 4:
        return 0
    means = x[: n_batches * batch].reshape(n_batches, batch).mean(axis=1)
    tail = means[::-1]
    counts = np.arange(1, n_batches + 1)
    tail_mean = np.cumsum(tail) / counts
    tail_sq = np.cumsum(tail * tail) / counts
    sse = (tail_sq - tail_mean ** 2) * counts          # sum of squared deviations of the last k means
    mser = (sse / counts ** 2)[::-1]                   # index d: batches d..n-1 kept
    half = n_batches // 2
    return int(np.argmin(mser[: half + 1])) * batch


@dataclass(frozen=True)
class SteadyMean:
    """Mean of a series after its transient, with a batch-means standard error."""

    mean: float
    error: float          # standard error of the mean, same unit as the series
    truncation: int       # samples dropped as transient
    n_used: int           # samples averaged
    block_size: int       # samples per block of the error estimate
    halves_agree: bool    # the two halves of the kept part agree within 3 combined errors


def batch_means_error(values: np.ndarray, min_blocks: int = MIN_BLOCKS) -> tuple[float, int]:
    """Standard error of the mean of a correlated series, and the block size that gave it.

    Blocks are doubled in size while at least ``min_blocks`` remain; the error grows with the
    block size until blocks are longer than the correlation time, so the largest estimate over
    the block sizes tried is returned (a conservative reading of the Flyvbjerg-Petersen plateau).
    """
    x = np.asarray(values, dtype=float)
    best, best_size, size = 0.0, 1, 1
    while len(x) // size >= min_blocks:
        n_blocks = len(x) // size
        blocks = x[: n_blocks * size].reshape(n_blocks, size).mean(axis=1)
        error = blocks.std(ddof=1) / np.sqrt(n_blocks)
        if error >= best:
            best, best_size = float(error), size
        size *= 2
    return best, best_size


def steady_mean(values: np.ndarray, min_truncation: int = 0) -> SteadyMean:
    """Steady-state mean of ``values``: MSER-5 truncation (at least ``min_truncation``), batch-means error."""
    x = np.asarray(values, dtype=float)
    cut = max(min_truncation, mser_truncation(x))
    kept = x[cut:]
    if len(kept) < 2 * MIN_BLOCKS:
        raise ValueError(f"only {len(kept)} samples after a transient of {cut}: run longer")
    error, block = batch_means_error(kept)
    return SteadyMean(float(kept.mean()), error, cut, len(kept), block, halves_agree(kept))


def halves_agree(values: np.ndarray) -> bool:
    """Whether the means of the two halves of ``values`` agree within 3 combined batch-means errors."""
    first, second = np.array_split(np.asarray(values, dtype=float), 2)
    e1, e2 = batch_means_error(first)[0], batch_means_error(second)[0]
    return bool(abs(first.mean() - second.mean()) <= 3.0 * np.hypot(e1, e2))


def drifts(values: np.ndarray, tolerance: float) -> bool:
    """Whether ``values`` drift: the means of their two halves differ by more than ``tolerance`` (a
    fraction) of the later half's.

    A relative test, not one in standard errors (:func:`halves_agree`): it is meant for a level that
    settles (a bed's height coming down from where its lattice start threw it), against which slow
    fluctuations of a settled series, whose errors a short window underestimates, must not count."""
    first, second = np.array_split(np.asarray(values, dtype=float), 2)
    return bool(abs(first.mean() - second.mean()) > tolerance * abs(second.mean()))


def integrated_autocorrelation_time(series, window: float = SOKAL_WINDOW) -> float:
    """tau_int = 1 + 2 sum_{t=1}^{M} rho(t), with Sokal's window: the first M >= window * tau_int(M).

    Parameters
    ----------
    series : array_like
        Equally spaced samples, shape (n,), n >= 2.
    window : float
        Sokal's c [-]; 5 suits a roughly exponential decay.

    Returns
    -------
    float
        tau_int [samples], at least 1; the variance of the mean of n samples is var * tau_int / n.
        A series too short for the window gives its last partial sum (an underestimate).
    """
    rho = autocorrelation(series)
    if not np.isfinite(rho[0]):
        return 1.0
    n = len(rho)
    tau = 1.0 + 2.0 * np.cumsum(rho[1:])
    reached = np.flatnonzero(np.arange(1, n) >= window * tau)
    return float(max(tau[reached[0]] if len(reached) else tau[-1], 1.0))


def autocorrelation(series) -> np.ndarray:
    """rho(t) = sum_i x_i x_{i+t} / sum_i x_i^2 of the series less its mean, t = 0 .. n - 1 [samples]
    (the biased estimator, by FFT); all NaN for a constant series."""
    x = np.asarray(series, dtype=np.float64)
    if x.ndim != 1 or len(x) < 2:
        raise ParameterError("series", f"shape {x.shape}", "a 1D series of >= 2 samples")
    x = x - x.mean()
    n = len(x)
    power = float(np.dot(x, x))
    if power == 0.0:
        return np.full(n, math.nan)
    spectrum = np.fft.rfft(x, 2 * n)
    return np.fft.irfft(np.abs(spectrum) ** 2, 2 * n)[:n] / power


def dominant_period(series, step: float) -> tuple[float, float, float]:
    """(period, rho there, its standard error) of a series' strongest recurrence: the lag of the highest
    autocorrelation in its first positive lobe after the first zero crossing, within the first half
    of the series.  ``step`` is the sample spacing and the unit of the period [e.g. tau].  The error
    is Bartlett's, sqrt((1 + 2 sum_{j<k} rho_j^2) / n) at lag k, the one of the usual autocorrelation
    bands: rho several errors above it marks an oscillation (a sine under white noise of the same
    variance as its own: 0.5), red noise's lobes are of the order of one error.  All NaN when the
    autocorrelation does not come back above zero."""
    rho = autocorrelation(series)[: len(series) // 2]
    none = (math.nan, math.nan, math.nan)
    below = np.flatnonzero(rho < 0)
    if not len(below):
        return none
    again = np.flatnonzero(rho[below[0]:] > 0)
    if not len(again):
        return none
    start = below[0] + again[0]
    end = np.flatnonzero(rho[start:] < 0)
    lobe = rho[start:start + end[0]] if len(end) else rho[start:]
    peak = start + int(np.argmax(lobe))
    error = math.sqrt((1.0 + 2.0 * float(np.sum(rho[1:peak] ** 2))) / len(series))
    return float(peak * step), float(rho[peak]), error


def pooled_autocorrelation_time(segments, window: float = SOKAL_WINDOW) -> float:
    """tau_int of fluctuations seen only in pieces: the autocorrelation at each lag summed over the pairs
    of samples inside one segment (each segment's values are deviations from a known level, not
    re-centred), then windowed as :func:`integrated_autocorrelation_time` [samples], at least 1."""
    pieces = [np.asarray(x, dtype=np.float64) for x in segments if len(x) >= 2]
    if not pieces:
        return 1.0
    longest = max(len(x) for x in pieces)
    covariance = np.zeros(longest)
    for x in pieces:
        spectrum = np.fft.rfft(x, 2 * len(x))
        covariance[: len(x)] += np.fft.irfft(np.abs(spectrum) ** 2)[: len(x)]
    if covariance[0] == 0.0:
        return 1.0
    tau = 1.0 + 2.0 * np.cumsum(covariance[1:] / covariance[0])
    reached = np.flatnonzero(np.arange(1, longest) >= window * tau)
    return float(max(tau[reached[0]] if len(reached) else tau[-1], 1.0))


def thinning_stride(series, factor: float = THINNING_FACTOR) -> int:
    """Stride ceil(factor * tau_int) [samples] that leaves nearly independent samples."""
    return max(1, int(math.ceil(factor * integrated_autocorrelation_time(series))))


def thin(series, factor: float = THINNING_FACTOR) -> tuple[np.ndarray, int]:
    """Every ``thinning_stride``-th sample of ``series`` and that stride [samples]."""
    x = np.asarray(series, dtype=np.float64)
    stride = thinning_stride(x, factor)
    return x[::stride], stride


def block_length(tau_int: float, factor: float = BLOCK_FACTOR) -> int:
    """Bootstrap block length ceil(factor * tau_int) [samples]."""
    return max(1, int(math.ceil(factor * tau_int)))


def moving_block_starts(n: int, block: int, n_replicates: int, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Start indices of the blocks of each moving-block bootstrap replicate (Kuensch 1989).

    A replicate is ``max(1, round(n / block))`` blocks ``[s, s + block)`` with s uniform
    in ``[0, n - block]``, so about n samples with the series' correlations kept within blocks.
    """
    n_blocks = max(1, round(n / block))
    for _ in range(n_replicates):
        yield rng.integers(0, n - block + 1, size=n_blocks)


def block_indices(starts: np.ndarray, block: int) -> np.ndarray:
    """Sample indices of a replicate made of the blocks starting at ``starts``."""
    return (starts[:, None] + np.arange(block)).ravel()


def bootstrap_ready(n: int, block: int, n_bootstrap: int, what: str) -> bool:
    """True if ``n`` samples hold at least two blocks; warn (and give NaN errors) otherwise."""
    if n_bootstrap == 0:
        return False
    if n < 2 * block:
        warnings.warn(f"{what}: {n} samples hold fewer than two bootstrap blocks of {block}; "
                      "errors and intervals are NaN (run longer)", stacklevel=3)
        return False
    return True


def percentile_interval(values: np.ndarray, confidence: float) -> tuple[float, float]:
    """Central ``confidence`` percentile interval of the finite ``values`` (NaNs if none)."""
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    if len(finite) == 0:
        return (math.nan, math.nan)
    tail = 50.0 * (1.0 - confidence)
    lo, hi = np.percentile(finite, [tail, 100.0 - tail])
    return (float(lo), float(hi))
