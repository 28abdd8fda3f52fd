"""The paper's laws (lmpgran.paper.constants) at points computed by hand from Eqs. (3) and (4)."""

import numpy as np
import pytest

from lmpgran.paper.constants import PAPER_PLATEAU_CRITICAL, paper_cluster_length, plateau_law


def test_cluster_length_law_is_eq4():
    # Eq. (4) at e'b' = 1 is the sum of its coefficients; at 0.5: 0.0255 * 4 - 0.105 * 2 + 0.98
    assert paper_cluster_length(1.0) == pytest.approx(0.0255 - 0.105 + 0.98)
    assert paper_cluster_length(np.array([0.5, 1.0])) == pytest.approx([0.872, 0.9005])


def test_plateau_law_is_eq3():
    # zero at the critical point; one above it, |x - c|^0.3 = 1 leaves the amplitude
    assert plateau_law(PAPER_PLATEAU_CRITICAL, 0.4) == 0.0
    assert plateau_law(PAPER_PLATEAU_CRITICAL + 1.0, 0.4) == pytest.approx(0.4)
    assert plateau_law(1.282, 2.0, critical=0.282, exponent=0.5) == pytest.approx(2.0)
    assert plateau_law(0.282 + 0.25, 1.0, exponent=0.5) == pytest.approx(0.5)     # 0.25^0.5


def test_read_with_fig6_s_dropped_zero_the_paper_s_numbers_agree_at_k_near_8000():
    """docs/model.md §9: e' = 1 - exp(-pi eta / sqrt(2k - eta^2)) solved for k by hand,
    2k = (pi eta / -ln(1 - e'))^2 + eta^2, from (e'b')* = 0.282 at eta* = 0.38, b' = 30 and from
    Fig. 6's e' at eta = 1 as printed (0.247) and as read (0.0247)."""
    import math

    from lmpgran.paper.constants import (PAPER_BED_HEIGHT, PAPER_ETA_STAR, PAPER_FIG6_INELASTICITY,
                                         PAPER_FIG6_INELASTICITY_READ)

    def k_of(inelasticity, eta):
        return 0.5 * ((math.pi * eta / -math.log(1 - inelasticity)) ** 2 + eta ** 2)

    k_star = k_of(PAPER_PLATEAU_CRITICAL / PAPER_BED_HEIGHT, PAPER_ETA_STAR)
    assert k_star == pytest.approx(7989, abs=1)
    assert k_of(PAPER_FIG6_INELASTICITY_READ, 1.0) == pytest.approx(k_star, rel=0.02)     # 7890: agrees
    assert k_of(PAPER_FIG6_INELASTICITY, 1.0) == pytest.approx(62, abs=1)                 # literal: 1/130 of it
