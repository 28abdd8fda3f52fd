"""The paper's numbers and laws, each with where in A. Awazu, *Effective Dimension Transition of the
Dynamics of Granular Materials in the Pipe* it comes from.

These are what the reproduction is compared against; nothing here is measured by lmpgran.
Primes are lengths in units of d (b' = b/d); e' = 1 - e is the inelasticity.

Units: lengths [d], eta [1/tau], e' and every rescaled length [-].
"""

from __future__ import annotations

import numpy as np

#: Eq. (4): sigma'/b' = C2/(e'b')^2 + C1/(e'b') + C0, coefficients (C2, C1, C0) [-]
PAPER_CLUSTER_COEFFICIENTS = (0.0255, -0.105, 0.98)
#: Eq. (3): the critical point (e'b')* of h'/b'^2 = h0 |e'b' - (e'b')*|^0.3 [-]
PAPER_PLATEAU_CRITICAL = 0.282
#: Eq. (3): the exponent of h'/b'^2 near (e'b')* [-]
PAPER_PLATEAU_EXPONENT = 0.3
#: the critical dissipation eta* stated with Fig. 3's set-up, a = 9 d, b' = 30 [1/tau]
PAPER_ETA_STAR = 0.38
#: b' at which the paper states eta* (the bed of Fig. 3) [-]
PAPER_BED_HEIGHT = 30.0
#: e' printed in the Fig. 6 caption for eta = 1.0 [-]
PAPER_FIG6_INELASTICITY = 0.247
#: the same as lmpgran reads it, a misprint of 0.0247 (a dropped zero): then the paper's eta*, (e'b')*
#: and this e' agree with one another at k ~ 8000 (docs/model.md §9) [-]
PAPER_FIG6_INELASTICITY_READ = 0.0247
#: the widths of the paper's phase diagram (Fig. 7; the plan of docs/sweeps.md) plus Fig. 3's a = 9 d [d]
PAPER_WIDTHS = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 9.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0,
                80.0, 100.0, 120.0, 150.0, 200.0)


def paper_cluster_length(eb):
    """sigma'/b' = 0.0255/(e'b')^2 - 0.105/(e'b') + 0.98 at e'b' = ``eb`` (Eq. 4) [-]."""
    x = np.asarray(eb, dtype=np.float64)
    c2, c1, c0 = PAPER_CLUSTER_COEFFICIENTS
    return c2 / (x * x) + c1 / x + c0


def plateau_law(eb, amplitude: float, critical: float = PAPER_PLATEAU_CRITICAL,
                exponent: float = PAPER_PLATEAU_EXPONENT):
    """h'/b'^2 = amplitude |e'b' - critical|^exponent (Eq. 3) [-]."""
    return amplitude * np.abs(np.asarray(eb, dtype=np.float64) - critical) ** exponent
