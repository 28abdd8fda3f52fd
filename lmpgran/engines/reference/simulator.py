"""Independent NumPy reference simulator of the pipe model (no LAMMPS).

Same model as the LAMMPS deck: unit masses, diameter d, contact force on i
from j while r_ij < d ``F_i = k (d - r_ij) n_ij - eta (v_i - v_j)``, gravity
(0, -g), reflecting side walls tested against the centre at
|x| = ``wall_centre_x``, and the bottom rule: a centre below y = d/2 is
mirrored to y -> d - y and given v_y = V (v_x kept).  Nothing at the top.

Velocity Verlet follows the LAMMPS step order (fix nve, wall/reflect,
bottom/reset, gran/hooke, gravity)::

    v += dt/2 F                     initial_integrate
    x += dt v
    side walls, bottom on x(n+1), v(n+1/2)       post_integrate
    F = contact(x(n+1), v(n+1/2)) + gravity      force, post_force
    v += dt/2 F                     final_integrate

Symplectic (semi-implicit) Euler is ``v += dt F(x, v); x += dt v``, then walls and
bottom; forward Euler ``x += dt v; v += dt F(x, v)`` with both updates from the old state.
Forward Euler gains energy in a contact unless dt < eta/k (its amplification
|1 - dt (eta -+ i omega)|^2 = 1 - 2 eta dt + 2k dt^2 per step); it is offered to measure what
the paper's Euler scheme would do, not for production runs.

Positions and velocities are held as complex numbers x + iy in the hot loop
(one gather per pair serves both components); the state exposes (N, 2)
arrays.  Pairs come from a Verlet list (k-d tree, cutoff d + skin) rebuilt,
as LAMMPS's ``neigh_modify check yes`` does, when some disk has moved more
than skin/2 since the last build (the exact check runs only once the sum of
max |v| dt since the build passes skin/2).  Units: lengths [d], times [tau],
velocities [d/tau], forces [m d/tau^2], with m = 1.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from lmpgran.model.bed import build_bed
from lmpgran.model.params import SimulationParams

#: first and closing kick of each integrator, in units of dt, and whether the drift uses the velocity
#: from before the first kick (forward Euler) or after it
INTEGRATORS = {"verlet": (0.5, 0.5, False), "symplectic_euler": (1.0, 0.0, False), "forward_euler": (1.0, 0.0, True)}
#: default Verlet-list skin, the deck's ``neighbor 0.3 bin`` [d]
DEFAULT_SKIN = 0.3


@dataclass(frozen=True)
class NeighbourList:
    """Pairs i < j within ``d + skin`` of each other at the positions ``built_at``.

    Attributes
    ----------
    first, second : numpy.ndarray
        Indices of the two disks of each pair, shape (P,).
    built_at : numpy.ndarray
        Positions x + iy at the build, shape (N,) complex [d].
    skin : float
        Distance beyond d included in the list [d].
    """

    first: np.ndarray
    second: np.ndarray
    built_at: np.ndarray
    skin: float

    def separations(self, z: np.ndarray) -> np.ndarray:
        """z_first - z_second of every pair (complex [d])."""
        dz = z.take(self.first)
        dz -= z.take(self.second)
        return dz

    def max_displacement(self, z: np.ndarray) -> float:
        """Largest distance a disk of ``z`` (complex [d]) has moved since the build [d]."""
        moved = z - self.built_at
        return float(np.sqrt((moved.real * moved.real + moved.imag * moved.imag).max()))


@dataclass(frozen=True)
class ReferenceState:
    """Complete state of a reference run; arrays are read-only.

    Attributes
    ----------
    positions : numpy.ndarray
        Centres, shape (N, 2) [d].
    velocities : numpy.ndarray
        Velocities at the end of the step, shape (N, 2) [d/tau].
    forces : numpy.ndarray
        Contact + gravity forces of the last evaluation, shape (N, 2) [m d/tau^2]:
        with x(n) and v(n-1/2) for Verlet, with x(n) and v(n) for symplectic Euler.
    step : int
        Steps done since step 0.
    time : float
        Simulated time [tau].
    bottom_resets : int
        Bottom resets since the state was created.
    max_step_displacement : float
        Largest |v| dt of any disk over all drifts so far [d].
    neighbours : NeighbourList
        Verlet list valid for ``positions``.
    """

    positions: np.ndarray
    velocities: np.ndarray
    forces: np.ndarray
    step: int
    time: float
    bottom_resets: int
    max_step_displacement: float
    neighbours: NeighbourList

    @property
    def n_atoms(self) -> int:
        return len(self.positions)


def initial_state(params: SimulationParams, positions: np.ndarray | None = None,
                  velocities: np.ndarray | None = None, skin: float = DEFAULT_SKIN,
                  coulomb_cap: float | None = None) -> ReferenceState:
    """State at step 0: the bed of ``params`` unless positions and velocities are given.

    Parameters
    ----------
    params : SimulationParams
        Model parameters.
    positions, velocities : numpy.ndarray, optional
        Shape (N, 2) [d] and [d/tau]; both or neither.
    skin : float
        Verlet-list skin [d].
    coulomb_cap : float, optional
        See `advance`; applied to the initial forces too.

    Returns
    -------
    ReferenceState
        With forces F(x(0), v(0)) + gravity, as LAMMPS's setup computes them.
    """
    if (positions is None) != (velocities is None):
        raise ValueError("give both positions and velocities, or neither (then the bed of params is used)")
    if positions is None:
        bed = build_bed(params)
        positions, velocities = bed.positions, bed.velocities
    if skin <= 0.0:
        raise ValueError(f"skin = {skin} [d] is refused: expected > 0")
    positions = np.asarray(positions, dtype=np.float64)
    if np.abs(positions[:, 0]).max() > params.wall_centre_x or positions[:, 1].min() < 0.5 * params.diameter:
        raise ValueError("every centre must lie inside the box: |x| <= wall_centre_x = "
                         f"{params.wall_centre_x:g} d and y >= d/2 = {0.5 * params.diameter:g} d")
    z = _as_complex(positions)
    w = _as_complex(velocities)
    neighbours = _build_neighbours(z, params.diameter, skin)
    f = _total_forces(z, w, neighbours, params, coulomb_cap)
    return _freeze(z, w, f, 0, 0.0, 0, 0.0, neighbours)


def advance(state: ReferenceState, params: SimulationParams, n_steps: int = 1,
            integrator: str = "verlet", coulomb_cap: float | None = None) -> ReferenceState:
    """Advance ``state`` by ``n_steps`` steps; ``state`` is left untouched.

    Parameters
    ----------
    state : ReferenceState
        State to start from.
    params : SimulationParams
        Model parameters (dt = ``params.time_step``).
    n_steps : int
        Steps to do (>= 0).
    integrator : {"verlet", "symplectic_euler", "forward_euler"}
        Velocity Verlet in the LAMMPS order, semi-implicit Euler, or forward Euler (see the module notes).
    coulomb_cap : float, optional
        xmu of gran/hooke: cap |F_t| <= xmu |F_n|; None for the exact model.

    Returns
    -------
    ReferenceState
        The state after the last step.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator = {integrator!r} is refused: expected one of {', '.join(INTEGRATORS)}")
    if n_steps < 0:
        raise ValueError(f"n_steps = {n_steps} is refused: expected >= 0")
    dt = params.time_step
    first, closing, drift_before_kick = INTEGRATORS[integrator]
    first_kick, closing_kick = first * dt, closing * dt
    radius = 0.5 * params.diameter
    z = _as_complex(state.positions)
    w = _as_complex(state.velocities)
    f = _as_complex(state.forces)
    neighbours = state.neighbours
    half_skin = 0.5 * neighbours.skin
    # upper bound of the displacement since the build: the exact one is computed only when it passes skin/2
    # (mirroring at a wall never moves a disk away from its build position, which is inside the box)
    moved_bound = neighbours.max_displacement(z)
    resets = state.bottom_resets
    max_speed = 0.0
    for _ in range(n_steps):
        drift = w.copy() if drift_before_kick else w
        w += first_kick * f
        speed = float(np.abs(drift).max())
        max_speed = max(max_speed, speed)
        z += dt * drift
        _reflect_side_walls(z, w, params.wall_centre_x)
        resets += _reset_at_bottom(z, w, radius, params.bottom_velocity)
        moved_bound += speed * dt
        if moved_bound > half_skin:
            moved_bound = neighbours.max_displacement(z)
            if moved_bound > half_skin:
                neighbours = _build_neighbours(z, params.diameter, neighbours.skin)
                moved_bound = 0.0
        f = _total_forces(z, w, neighbours, params, coulomb_cap)
        if closing_kick:
            w += closing_kick * f
    return _freeze(z, w, f, state.step + n_steps, state.time + n_steps * dt, resets,
                   max(state.max_step_displacement, max_speed * dt), neighbours)


def verlet_step(state: ReferenceState, params: SimulationParams) -> ReferenceState:
    """One velocity-Verlet step in the LAMMPS order (see the module docstring)."""
    return advance(state, params, 1, "verlet")


def contact_forces(positions: np.ndarray, velocities: np.ndarray, params: SimulationParams,
                   coulomb_cap: float | None = None) -> np.ndarray:
    """Contact forces on each disk (no gravity), for parity tests against LAMMPS.

    Parameters
    ----------
    positions, velocities : numpy.ndarray
        Shape (N, 2) [d] and [d/tau].
    params : SimulationParams
        Supplies d, k and eta.
    coulomb_cap : float, optional
        xmu of gran/hooke (|F_t| <= xmu |F_n|); None for the exact model.

    Returns
    -------
    numpy.ndarray
        Shape (N, 2) [m d/tau^2].
    """
    z = _as_complex(positions)
    neighbours = _build_neighbours(z, params.diameter, 0.0)
    f = _contact_forces(z, _as_complex(velocities), neighbours, params, coulomb_cap)
    return _as_pairs(f).copy()


def check_displacement(state: ReferenceState, delta_x: float) -> float:
    """The paper's bound: largest displacement of a disk in one step, refused above ``delta_x``.

    Parameters
    ----------
    state : ReferenceState
        End state of a run; its ``max_step_displacement`` covers every step since step 0.
    delta_x : float
        Largest displacement per step allowed [d].

    Returns
    -------
    float
        max over steps and disks of |v| dt [d].

    Raises
    ------
    ValueError
        If the bound is exceeded.
    """
    if state.max_step_displacement > delta_x:
        raise ValueError(f"a disk moved {state.max_step_displacement:.6g} d in one step, more than "
                         f"delta_x = {delta_x:.6g} d: reduce dt")
    return state.max_step_displacement


def observables(state: ReferenceState) -> dict[str, float]:
    """L = sum |x v_y| / N and L_net = |sum x v_y| / N [d^2/tau], cm_y = mean y [d], ke = sum v^2/2 [m d^2/tau^2]."""
    x, y = state.positions.T
    v = state.velocities
    x_vy = x * v[:, 1]
    return {"L": float(np.mean(np.abs(x_vy))), "L_net": float(abs(np.mean(x_vy))), "cm_y": float(np.mean(y)),
            "ke": float(0.5 * np.sum(v * v))}


def save_state(state: ReferenceState, path: str | Path) -> None:
    """Checkpoint ``state`` to an .npz file (written to a temporary name, then moved into place)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, positions=state.positions, velocities=state.velocities, forces=state.forces,
             step=state.step, time=state.time, bottom_resets=state.bottom_resets,
             max_step_displacement=state.max_step_displacement)
    os.replace(tmp, path)


def load_state(path: str | Path, params: SimulationParams, skin: float = DEFAULT_SKIN) -> ReferenceState:
    """The state saved by `save_state`, with its stored forces and a fresh neighbour list."""
    with np.load(path) as saved:
        fresh = initial_state(params, saved["positions"], saved["velocities"], skin=skin)
        forces = np.array(saved["forces"])
        forces.flags.writeable = False
        return dataclasses.replace(fresh, forces=forces, step=int(saved["step"]), time=float(saved["time"]),
                                   bottom_resets=int(saved["bottom_resets"]),
                                   max_step_displacement=float(saved["max_step_displacement"]))


# ----- internals -------------------------------------------------------------

def _as_complex(pairs: np.ndarray) -> np.ndarray:
    """(N, 2) float array as an (N,) complex x + iy (a copy)."""
    return np.ascontiguousarray(pairs, dtype=np.float64).copy().view(np.complex128).reshape(-1)


def _as_pairs(z: np.ndarray) -> np.ndarray:
    """(N,) complex array as an (N, 2) float view."""
    return z.view(np.float64).reshape(-1, 2)


def _freeze(z, w, f, step, time, resets, max_step_displacement, neighbours) -> ReferenceState:
    arrays = [_as_pairs(a) for a in (z, w, f)]
    for a in arrays:
        a.flags.writeable = False
    return ReferenceState(*arrays, step=int(step), time=float(time), bottom_resets=int(resets),
                          max_step_displacement=float(max_step_displacement), neighbours=neighbours)


def _build_neighbours(z: np.ndarray, diameter: float, skin: float) -> NeighbourList:
    pairs = cKDTree(_as_pairs(z)).query_pairs(diameter + skin, output_type="ndarray")
    first, second = (np.ascontiguousarray(pairs[:, c], dtype=np.intp) for c in (0, 1))
    return NeighbourList(first=first, second=second, built_at=z.copy(), skin=skin)


def _contact_forces(z, w, neighbours: NeighbourList, params: SimulationParams,
                    coulomb_cap: float | None = None) -> np.ndarray:
    """Contact force on each disk (complex [m d/tau^2]) from the listed pairs closer than d."""
    dz = neighbours.separations(z)
    r = np.abs(dz)
    touching = (r < params.diameter).nonzero()[0]
    i, j = neighbours.first.take(touching), neighbours.second.take(touching)
    dz, r = dz.take(touching), r.take(touching)
    dw = w.take(i)
    dw -= w.take(j)
    spring = params.k * (params.diameter - r)
    if coulomb_cap is None:
        f_pair = dz * (spring / r)
        f_pair -= params.eta * dw
    else:
        normal = dz / r
        normal_speed = dw.real * normal.real + dw.imag * normal.imag
        tangential_v = dw - normal_speed * normal
        tangential_speed = np.abs(tangential_v)
        friction = np.minimum(coulomb_cap * np.abs(spring - params.eta * normal_speed),
                              params.eta * tangential_speed)
        friction_per_speed = np.divide(friction, tangential_speed, out=np.zeros_like(r),
                                       where=tangential_speed > 0)
        f_pair = (spring - params.eta * normal_speed) * normal - friction_per_speed * tangential_v
    f = np.zeros(len(z), dtype=np.complex128)
    np.add.at(f, i, f_pair)
    np.subtract.at(f, j, f_pair)
    return f


def _total_forces(z, w, neighbours, params, coulomb_cap=None) -> np.ndarray:
    f = _contact_forces(z, w, neighbours, params, coulomb_cap)
    f.imag -= params.gravity
    return f


def _reflect_side_walls(z: np.ndarray, w: np.ndarray, wall_x: float) -> None:
    """fix wall/reflect in place: a centre beyond |x| = wall_x is mirrored and v_x flipped."""
    x = z.real
    if np.abs(x).max() <= wall_x:
        return
    for wall in (-wall_x, wall_x):
        out = x < wall if wall < 0.0 else x > wall
        x[out] = wall - (x[out] - wall)      # LAMMPS's own rounding
        w.real[out] = -w.real[out]


def _reset_at_bottom(z: np.ndarray, w: np.ndarray, radius: float, bottom_velocity: float) -> int:
    """fix bottom/reset in place: a centre below y = radius is mirrored and given v_y = V; returns the count."""
    y = z.imag
    if y.min() >= radius:
        return 0
    low = y < radius
    y[low] = 2.0 * radius - y[low]
    w.imag[low] = bottom_velocity
    return int(np.count_nonzero(low))
