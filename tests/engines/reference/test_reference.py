"""Tests of the NumPy reference simulator against numbers fixed by the physics.

Closed forms are those of lmpgran.model.contact (docs/model.md §2):
t_c = pi / sqrt(2k - eta^2), e = exp(-pi eta / sqrt(2k - eta^2)).
"""

import dataclasses

import numpy as np
import pytest

from lmpgran.engines.reference import simulator as ref
from lmpgran.lifecycle.runner import run
from lmpgran.model import contact
from lmpgran.model.bed import elastic_energy
from lmpgran.model.params import SimulationParams

#: the integrators that keep a contact dissipative at dt = t_c/50 (forward Euler does not: test_euler.py)
INTEGRATORS = ["verlet", "symplectic_euler"]


def brute_force_contact_forces(positions, velocities, diameter, k, eta):
    """O(N^2) contact forces, every pair tested: the independent oracle of the neighbour list."""
    dx = positions[:, None, :] - positions[None, :, :]
    dv = velocities[:, None, :] - velocities[None, :, :]
    r = np.linalg.norm(dx, axis=2)
    np.fill_diagonal(r, 2.0 * diameter)     # a disk does not touch itself
    touching = r < diameter
    spring = np.where(touching, k * (diameter - r) / r, 0.0)
    return np.sum(spring[:, :, None] * dx - eta * touching[:, :, None] * dv, axis=1)


def free_space_params(**changes):
    """A box so wide and a cluster so high that walls and bottom never act; no gravity."""
    return SimulationParams(width=200.0, gravity=0.0, **changes)


def overlapping_cluster(n_side=6, spacing=0.97, speed=0.5, seed=3, height=100.0):
    """Triangular patch of disks 3% closer than d (every neighbour overlaps), random velocities, zero momentum."""
    rng = np.random.default_rng(seed)
    col, row = np.meshgrid(np.arange(n_side), np.arange(n_side))
    positions = spacing * np.column_stack([(col + 0.5 * (row % 2)).ravel(), row.ravel() * np.sqrt(3.0) / 2.0])
    positions += [-positions[:, 0].mean(), height]
    velocities = rng.normal(0.0, speed, positions.shape)
    return positions, velocities - velocities.mean(axis=0)


def head_on_collision(params, integrator="verlet", approach_speed=1.0, entry_phase=0.5):
    """Measured (e', t_c) of two disks colliding head-on along x in free space.

    The disks start ``(2 + entry_phase) u dt`` apart from contact, so that no
    step lands exactly on r = d.  Free flight is exact in both integrators, so
    the contact starts at t_in = gap/u and ends where the outgoing straight
    line r(t) = d + u_out (t - t_out) puts it.
    """
    dt = params.time_step
    gap = (2.0 + entry_phase) * approach_speed * dt
    half = 0.5 * (params.diameter + gap)
    positions = np.array([[-half, 50.0], [half, 50.0]])
    velocities = np.array([[0.5 * approach_speed, 0.0], [-0.5 * approach_speed, 0.0]])
    state = ref.initial_state(params, positions, velocities)
    state = ref.advance(state, params, int(2 * params.contact_time / dt), integrator)
    separation = state.positions[1, 0] - state.positions[0, 0]
    outgoing = state.velocities[1, 0] - state.velocities[0, 0]
    assert separation > params.diameter and outgoing > 0.0
    t_out = state.time - (separation - params.diameter) / outgoing
    return 1.0 - outgoing / approach_speed, t_out - gap / approach_speed


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("eta", [0.25, 1.0])
def test_head_on_restitution_and_contact_time(eta, integrator):
    params = free_space_params(k=8000.0, eta=eta)
    inelasticity, contact_duration = head_on_collision(params, integrator)
    # closed forms (docs/model.md §2); measured at dt = t_c/50:
    # e' off by +0.04% (eta 0.25) and +0.09% (eta 1.0); t_c off by -0.023% and -0.041%
    assert inelasticity == pytest.approx(1.0 - contact.restitution(8000.0, eta), rel=0.01)
    assert contact_duration == pytest.approx(contact.contact_time(8000.0, eta), rel=1e-3)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_momentum_conserved_without_walls_and_gravity(integrator):
    params = free_space_params(eta=1.0)
    positions, velocities = overlapping_cluster(speed=1.0)
    state = ref.initial_state(params, positions, velocities)
    initial_momentum = state.velocities.sum(axis=0)
    for _ in range(20):
        state = ref.advance(state, params, 100, integrator)
        # Newton's third law pair by pair: only round-off (measured ~3e-14 with |v| ~ 1-4)
        np.testing.assert_allclose(state.velocities.sum(axis=0), initial_momentum, rtol=0.0, atol=1e-12)


def energy_drift(dt_fraction):
    """Largest |E(t) - E(0)|/E(0) of an elastic (eta = 0) overlapping cluster over 2 tau, dt = t_c/50/dt_fraction."""
    default = free_space_params(eta=0.0)
    params = default.replace(dt=default.time_step / dt_fraction)
    positions, velocities = overlapping_cluster()
    state = ref.initial_state(params, positions, velocities)

    def energy(s):
        return 0.5 * np.sum(s.velocities ** 2) + elastic_energy(s.positions, params.diameter, params.k)

    initial = energy(state)
    worst = 0.0
    for _ in range(params.steps(2.0) // 10):
        state = ref.advance(state, params, 10)
        worst = max(worst, abs(energy(state) - initial) / initial)
    return worst


def test_energy_conserved_for_eta_zero_with_dt_squared_error():
    coarse, fine = energy_drift(1), energy_drift(2)
    # velocity Verlet is second order: measured 1.6e-4 at dt = t_c/50, 4.4e-5 at t_c/100 (ratio 3.7)
    assert coarse < 3e-4
    assert 3.0 < coarse / fine < 5.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_neighbour_list_forces_equal_brute_force(seed):
    params = SimulationParams(width=30.0, eta=0.7)
    rng = np.random.default_rng(seed)
    positions = np.column_stack([rng.uniform(-10.0, 10.0, 400), rng.uniform(1.0, 21.0, 400)])
    velocities = rng.normal(0.0, 1.0, positions.shape)
    expected = brute_force_contact_forces(positions, velocities, params.diameter, params.k, params.eta)
    assert np.count_nonzero(np.abs(expected).sum(axis=1)) > 300     # most disks overlap someone
    np.testing.assert_allclose(ref.contact_forces(positions, velocities, params), expected,
                               rtol=0.0, atol=1e-12 * np.abs(expected).max())


def test_forces_after_steps_with_a_verlet_list_equal_brute_force():
    """state.forces = contact(x(n), v(n-1/2)) - g, whether the list is stale or was just rebuilt."""
    params = SimulationParams(width=9.0, eta=1.0, gravity=0.5)
    rng = np.random.default_rng(7)
    col, row = np.meshgrid(np.arange(8), np.arange(10))
    positions = np.column_stack([col.ravel() * 1.1 - 3.85, row.ravel() * 1.1 + 0.5])
    state = ref.initial_state(params, positions, rng.normal(0.0, 2.0, positions.shape))
    rebuilds = 0
    for _ in range(30):
        previous = state.neighbours
        state = ref.advance(state, params, 40)
        rebuilds += state.neighbours is not previous
        half_step_velocities = state.velocities - 0.5 * params.time_step * state.forces
        expected = brute_force_contact_forces(state.positions, half_step_velocities,
                                              params.diameter, params.k, params.eta) - [0.0, params.gravity]
        np.testing.assert_allclose(state.forces, expected, rtol=0.0, atol=1e-12 * np.abs(expected).max())
    assert 10 < rebuilds < 30     # measured 17: chunks ending on stale lists and on fresh ones


def test_coulomb_cap_limits_only_the_tangential_force():
    params = free_space_params(eta=1.0)
    positions = np.array([[0.0, 50.0], [0.0, 50.98]])
    velocities = np.array([[3.0, 0.0], [-3.0, 0.1]])
    exact = ref.contact_forces(positions, velocities, params)
    np.testing.assert_allclose(ref.contact_forces(positions, velocities, params, coulomb_cap=1e4), exact,
                               rtol=1e-14)
    # xmu = 0: no tangential force; the normal one is k overlap - eta v_n = 8000*0.02 - 1*0.1 along -y on disk 0
    frictionless = ref.contact_forces(positions, velocities, params, coulomb_cap=0.0)
    np.testing.assert_allclose(frictionless, [[0.0, -(160.0 - 0.1)], [0.0, 160.0 - 0.1]], rtol=1e-12)


def test_particle_leaves_bottom_with_v_minus_half_kick_of_gravity():
    params = SimulationParams(width=9.0, gravity=0.5, bottom_velocity=2.0)
    dt = params.time_step
    state = ref.initial_state(params, np.array([[1.0, 0.5 + 2.5 * dt]]), np.array([[0.3, -1.0]]))
    while state.bottom_resets == 0:
        before = state
        state = ref.verlet_step(state, params)
    assert state.bottom_resets == 1
    # reset to V in post_integrate, then the closing half kick of fix nve adds -g dt/2 (deck comments)
    assert state.velocities[0, 1] == 2.0 - 0.5 * params.gravity * dt
    assert state.velocities[0, 0] == 0.3
    drifted = before.positions[0, 1] + dt * (before.velocities[0, 1] - 0.5 * params.gravity * dt)
    assert drifted < 0.5
    assert state.positions[0, 1] == pytest.approx(1.0 - drifted, abs=1e-15)     # mirrored: y -> 2r - y


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_particle_thrown_at_side_wall_comes_back(side):
    params = SimulationParams(width=5.0, gravity=0.0)
    wall = params.wall_centre_x
    state = ref.initial_state(params, np.array([[side * (wall - 0.05), 10.0]]), np.array([[side * 2.0, 0.7]]))
    for _ in range(200):
        state = ref.verlet_step(state, params)
        assert abs(state.positions[0, 0]) <= wall
    # wall/reflect flips v_x and nothing else acts on x: exact
    assert state.velocities[0, 0] == -side * 2.0
    assert state.velocities[0, 1] == 0.7
    assert state.positions[0, 0] == pytest.approx(side * (wall - 0.05 - (200 * params.time_step * 2.0 - 0.1)),
                                                  abs=1e-12)


def test_displacement_bound_of_a_free_particle():
    params = free_space_params()
    state = ref.initial_state(params, np.array([[0.0, 50.0]]), np.array([[3.0, 4.0]]))
    state = ref.advance(state, params, 50)
    bound = 5.0 * params.time_step            # |v| dt with |v| = 5
    assert state.max_step_displacement == pytest.approx(bound, rel=1e-14)
    assert ref.check_displacement(state, 1.01 * bound) == state.max_step_displacement
    with pytest.raises(ValueError, match="delta_x"):
        ref.check_displacement(state, 0.99 * bound)


def test_advance_is_pure_and_chunking_changes_nothing():
    params = SimulationParams(width=9.0, bed_height=8.0, gravity=0.05)
    start = ref.initial_state(params)
    copy = [a.copy() for a in (start.positions, start.velocities, start.forces)]
    at_once = ref.advance(start, params, 600)
    chunked = ref.advance(ref.advance(ref.advance(start, params, 100), params, 250), params, 250)
    for original, kept in zip((start.positions, start.velocities, start.forces), copy):
        np.testing.assert_array_equal(original, kept)
    np.testing.assert_array_equal(at_once.positions, chunked.positions)
    np.testing.assert_array_equal(at_once.velocities, chunked.velocities)
    assert (at_once.step, at_once.bottom_resets) == (chunked.step, chunked.bottom_resets) == (600, at_once.bottom_resets)
    with pytest.raises(ValueError):
        start.positions[0, 0] = 1.0


@pytest.mark.parametrize("name", ["euler", "rk4", ""])
def test_unknown_integrators_refused(name):
    params = free_space_params()
    state = ref.initial_state(params, np.array([[0.0, 50.0]]), np.array([[0.0, 0.0]]))
    with pytest.raises(ValueError, match="expected one of verlet, symplectic_euler, forward_euler"):
        ref.advance(state, params, 1, name)


def test_initial_centres_outside_the_box_refused():
    params = SimulationParams(width=5.0)
    with pytest.raises(ValueError, match="inside the box"):
        ref.initial_state(params, np.array([[2.01, 3.0]]), np.array([[0.0, 0.0]]))
    with pytest.raises(ValueError, match="inside the box"):
        ref.initial_state(params, np.array([[0.0, 0.49]]), np.array([[0.0, 0.0]]))


def test_reference_engine_series_samples_its_own_states(tmp_path):
    """The reference engine's series, run through the lifecycle, holds the observables of the states it saved."""
    params = SimulationParams(width=6.0, bed_height=6.0, gravity=0.05, run_time=1.0, sample_interval=0.1)
    every = params.sample_every
    run_dir = run(params, tmp_path, engine="reference", progress=False).run_dir
    series = run_dir.series()
    assert list(series.columns) == ["step", "time", "L", "L_net", "cm_y", "ke", "resets"]
    np.testing.assert_array_equal(series["step"], np.arange(0, params.n_steps + 1, every))
    np.testing.assert_allclose(series["time"], series["step"] * params.time_step, rtol=1e-12)
    # step 0: the bed as built, at rest up to the initial_velocity = 0.01 noise; 6 rows of d = 1
    assert series["cm_y"].iloc[0] == pytest.approx(3.0)
    assert series["resets"].iloc[0] == 0
    last = series.iloc[-1]
    final = ref.advance(ref.initial_state(params), params, int(last["step"]))   # the same steps, in one call
    assert series["resets"].is_monotonic_increasing and last["resets"] == final.bottom_resets > 0
    x, y = final.positions.T
    vx, vy = final.velocities.T
    # series.dat holds 12 significant digits
    assert last["L"] == pytest.approx(np.mean(np.abs(x * vy)), rel=1e-11)
    assert last["L_net"] == pytest.approx(abs(np.mean(x * vy)), rel=1e-9)
    assert last["cm_y"] == pytest.approx(np.mean(y), rel=1e-11)
    assert last["ke"] == pytest.approx(0.5 * np.sum(vx ** 2 + vy ** 2), rel=1e-11)
    assert ref.load_state(run_dir / f"restart.{params.n_steps}.npz", params).step == params.n_steps


def test_lammps_order_verlet_is_symplectic_euler_on_half_step_velocities():
    """With the dashpot fed v(n+1/2), u(n) = v(n) - dt/2 F(n) obeys u += dt F(x, u); x += dt u; walls; bottom."""
    params = SimulationParams(width=6.0, bed_height=6.0, eta=1.0, gravity=0.5)
    verlet = ref.verlet_step(ref.initial_state(params), params)
    half_step = verlet.velocities - 0.5 * params.time_step * verlet.forces
    euler = dataclasses.replace(verlet, velocities=half_step)
    verlet = ref.advance(verlet, params, 400, "verlet")
    euler = ref.advance(euler, params, 400, "symplectic_euler")
    assert verlet.bottom_resets == euler.bottom_resets > 0
    # round-off only (measured 3e-15 in x, 7e-14 in v after 400 steps)
    np.testing.assert_allclose(euler.positions, verlet.positions, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(euler.velocities, verlet.velocities - 0.5 * params.time_step * verlet.forces,
                               rtol=0.0, atol=1e-9)


def test_reference_engine_refuses_the_insitu_structure(tmp_path):
    """The solid structure in situ is the LAMMPS plugin's: refused before any file is written."""
    from lmpgran.errors import ParameterError
    from lmpgran.lifecycle import runner
    params = SimulationParams(width=9.0, bed_height=2.0, run_time=1.0, structure_interval=0.5)
    with pytest.raises(ParameterError, match="structure_interval.*reference engine"):
        runner.run(params, tmp_path, engine="reference", progress=False)
    assert not any(tmp_path.iterdir())
