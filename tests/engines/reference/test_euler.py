"""The Euler schemes of the reference simulator against the amplification matrices of a linear damped
contact (the paper's integrator is an Euler scheme; docs/model.md §3).

For the overlap delta of a head-on pair of unit masses, delta'' = -2k delta - 2 eta delta' while
delta > 0 (docs/model.md §2). One step of state s = (delta, delta') is s -> A s:

- forward Euler:      A = [[1, dt], [-2k dt, 1 - 2 eta dt]]
- semi-implicit Euler: A = [[1 - 2k dt^2, dt (1 - 2 eta dt)], [-2k dt, 1 - 2 eta dt]]

Free flight is exact in both, so from the first step in contact the matrix product predicts the
step the pair separates at and its outgoing speed, hence e' = 1 - e, with no simulation: these
numbers come from 2 x 2 matrices here, independently of the simulator's pair forces, neighbour list
and bookkeeping.
"""

import numpy as np
import pytest

from lmpgran.engines.reference import simulator as ref
from lmpgran.model import contact
from lmpgran.model.params import SimulationParams


def amplification(scheme: str, k: float, eta: float, dt: float) -> np.ndarray:
    if scheme == "forward_euler":
        return np.array([[1.0, dt], [-2 * k * dt, 1 - 2 * eta * dt]])
    return np.array([[1 - 2 * k * dt * dt, dt * (1 - 2 * eta * dt)], [-2 * k * dt, 1 - 2 * eta * dt]])


def predicted_inelasticity(scheme: str, k: float, eta: float, dt: float, speed: float, gap: float) -> float:
    """e' of the matrix model: free flight over ``gap`` [d] at ``speed`` [d/tau], then A until delta <= 0."""
    steps_in = int(np.floor(gap / (speed * dt))) + 1         # the first step with the pair overlapping
    s = np.array([steps_in * speed * dt - gap, speed])
    matrix = amplification(scheme, k, eta, dt)
    while s[0] > 0:
        s = matrix @ s
    return 1.0 + s[1] / speed


def simulated_inelasticity(scheme: str, k: float, eta: float, dt: float, speed: float, gap: float) -> float:
    params = SimulationParams(width=200.0, gravity=0.0, k=k, eta=eta, dt=dt)
    half = 0.5 * (params.diameter + gap)
    state = ref.initial_state(params, np.array([[-half, 50.0], [half, 50.0]]),
                              np.array([[0.5 * speed, 0.0], [-0.5 * speed, 0.0]]))
    state = ref.advance(state, params, int((gap / speed + 4 * params.contact_time) / dt), scheme)
    assert state.positions[1, 0] - state.positions[0, 0] > params.diameter       # apart again
    return 1.0 - (state.velocities[1, 0] - state.velocities[0, 0]) / speed


@pytest.mark.parametrize("scheme", ["forward_euler", "symplectic_euler"])
@pytest.mark.parametrize("eta, steps_per_contact", [(0.38, 50), (1.0, 50), (1.0, 200), (0.38, 12)])
def test_each_euler_scheme_dissipates_what_its_amplification_matrix_predicts(scheme, eta, steps_per_contact):
    k = 8000.0
    dt = contact.contact_time(k, eta) / steps_per_contact
    gap = 2.37 * dt                       # contact starts inside a step, as in a real bed
    expected = predicted_inelasticity(scheme, k, eta, dt, 1.0, gap)
    assert simulated_inelasticity(scheme, k, eta, dt, 1.0, gap) == pytest.approx(expected, abs=1e-10)


def test_forward_euler_gains_energy_in_a_contact_where_its_step_exceeds_eta_over_k():
    """|eigenvalue|^2 of the forward matrix is 1 - 2 eta dt + 2k dt^2 > 1 for dt > eta/k: at dt = t_c/50
    (5.0e-4 tau against eta/k = 4.8e-5 tau at eta = 0.38) the pair leaves faster than it came (e' < 0),
    while semi-implicit Euler keeps e' within 2 % of the closed form; below eta/k forward Euler dissipates."""
    k, eta = 8000.0, 0.38
    closed = 1.0 - contact.restitution(k, eta)
    dt = contact.contact_time(k, eta) / 50
    assert dt > eta / k
    assert simulated_inelasticity("forward_euler", k, eta, dt, 1.0, 2.37 * dt) < 0.0
    assert simulated_inelasticity("symplectic_euler", k, eta, dt, 1.0, 2.37 * dt) == pytest.approx(closed, rel=0.02)
    small = 0.5 * eta / k
    assert np.abs(np.linalg.eigvals(amplification("forward_euler", k, eta, small))).max() < 1.0
    assert simulated_inelasticity("forward_euler", k, eta, small, 1.0, 2.37 * small) > 0.0
