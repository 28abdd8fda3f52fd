"""When a run of a study has answered its question: its state (1D, 2D, bistable) decided from
L_net(t) after each segment, or undecided at its cap.

The rule, condition by condition, and why it has a second route to "bistable": docs/studies.md.

Units: times [tau], L [d^2/tau].
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from lmpgran.analysis.base import check_setting, is_number
from lmpgran.analysis.timeseries import MIN_BLOCKS, batch_means_error
from lmpgran.errors import ParameterError

#: the answer of a run that reached its cap undecided
UNDECIDED = "undecided"
#: least mean dwell of a switching run, in autocorrelation times of the fluctuations within its states
DWELL_FACTOR = 10.0


@dataclass(frozen=True)
class StoppingRule:
    """Settings of :func:`judge`.

    Attributes
    ----------
    transient_time : float
        Start of the window: never judged [tau].
    min_time : float
        Least length of the window before anything is decided [tau].
    min_dwells : int
        Fewest complete dwells in each state of a bistable run [-].
    rel_error : float
        Largest relative standard error of the window's mean L_net [-].
    significance : float
        Level of the dip test [-].
    """

    transient_time: float = 1000.0
    min_time: float = 2000.0
    min_dwells: int = 5
    rel_error: float = 0.2
    significance: float = 0.05

    def __post_init__(self):
        for name, accepted, ok in (
                ("transient_time", "a number >= 0 [tau]", lambda v: is_number(v) and v >= 0),
                ("min_time", "a number > 0 [tau]", lambda v: is_number(v) and v > 0),
                ("min_dwells", "a whole number >= 1", lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1),
                ("rel_error", "a fraction in (0, 1)", lambda v: is_number(v) and 0 < v < 1),
                ("significance", "a number in (0, 1)", lambda v: is_number(v) and 0 < v < 1)):
            check_setting(name, getattr(self, name), accepted, ok)


@dataclass(frozen=True)
class Verdict:
    """What a run says after a segment.

    ``state`` is "1D", "2D", "bistable" when decided, else :data:`UNDECIDED`; ``reason`` says
    which condition is not met yet (empty when decided).
    """

    state: str
    decided: bool
    reason: str
    window: float              # length of the judged window [tau]
    mean_L: float              # mean L_net of the window [d^2/tau]
    mean_L_error: float        # its batch-means standard error [d^2/tau]
    halves: tuple[str, str]    # the states of the window's two halves
    main_mode: float           # highest mode of P(L_net) [d^2/tau]
    dip_pvalue: float          # of the window
    dwells: tuple[int, int]    # complete dwells in the low (1D) and high (2D) states
    mean_dwells: tuple[float, float]   # their mean lengths [tau] (NaN without one)
    fraction_high: float       # share of the window in the high state (NaN without two modes)

    def to_dict(self) -> dict:
        return asdict(self)


def judge(time, L_net, rule: StoppingRule = StoppingRule()) -> Verdict:
    """The verdict on a series L_net(t) [d^2/tau] at times ``time`` [tau] (equally spaced).

    Decided or not by the rule of the module notes; the caller reports a run whose verdict is
    still undecided at its cap as undecided.
    """
    from lmpgran.analysis.dimension_state import classify_state   # diptest: only where states are judged
    from lmpgran.analysis.timeseries import integrated_autocorrelation_time

    time = np.asarray(time, dtype=float).reshape(-1)
    L = np.asarray(L_net, dtype=float).reshape(-1)
    if time.shape != L.shape:
        raise ParameterError("time", f"{len(time)} values", f"one per sample of L_net ({len(L)})")
    keep = time >= rule.transient_time
    time, L = time[keep], L[keep]
    window = float(time[-1] - time[0]) if len(time) > 1 else 0.0
    empty = dict(mean_L=math.nan, mean_L_error=math.nan, halves=(UNDECIDED, UNDECIDED), main_mode=math.nan,
                 dip_pvalue=math.nan, dwells=(0, 0), mean_dwells=(math.nan, math.nan), fraction_high=math.nan)
    if window < rule.min_time or len(L) < 4 * MIN_BLOCKS:
        return Verdict(UNDECIDED, False, f"window {window:g} tau < min_time {rule.min_time:g} tau", window, **empty)

    def state_of(t, x) -> tuple[str, object]:
        """(classify_state's state, or bistable when the series switches; classify_state's results)."""
        found = classify_state(t, x, significance=rule.significance)
        segmentation = found.segmentation
        if found.state != "bistable" and segmentation is not None and \
                min(len(segmentation.dwell_low), len(segmentation.dwell_high)) >= rule.min_dwells:
            states = segmentation.states
            defined = states >= 0
            level = np.where(states == 1, x[defined & (states == 1)].mean(), x[defined & (states == 0)].mean())
            within = integrated_autocorrelation_time((x - level)[defined]) * (t[1] - t[0])
            if min(segmentation.mean_dwell_low, segmentation.mean_dwell_high) >= DWELL_FACTOR * within:
                return "bistable", found
        return found.state, found

    state, whole = state_of(time, L)
    half = len(L) // 2
    halves = tuple(state_of(t, x)[0] for t, x in ((time[:half], L[:half]), (time[half:], L[half:])))
    mean, (error, _) = float(L.mean()), batch_means_error(L)
    segmentation = whole.segmentation
    dwells = (len(segmentation.dwell_low), len(segmentation.dwell_high)) if segmentation is not None else (0, 0)
    measured = dict(
        mean_L=mean, mean_L_error=error, halves=halves, main_mode=whole.main_mode, dip_pvalue=whole.dip_pvalue,
        dwells=dwells,
        mean_dwells=((segmentation.mean_dwell_low, segmentation.mean_dwell_high) if segmentation is not None
                     else (math.nan, math.nan)),
        fraction_high=segmentation.fraction_high if segmentation is not None else math.nan)
    if halves != (state, state):
        reason = f"the window is {state} but its halves are {halves[0]} and {halves[1]}"
    elif state == "bistable" and min(dwells) < rule.min_dwells:
        reason = f"bistable with {dwells[0]} and {dwells[1]} complete dwells (< {rule.min_dwells} in a state)"
    elif state != "bistable" and not error <= rule.rel_error * mean:
        reason = f"<L_net> = {mean:.4g} +- {error:.2g} d^2/tau: relative error above {rule.rel_error:g}"
    else:
        return Verdict(state, True, "", window, **measured)
    return Verdict(UNDECIDED, False, reason, window, **measured)
