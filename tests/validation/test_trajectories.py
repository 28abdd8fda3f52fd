"""Positions of LAMMPS and the NumPy reference stay within 1e-8 d for >= 1000 steps of a kicked dense bed.

Both engines are deterministic, so this test does not flake on one platform.
"""

import numpy as np
import pytest

from lmpgran.errors import ParameterError
from lmpgran.model.params import SimulationParams
from lmpgran.validation import trajectories as xt

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin


@pytest.mark.parametrize("width,bed_height", [(9.0, 30.0), (40.0, 50.0)])
def test_positions_agree_for_1000_steps_of_a_kicked_dense_bed(plugin_file, width, bed_height):
    """Both engines from one state of the deck's bed 400 steps in, with bottom resets under way.

    Threshold 1e-8 d over >= 1000 steps: the issue's.  Measured at g = 0.003: the difference
    grows from round-off at ~12/tau (e-folding every ~150 steps) and passes 1e-8 d at step
    2130 (N = 270) and 1450 (N = 2000); against the exact, uncapped model at 960 and 410:
    gran/hooke's cap binds in the dynamics too (where F_n passes through zero).
    """
    params = SimulationParams(width=width, bed_height=bed_height, gravity=0.003)
    result = xt.trajectory_parity(params, n_steps=2000, warmup_steps=400, plugin_file=plugin_file)
    within = result.steps <= xt.MIN_HORIZON_STEPS
    print(f"N = {result.n_atoms}: horizon {result.horizon} (exact model {result.horizon_exact}), "
          f"growth {result.growth_rate:.3g}/tau, e-folding {result.e_folding_steps:.0f} steps, "
          f"|dx| at 1000 steps {result.difference_at(1000):.3g} d, at {result.n_steps} "
          f"{result.max_position_difference[-1]:.3g} d, start forces {result.start_force_difference:.2g}, "
          f"resets {result.warmup_resets} + {result.resets_lammps[-1]}")
    assert result.start_force_difference <= xt.FORCE_TOLERANCE
    assert result.max_position_difference[within].max() <= xt.POSITION_TOLERANCE
    # bottom kicks happen in the compared window, counted alike by both engines
    assert result.resets_lammps[within][-1] > 0
    np.testing.assert_array_equal(result.resets_lammps[within], result.resets_reference[within])
    # the agreement is not bitwise: round-off grows (chaos), which is why the horizon is finite
    assert result.growth_rate > 0.0 and result.max_position_difference[-1] > result.difference_at(1000)
    assert result.passed


def test_a_run_started_from_another_is_refused():
    """The parity starts both engines from the lattice bed it builds: a start_from would be ignored."""
    with pytest.raises(ParameterError, match="start_from"):
        xt.trajectory_parity(SimulationParams(start_from="9cfea0b24c3fed00"))
