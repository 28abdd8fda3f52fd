"""Trajectories of LAMMPS and the NumPy reference continued from one identical state.

:func:`trajectory_parity` warms a dense bed up in LAMMPS until bottom kicks are under way, then
continues both engines from that state (the reference with gran/hooke's cap, and exactly); the
positions agree until round-off, amplified by the chaotic dynamics, reaches POSITION_TOLERANCE.

Units: lengths [d], times [tau], velocities [d/tau], forces [m d/tau^2], m = 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lmpgran.engines.lammps.session import lammps_session
from lmpgran.engines.reference import simulator
from lmpgran.errors import ParameterError
from lmpgran.model.bed import Bed, build_bed
from lmpgran.model.params import SimulationParams
from lmpgran.validation.forces import FORCE_TOLERANCE, GRAN_HOOKE_XMU, relative_difference

#: largest max_i |x_LAMMPS - x_reference| accepted by :func:`trajectory_parity` [d]
POSITION_TOLERANCE = 1e-8
#: steps over which the positions must stay within POSITION_TOLERANCE
MIN_HORIZON_STEPS = 1000


@dataclass(frozen=True, eq=False)
class TrajectoryParity:
    """Positions of LAMMPS and the reference continued from one state.

    Attributes
    ----------
    n_atoms, warmup_steps, n_steps : int
        Disks, LAMMPS steps run to reach the start state, steps compared.
    warmup_resets : int
        Bottom resets in LAMMPS during the warm-up.
    start_force_difference : float
        max_i |F_L,i - F_R,i| / max_i |F_R,i| of the forces both engines start with [-]
        (LAMMPS's setup vs the capped reference's initial state).
    steps : numpy.ndarray
        Steps (from the common start) at which the engines were compared, shape (K,).
    max_position_difference : numpy.ndarray
        max_i |x_L,i - x_R,i| [d] at ``steps``, reference with the gran/hooke cap.
    max_position_difference_exact : numpy.ndarray
        The same with the exact (uncapped) reference [d].
    max_velocity_difference : numpy.ndarray
        max_i |v_L,i - v_R,i| [d/tau] at ``steps``, capped reference.
    resets_lammps, resets_reference : numpy.ndarray
        Bottom resets since the start at ``steps`` (capped reference), shape (K,).
    horizon, horizon_exact : int or None
        First compared step where the difference exceeds ``tolerance``; None if it never
        did within ``n_steps``.
    growth_rate : float
        Exponential growth rate of the capped difference, fitted between 1e-13 d and 1e-4 d
        [1/tau] (nan if too few points).
    e_folding_steps : float
        1 / (growth_rate dt): steps per factor e of growth.
    tolerance : float
        [d].
    min_steps : int
        Steps the positions must stay within ``tolerance``.
    passed : bool
        ``n_steps >= min_steps``, the start forces agree to FORCE_TOLERANCE, the capped
        difference stays <= ``tolerance`` for the first ``min_steps`` steps and both engines
        count the same bottom resets there.
    """

    n_atoms: int
    warmup_steps: int
    n_steps: int
    warmup_resets: int
    start_force_difference: float
    steps: np.ndarray
    max_position_difference: np.ndarray
    max_position_difference_exact: np.ndarray
    max_velocity_difference: np.ndarray
    resets_lammps: np.ndarray
    resets_reference: np.ndarray
    horizon: int | None
    horizon_exact: int | None
    growth_rate: float
    e_folding_steps: float
    tolerance: float
    min_steps: int
    passed: bool

    def difference_at(self, step: int) -> float:
        """Capped position difference at the last compared step <= ``step`` [d]."""
        index = int(np.searchsorted(self.steps, step, side="right")) - 1
        if index < 0:
            raise ValueError(f"step = {step} is refused: expected >= {int(self.steps[0])}")
        return float(self.max_position_difference[index])


def _growth_rate(steps: np.ndarray, difference: np.ndarray, dt: float) -> float:
    """Slope of ln(difference) vs time where 1e-13 < difference < 1e-4 [1/tau] (nan if < 3 points)."""
    usable = (difference > 1e-13) & (difference < 1e-4)
    if np.count_nonzero(usable) < 3:
        return float("nan")
    slope = np.polyfit(steps[usable] * dt, np.log(difference[usable]), 1)[0]
    return float(slope)


def trajectory_parity(params: SimulationParams, n_steps: int = 2000, warmup_steps: int = 400,
                      check_every: int = 10, tolerance: float = POSITION_TOLERANCE,
                      min_steps: int = MIN_HORIZON_STEPS,
                      plugin_file: str | Path | None = None) -> TrajectoryParity:
    """Continue LAMMPS and the reference from one state of the deck's bed and compare positions.

    LAMMPS runs the bed of ``params`` for ``warmup_steps`` steps (bottom kicks start at once
    in a bed resting on the bottom).  Its x(n), v(n) (sorted by id) are written to a new data
    file and a fresh LAMMPS session starts from them, so that both engines compute the first
    force from the same x and v, F(x(n), v(n)) + gravity: LAMMPS at its setup, the reference in
    :func:`lmpgran.engines.reference.simulator.initial_state` (recomputed with the gran/hooke cap).  Continuing
    the warm-up session instead would carry F(x(n), v(n-1/2)), a different state.  Both engines
    then advance in chunks of ``check_every`` steps and are compared after each chunk.

    Parameters
    ----------
    params : SimulationParams
        A dense bed: the default width 9, bed height 30 is the paper's narrow pipe.
    n_steps : int
        Steps compared after the common start.
    warmup_steps : int
        LAMMPS steps from the initial bed to the common start.
    check_every : int
        Steps between comparisons.
    tolerance : float
        Largest accepted max_i |x_L,i - x_R,i| [d].
    min_steps : int
        Steps over which the positions must stay within ``tolerance``.
    plugin_file : path, optional
        bottom/reset plugin (built for the wheel by default).

    Returns
    -------
    TrajectoryParity
    """
    if n_steps < 1 or check_every < 1 or warmup_steps < 0:
        raise ParameterError("n_steps", n_steps, f">= 1, with check_every = {check_every} >= 1 and "
                             f"warmup_steps = {warmup_steps} >= 0")
    if params.start_from:
        raise ParameterError("start_from", params.start_from, "empty: the trajectories start from the lattice bed")
    start_bed = build_bed(params)
    with lammps_session(params, start_bed, plugin_file=plugin_file) as warmup:
        warmup.run(warmup_steps)
        positions, velocities = warmup.positions(), warmup.velocities()
        warmup_resets = warmup.bottom_resets()
    start = Bed(positions=positions, velocities=velocities)
    capped = simulator.initial_state(params, positions, velocities, coulomb_cap=GRAN_HOOKE_XMU)
    exact = simulator.initial_state(params, positions, velocities)
    steps, dx, dx_exact, dv, resets_l, resets_r = [], [], [], [], [], []
    with lammps_session(params, start, plugin_file=plugin_file) as lammps:
        lammps.run(0)                   # LAMMPS's setup: F(x, v) + gravity
        start_force_difference = relative_difference(lammps.forces(), capped.forces)
        done = 0
        while done < n_steps:
            chunk = min(check_every, n_steps - done)
            lammps.run(chunk)
            capped = simulator.advance(capped, params, chunk, coulomb_cap=GRAN_HOOKE_XMU)
            exact = simulator.advance(exact, params, chunk)
            done += chunk
            x_l, v_l = lammps.positions(), lammps.velocities()
            steps.append(done)
            dx.append(np.linalg.norm(x_l - capped.positions, axis=1).max())
            dx_exact.append(np.linalg.norm(x_l - exact.positions, axis=1).max())
            dv.append(np.linalg.norm(v_l - capped.velocities, axis=1).max())
            resets_l.append(lammps.bottom_resets())
            resets_r.append(capped.bottom_resets)
    steps, dx, dx_exact, dv = (np.array(a) for a in (steps, dx, dx_exact, dv))
    resets_l, resets_r = np.array(resets_l), np.array(resets_r)

    def horizon(diff):
        beyond = np.flatnonzero(diff > tolerance)
        return int(steps[beyond[0]]) if len(beyond) else None

    h, h_exact = horizon(dx), horizon(dx_exact)
    dt = params.time_step
    rate = _growth_rate(steps, dx, dt)
    within = steps <= min_steps
    passed = (n_steps >= min_steps and (h is None or h > min_steps) and start_force_difference <= FORCE_TOLERANCE
              and bool(np.array_equal(resets_l[within], resets_r[within])))
    return TrajectoryParity(
        n_atoms=start.n_atoms, warmup_steps=warmup_steps, n_steps=n_steps, warmup_resets=warmup_resets,
        start_force_difference=start_force_difference,
        steps=steps, max_position_difference=dx, max_position_difference_exact=dx_exact,
        max_velocity_difference=dv, resets_lammps=resets_l, resets_reference=resets_r,
        horizon=h, horizon_exact=h_exact, growth_rate=rate,
        e_folding_steps=float(1.0 / (rate * dt)) if rate > 0 else float("nan"),
        tolerance=tolerance, min_steps=min_steps, passed=passed)
