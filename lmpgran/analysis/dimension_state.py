"""The effective dimension of a run from its L(t): 1D, 2D or bistable (paper, Figs. 2, 5, 6).

* **bistable**: the run switches between two states, by the two-state hidden Markov model of
  :mod:`lmpgran.analysis.two_state` (separated levels, at least ``min_dwells`` complete dwells in
  each state, dwells far longer than the fluctuations' correlation time).  This is lmpgran's one
  definition of the paper's coexistence of the 1D and 2D states: the analysis, the stopping rule
  of the searches and the claims all use it (docs/model.md, "Two states").
* otherwise **1D** when the smoothed P(L) has its highest mode at L = 0 (a mode from which the
  density falls towards L = 0 by less than ``min_prominence`` of the maximum is not resolved
  from 0 and counts as at 0: :func:`lmpgran.analysis.order_parameter.density_modes`), and
  **2D** when it lies at L > 0.

Units: L [d^2/tau], times as ``results.time_unit`` ("tau" or "step").
"""

from __future__ import annotations

import numpy as np

from lmpgran.analysis.base import Results
from lmpgran.analysis.order_parameter import (
    DEFAULT_DEFINITION,
    OrderParameterSeries,
    check_density_settings,
    check_samples,
    density_modes,
    given_density,
)
from lmpgran.analysis.timeseries import integrated_autocorrelation_time
from lmpgran.analysis.two_state import MIN_DWELLS, check_min_dwells, fit_two_states
from lmpgran.errors import ParameterError

STATES = ("1D", "2D", "bistable")


def check_state_settings(bandwidth, min_prominence, min_dwells) -> None:
    """Validate the settings of :func:`classify_state`."""
    check_density_settings(bandwidth, min_prominence)
    check_min_dwells(min_dwells)


def classify_state(time, L, *, tau_int: float | None = None, density: Results | None = None,
                   bandwidth: float | None = None, min_prominence: float = 0.1,
                   min_dwells: int = MIN_DWELLS, solid=None) -> Results:
    """1D, 2D or bistable from a series of L, with the two-state model's dwells and levels.

    Parameters
    ----------
    time : array_like
        Times of the samples [any unit; dwell times come in it].
    L : array_like
        Samples of L [d^2/tau], equally spaced in time.
    tau_int : float, optional
        Their integrated autocorrelation time [samples]; computed when not given.
    density : Results, optional
        Their :func:`lmpgran.analysis.order_parameter.smoothed_density`, when already
        computed (then ``bandwidth`` is None).
    bandwidth, min_prominence, min_dwells
        As for :class:`DimensionState`.
    solid : tuple of array_like, optional
        (times, solid fractions) of the run's structure samples: the two-state model's second signal
        (:func:`lmpgran.analysis.two_state.fit_two_states`).

    Returns
    -------
    Results
        The entries of :class:`DimensionState`'s results other than ``time``, ``L`` and ``time_unit``.
    """
    L = check_samples(L)
    time = np.asarray(time, dtype=np.float64).reshape(-1)
    if time.shape != L.shape:
        raise ParameterError("time", f"{len(time)} values", f"one per sample of L ({len(L)})")
    check_state_settings(bandwidth, min_prominence, min_dwells)
    r = Results(tau_int=integrated_autocorrelation_time(L) if tau_int is None else tau_int)
    r.density = given_density(L, r.tau_int, density, bandwidth)
    r.modes, r.mode_heights = density_modes(r.density.grid, r.density.value, min_prominence)
    r.n_modes = len(r.modes)
    r.main_mode = float(r.modes[np.argmax(r.mode_heights)])
    r.two_state = fit_two_states(time, L, min_dwells=min_dwells, solid=solid)
    if r.two_state.switching:
        r.state = "bistable"
    else:
        r.state = "1D" if r.main_mode == 0.0 else "2D"
    return r


class DimensionState(OrderParameterSeries):
    """Classify a run as 1D, 2D or bistable from L(t), with the dwells of the two states (:func:`classify_state`).

    Parameters
    ----------
    source, time_step, definition
        As in :class:`lmpgran.analysis.order_parameter.OrderParameterSeries` (a series DataFrame
        with ``L_net`` or ``L`` and ``time``, or frames).  Only ``definition="net"`` (the default)
        can show the paper's 1D state: the printed L never peaks at 0.
    bandwidth : float, optional
        Kernel width of the smoothed density [d^2/tau]; Silverman's rule with
        n_eff = n / tau_int by default.
    min_prominence : float
        Smallest prominence of a mode, relative to the density's maximum [-].
    min_dwells : int
        Fewest complete dwells in each state of a bistable run [-].

    Attributes
    ----------
    results.state : str
        "1D", "2D" or "bistable".
    results.modes, results.mode_heights : numpy.ndarray
        Modes of the smoothed density [d^2/tau], ascending, and its value there.
    results.n_modes, results.main_mode : int, float
        Number of modes and position of the highest [d^2/tau].
    results.density : Results
        ``grid``, ``value``, ``bandwidth`` of the smoothed density (reflected at L = 0).
    results.tau_int : float
        Integrated autocorrelation time of L [samples].
    results.two_state : Results
        The two-state model (:func:`lmpgran.analysis.two_state.fit_two_states`): ``switching``
        and ``reason``, the state path per block, the levels, Ashman's D, the complete dwells of
        each state with their means and 95 % intervals, the occupancy and the switching rate.
    """

    def __init__(self, source, *, time_step: float | None = None, definition: str = DEFAULT_DEFINITION,
                 bandwidth: float | None = None, min_prominence: float = 0.1, min_dwells: int = MIN_DWELLS):
        super().__init__(source, time_step=time_step, definition=definition)
        check_state_settings(bandwidth, min_prominence, min_dwells)
        self.settings = dict(bandwidth=bandwidth, min_prominence=min_prominence, min_dwells=min_dwells)

    def _conclude(self) -> None:
        super()._conclude()
        r = self.results
        r.update(classify_state(r.time, r.L, tau_int=r.tau_int, **self.settings))
