"""a* as a measured quantity: the width where the probability that a pipe is not 1D crosses p.

Every seeded verdict of a line (1D, or 2D / bistable; undecided runs are left out) is one
Bernoulli trial at its width a.  A binomial GLM with the logit link (statsmodels),
logit P(not 1D | a) = beta_0 + beta_1 a, gives a*_p = (logit p - beta_0) / beta_1, and its 95 %
interval by profile likelihood: the a* where 2 (l_max - l_profile(a*)) = chi2_1(0.95), l_profile
maximised over the slope with the crossing held at a* (the model rewritten as
logit P = beta_1 (a - a*) + logit p, a GLM without intercept and with offset logit p; beta_1 >= 0,
not 1D no less likely in wider pipes).

Where the verdicts are separated (every 1D width below every width that is not 1D) the
likelihood has no maximum, only a supremum, l -> 0 as the slope grows with a*_p anywhere in the
bracket (widest 1D width, narrowest width not 1D]: there is no estimate, and the 95 % interval is
the same profile likelihood's against that supremum.  Few trials near the bracket leave it wider
than the bracket: at a*_p on a bracket end the n trials there have probability p (1 - p for 1D
verdicts), so 2 (0 - l_profile) = -2 n log(1 - p) at the 1D end (-2 n log p at the other), and the
interval stops at that end only where this exceeds the chi2 quantile; else it reaches beyond.
Where the fitted slope is not positive (not 1D no likelier at wider pipes) there is no crossing:
no estimate, an open interval.

Units: widths [d].
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from lmpgran.analysis.base import check_setting, is_number
from lmpgran.optional import require

#: the levels reported: the median crossing, and a low level for the paper's "widest width at which
#: the 2D state cannot be observed"
LEVELS = (0.5, 0.1)
#: confidence level of the intervals [-]
CONFIDENCE = 0.95
#: how far beyond the measured widths an interval end is looked for, in units of their span [-]
REACH = 1.0


@dataclass(frozen=True)
class Crossing:
    """a*_p of one line.

    ``estimate`` is NaN and ``separated`` True when the verdicts are separated.  An interval end that
    the profile does not reach within :data:`REACH` spans of the widths is ``-inf`` / ``inf`` (open);
    ``bracket`` is (widest 1D width, narrowest width not 1D), 0 and ``inf`` where there is none.
    """

    level: float                      # p [-]
    estimate: float                   # a*_p [d]
    interval: tuple[float, float]     # 95 % interval [d]
    separated: bool
    trials: int                       # verdicts used
    bracket: tuple[float, float]      # [d]

    def to_json(self) -> dict:
        return {"level": self.level, "estimate": None if math.isnan(self.estimate) else self.estimate,
                "interval": [_finite_or_none(v) for v in self.interval], "separated": self.separated,
                "trials": self.trials, "bracket": [_finite_or_none(v) for v in self.bracket]}


def _finite_or_none(value: float):
    return value if math.isfinite(value) else None


def check_level(level) -> None:
    """Validate a crossing level p."""
    check_setting("level", level, "a probability in (0, 1)", lambda v: is_number(v) and 0 < v < 1)


def separated(widths: np.ndarray, not_1d: np.ndarray) -> bool:
    """Every 1D verdict at a width below every verdict that is not 1D."""
    ones, others = widths[not_1d == 0], widths[not_1d == 1]
    return len(ones) == 0 or len(others) == 0 or ones.max() < others.min()


def _fit(sm, exog: np.ndarray, y: np.ndarray, offset: np.ndarray | None = None):
    """A binomial GLM's fit, quietly (statsmodels warns near separation; the caller checks it)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sm.GLM(y, exog, family=sm.families.Binomial(), offset=offset).fit()


def crossing(widths, not_1d, level: float = 0.5) -> Crossing:
    """a*_p of verdicts ``not_1d`` (1: 2D or bistable, 0: 1D) at ``widths`` [d] (module notes)."""
    check_level(level)
    widths = np.asarray(widths, dtype=float)
    y = np.asarray(not_1d, dtype=float)
    ones, others = widths[y == 0], widths[y == 1]
    bracket = (float(ones.max()) if len(ones) else 0.0, float(others.min()) if len(others) else math.inf)
    if not len(y):
        return Crossing(level, math.nan, (-math.inf, math.inf), True, 0, bracket)
    sm = require("statsmodels.api", extra="analysis")
    logit = math.log(level / (1 - level))
    offset = np.full(len(y), logit)
    quantile = stats.chi2.ppf(CONFIDENCE, 1)

    flat_llf = float(np.sum(y * math.log(level) + (1 - y) * math.log(1 - level)))     # slope 0: every P is p

    def profile_llf(a_star: float) -> float:
        """The log-likelihood maximised over slopes >= 0 with the crossing at a_star: it is concave in the
        slope, so where the free fit's is negative the maximum is at 0."""
        fit = _fit(sm, (widths - a_star).reshape(-1, 1), y, offset)
        return fit.llf if fit.params[0] >= 0 else flat_llf

    span = max(float(np.ptp(widths)), 1.0)
    far = (widths.min() - REACH * span, widths.max() + REACH * span)
    if separated(widths, y):
        # at a bracket end the verdicts there have probability p (1 - p for 1D ones), the rest none
        low = _separated_end(profile_llf, quantile, far[0], bracket[0],
                             -2.0 * np.sum(ones == bracket[0]) * math.log(1 - level)) if len(ones) else -math.inf
        high = _separated_end(profile_llf, quantile, far[1], bracket[1],
                              -2.0 * np.sum(others == bracket[1]) * math.log(level)) if len(others) else math.inf
        return Crossing(level, math.nan, (low, high), True, len(y), bracket)
    full = _fit(sm, sm.add_constant(widths), y)
    beta0, beta1 = full.params
    if not beta1 > 0:
        return Crossing(level, math.nan, (-math.inf, math.inf), False, len(y), bracket)
    estimate = (logit - beta0) / beta1

    def deviance_gap(a_star: float) -> float:
        """2 (l_max - l_profile(a*)) - chi2 quantile: negative inside the interval."""
        return 2.0 * (full.llf - profile_llf(a_star)) - quantile

    ends = []
    for end in far:
        if deviance_gap(end) <= 0:
            ends.append(-math.inf if end < estimate else math.inf)
        else:
            ends.append(optimize.brentq(deviance_gap, *sorted((estimate, end)), xtol=1e-4))
    return Crossing(level, float(estimate), (float(ends[0]), float(ends[1])), False, len(y), bracket)


def _separated_end(profile_llf, quantile: float, far: float, edge: float, edge_deviance: float) -> float:
    """One end of the 95 % interval of separated verdicts [d]: the bracket's ``edge`` where its trials
    alone put it outside (``edge_deviance``, the deviance there, above ``quantile``); else the a* between
    ``far`` and the edge where 2 (0 - l_profile) reaches the quantile, open (+-inf) if not by ``far``."""
    if edge_deviance > quantile:
        return edge
    if -2.0 * profile_llf(far) <= quantile:
        return -math.inf if far < edge else math.inf

    def deviance_gap(a_star: float) -> float:
        return (edge_deviance if a_star == edge else -2.0 * profile_llf(a_star)) - quantile

    return float(optimize.brentq(deviance_gap, *sorted((far, edge)), xtol=1e-4))
