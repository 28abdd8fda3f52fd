"""Which L: the two forms of the order parameter, the series column of each, and the default.

``printed``: L = sum_i |x_i v_yi| / N as the paper prints it (positive terms: it cannot peak at
0); ``net``: L = |sum_i x_i v_yi| / N, the strength of one convection roll, which vanishes
without convection (docs/analysis.md, "Which L").  Both are written in situ; every analysis, the per-run
driver and the CLI use ``net`` unless told otherwise.
"""

#: forms of L [d^2/tau]
DEFINITIONS = ("printed", "net")
#: the form of L of every analysis unless told otherwise
DEFAULT_DEFINITION = "net"
#: the column of a run's series holding each form
SERIES_COLUMN = {"printed": "L", "net": "L_net"}
