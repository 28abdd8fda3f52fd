"""When a run of a study has answered its question: its state (1D, 2D, bistable) decided from
L_net(t) after each segment, or undecided at its cap.

The state is :func:`lmpgran.analysis.dimension_state.classify_state`'s (one definition of bistable
for the analysis and the searches); the rule, condition by condition: docs/studies.md.

Units: times [tau], L [d^2/tau].
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from lmpgran.analysis.base import check_setting, is_number
from lmpgran.analysis.timeseries import MIN_BLOCKS, batch_means_error, drifts
from lmpgran.errors import ParameterError

#: the answer of a run that reached its cap undecided
UNDECIDED = "undecided"
#: a judged window's CM_y, against the CM the study's g is meant to give: its mean within this fraction
#: of it, and its two halves' means within :data:`CM_DRIFT_TOLERANCE` of each other [-].  Between a bed
#: still coming down from where its lattice start threw it (several times that height) and the slow
#: swings of a settled one (its epochs with and without the block): docs/results.md §21
CM_SETTLED_TOLERANCE = 0.5
CM_DRIFT_TOLERANCE = 0.25


@dataclass(frozen=True)
class StoppingRule:
    """Settings of :func:`judge`.

    Attributes
    ----------
    transient_time : float
        Earliest start of the window: never judged [tau].
    min_time : float
        Least length of the window before anything is decided [tau]; the window starts at the
        earliest of ``transient_time`` + k ``min_time`` / 4 from which the bed has settled
        (:func:`settled_start`).
    min_dwells : int
        Fewest complete dwells in each state of a bistable run [-].
    rel_error : float
        Largest relative standard error of the window's mean L_net [-].
    """

    transient_time: float = 1000.0
    min_time: float = 2000.0
    min_dwells: int = 5
    rel_error: float = 0.2

    def __post_init__(self):
        for name, accepted, ok in (
                ("transient_time", "a number >= 0 [tau]", lambda v: is_number(v) and v >= 0),
                ("min_time", "a number > 0 [tau]", lambda v: is_number(v) and v > 0),
                ("min_dwells", "a whole number >= 1", lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1),
                ("rel_error", "a fraction in (0, 1)", lambda v: is_number(v) and 0 < v < 1)):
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
    window_start: float        # where it starts [tau] (NaN: the bed has not settled): the settling left out
    mean_L: float              # mean L_net of the window [d^2/tau]
    mean_L_error: float        # its batch-means standard error [d^2/tau]
    halves: tuple[str, str]    # the states of the window's two halves
    main_mode: float           # highest mode of P(L_net) [d^2/tau]
    separation: float          # Ashman's D of the two-state model's states [-]
    dwells: tuple[int, int]    # complete dwells in the low (1D) and high (2D) states
    mean_dwells: tuple[float, float]   # their mean lengths [tau] (NaN without one)
    occupancy_low: float       # share of the window in the low state [-]

    def to_dict(self) -> dict:
        return asdict(self)


def settled_start(time, cm_y, rule: StoppingRule, target_cm: float | None = None) -> float | None:
    """The earliest of ``transient_time`` + k ``min_time`` / 4 (k = 0, 1, ...) from which the bed has
    settled [tau]: over the rest of the series CM_y(t) [d] at ``time`` [tau], a window at least
    ``min_time`` long, not drifting (:func:`~lmpgran.analysis.timeseries.drifts` by
    :data:`CM_DRIFT_TOLERANCE`) and, given the CM_y ``target_cm`` [d] the study's g is meant to give,
    averaging within :data:`CM_SETTLED_TOLERANCE` of it, and so does its first ``min_time`` / 4 (a
    long window can average near the target and pass the halves' test with the last of the bed's
    fall still in it).  None where there is none yet.

    The paper's protocol holds CM ~ 60 d for a << b; a bed still floating at several times that is
    settling from its start, and a window from a fixed transient time would judge that as a state
    (docs/studies.md, "When a run of the search is decided")."""
    time = np.asarray(time, dtype=float).reshape(-1)
    cm_y = np.asarray(cm_y, dtype=float).reshape(-1)
    if time.shape != cm_y.shape:
        raise ParameterError("cm_y", f"{len(cm_y)} values", f"one per sample of the series ({len(time)})")
    if target_cm is not None and not (is_number(target_cm) and target_cm > 0):
        raise ParameterError("target_cm", target_cm, "a CM_y > 0 [d], or None (drift alone)")
    start, step = float(rule.transient_time), rule.min_time / 4
    while len(time) and time[-1] - start >= rule.min_time:
        kept, first = cm_y[time >= start], cm_y[(time >= start) & (time < start + step)]
        near = target_cm is None or all(abs(part.mean() - target_cm) <= CM_SETTLED_TOLERANCE * target_cm
                                        for part in (kept, first))
        if len(kept) >= 4 * MIN_BLOCKS and near and not drifts(kept, CM_DRIFT_TOLERANCE):
            return start
        start += step
    return None


def judge(time, L_net, rule: StoppingRule = StoppingRule(), solid=None, cm_y=None, target_cm: float | None = None
          ) -> Verdict:
    """The verdict on a series L_net(t) [d^2/tau] at times ``time`` [tau] (equally spaced).

    Decided or not by the rule of the module notes; the caller reports a run whose verdict is
    still undecided at its cap as undecided.  ``solid`` = (times [tau], solid fractions [-]) of the
    run's in-situ structure, if it has one: the two-state model's second signal
    (:func:`lmpgran.analysis.dimension_state.classify_state`), over the same window.  With ``cm_y``
    [d] (one per sample; and ``target_cm`` [d], the CM_y g is meant to give), the window starts
    where the bed has settled (:func:`settled_start`); without, at ``transient_time``.
    """
    from lmpgran.analysis.dimension_state import classify_state   # hmmlearn: only where states are judged

    time = np.asarray(time, dtype=float).reshape(-1)
    L = np.asarray(L_net, dtype=float).reshape(-1)
    if time.shape != L.shape:
        raise ParameterError("time", f"{len(time)} values", f"one per sample of L_net ({len(L)})")
    empty = dict(mean_L=math.nan, mean_L_error=math.nan, halves=(UNDECIDED, UNDECIDED), main_mode=math.nan,
                 separation=math.nan, dwells=(0, 0), mean_dwells=(math.nan, math.nan), occupancy_low=math.nan)
    if cm_y is None and target_cm is not None:
        raise ParameterError("target_cm", target_cm, "given with cm_y (the series it judges), or not at all")
    start = float(rule.transient_time) if cm_y is None else settled_start(time, cm_y, rule, target_cm)
    if start is None:
        after = time[time >= rule.transient_time]
        window = float(after[-1] - after[0]) if len(after) > 1 else 0.0
        near = "" if target_cm is None else f" within {CM_SETTLED_TOLERANCE:.0%} of {target_cm:g} d and"
        return Verdict(UNDECIDED, False, f"the bed has not settled: no window of >= {rule.min_time:g} tau after "
                       f"{rule.transient_time:g} tau with CM_y{near} not drifting", window, math.nan, **empty)
    keep = time >= start
    time, L = time[keep], L[keep]
    if solid is not None:
        solid_time, fraction = (np.asarray(x, dtype=float).reshape(-1) for x in solid)
        solid = (solid_time[solid_time >= start], fraction[solid_time >= start])
    window = float(time[-1] - time[0]) if len(time) > 1 else 0.0
    if window < rule.min_time or len(L) < 4 * MIN_BLOCKS:
        return Verdict(UNDECIDED, False, f"window {window:g} tau < min_time {rule.min_time:g} tau", window, start,
                       **empty)

    whole = classify_state(time, L, min_dwells=rule.min_dwells, solid=solid)
    half = len(L) // 2
    # a half is judged as a run of its own: both states seen there (one complete dwell each) is bistable
    halves = tuple(classify_state(t, x, min_dwells=1, solid=_within(solid, t)).state
                   for t, x in ((time[:half], L[:half]), (time[half:], L[half:])))
    mean, (error, _) = float(L.mean()), batch_means_error(L)
    model = whole.two_state
    dwells = (len(model.dwell_low), len(model.dwell_high))
    measured = dict(mean_L=mean, mean_L_error=error, halves=halves, main_mode=whole.main_mode,
                    separation=model.separation, dwells=dwells, mean_dwells=(model.mean_dwell_low, model.mean_dwell_high),
                    occupancy_low=model.occupancy_low)
    state = whole.state
    if state != "bistable" and "bistable" in halves:
        reason = f"the window switches between two states, but not yet as a bistable run: {model.reason}"
    elif halves != (state, state):
        reason = f"the window is {state} but its halves are {halves[0]} and {halves[1]}"
    elif state != "bistable" and not error <= rule.rel_error * mean:
        reason = f"<L_net> = {mean:.4g} +- {error:.2g} d^2/tau: relative error above {rule.rel_error:g}"
    else:
        return Verdict(state, True, "", window, start, **measured)
    return Verdict(UNDECIDED, False, reason, window, start, **measured)


def _within(solid, time: np.ndarray):
    """The samples of ``solid`` (times, fractions) inside the span of ``time``; None stays None."""
    if solid is None:
        return None
    inside = (solid[0] >= time[0]) & (solid[0] <= time[-1])
    return solid[0][inside], solid[1][inside]
