"""Statistics of correlated time series: transients, steady means and their errors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: batch size of the MSER-5 rule (White 1997; the size recommended by Spratt 1998)
MSER_BATCH = 5
#: fewest blocks a batch-means error is computed from
MIN_BLOCKS = 8


def mser_truncation(values: np.ndarray, batch: int = MSER_BATCH) -> int:
    """Index where the initial transient ends, by the MSER-``batch`` rule.

    The series is cut into batches of ``batch`` samples; the truncation d (in batches) minimises
    the squared standard error of the remaining batch means, ``sum_(i>=d) (m_i - mean_d)^2 / (n-d)^2``,
    over the first half of the batches (a minimum in the second half means no steady state was
    reached and is reported as the half-way point).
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
    first, second = np.array_split(kept, 2)
    e1, e2 = batch_means_error(first)[0], batch_means_error(second)[0]
    agree = abs(first.mean() - second.mean()) <= 3.0 * np.hypot(e1, e2)
    return SteadyMean(float(kept.mean()), error, cut, len(kept), block, bool(agree))
