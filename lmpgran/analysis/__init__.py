"""Analyses of runs: time series, P(L) and the 1D/2D state, packing profiles, the per-run driver.

The analysis classes and functions below are imported from here on first use, so that
``import lmpgran.analysis`` loads none of scipy, freud and pandas::

    from lmpgran.analysis import OrderParameter, DimensionState, PackingProfile
"""

from lmpgran import _lazy_exports

#: public name -> submodule defining it
_EXPORTS = {
    "OrderParameter": "lmpgran.analysis.order_parameter",
    "smoothed_density": "lmpgran.analysis.order_parameter",
    "distribution_of_L": "lmpgran.analysis.order_parameter",
    "DimensionState": "lmpgran.analysis.dimension_state",
    "classify_state": "lmpgran.analysis.dimension_state",
    "PackingProfile": "lmpgran.analysis.packing",
    "analyse_snapshots": "lmpgran.analysis.flat_region",
    "analyze_run": "lmpgran.analysis.run_analysis",
    "AnalysisSettings": "lmpgran.analysis.run_analysis",
}

__all__ = list(_EXPORTS)


__getattr__, __dir__ = _lazy_exports(globals(), _EXPORTS)
