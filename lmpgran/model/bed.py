"""The initial granular bed: a lattice of disks resting on the bottom.

The bed fills the pipe from wall to wall: ``n_columns = floor(a/d)`` columns,
spaced ``(a - d)/(n_columns - 1) >= d`` so that the outer disks touch the side
walls (their centres sit exactly on the wall planes x = +-(a/2 - d/2), never
beyond: a centre beyond a wall is mirrored onto its neighbour and the bed
explodes).  Rows are ``d`` apart (square) or ``sqrt(3)/2 d`` (plus 1e-9 d) apart with every
other row shifted by half a column and one disk shorter (triangular).  Disks
touch and overlap nothing, so the elastic energy at t = 0 is zero.  Initial
velocities are Gaussian with the std ``initial_velocity`` and break the
left-right symmetry of the perfect lattice.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lmpgran.model.params import SimulationParams


@dataclass(frozen=True)
class Bed:
    """Positions [d] and velocities [d/tau] of the N disks, shape (N, 2) each."""

    positions: np.ndarray
    velocities: np.ndarray

    @property
    def n_atoms(self) -> int:
        return len(self.positions)


def build_bed(params: SimulationParams) -> Bed:
    """Lay out the bed described by ``params`` and draw its initial velocities."""
    d = params.diameter
    n_col = params.n_columns
    spacing = (params.width - d) / (n_col - 1) if n_col > 1 else 0.0
    x_left = -params.wall_centre_x
    # triangular rows: sqrt(3)/2 d apart, so that neighbours in adjacent rows are at least d
    # apart (exactly d when the column spacing is d), plus 1e-9 d so that rounding never makes
    # them overlap (gran/hooke would then damp their velocities)
    row_gap = (np.sqrt(0.75) * d if n_col > 1 else d) * (1.0 + 1e-9)
    rows = []
    for j in range(params.n_rows):
        if params.bed_layout == "square":
            y = 0.5 * d + j * d
            xs = x_left + spacing * np.arange(n_col)
        else:
            y = 0.5 * d + j * row_gap
            if j % 2 == 0 or n_col == 1:
                xs = x_left + spacing * np.arange(n_col)
            else:
                xs = x_left + spacing * (np.arange(n_col - 1) + 0.5)
        rows.append(np.column_stack([xs, np.full(len(xs), y)]))
    positions = np.vstack(rows)
    rng = np.random.default_rng(params.seed)
    velocities = rng.normal(0.0, params.initial_velocity, size=positions.shape)
    return Bed(positions=positions, velocities=velocities)


def elastic_energy(positions: np.ndarray, diameter: float, k: float) -> float:
    """Sum over overlapping pairs of k/2 (d - r)^2 [m d^2/tau^2] (brute-force free, via a k-d tree)."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(positions).query_pairs(diameter * (1.0 - 1e-12), output_type="ndarray")
    if len(pairs) == 0:
        return 0.0
    r = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    return float(0.5 * k * np.sum((diameter - r) ** 2))


def write_data_file(bed: Bed, params: SimulationParams, path: str | Path) -> None:
    """Write the bed as a LAMMPS data file for ``atom_style sphere`` (z = 0, no spin)."""
    d = params.diameter
    top = float(bed.positions[:, 1].max()) + d
    n = bed.n_atoms
    ids = np.arange(1, n + 1)
    lines = [
        "lmpgran initial bed (atom_style sphere: id type diameter density x y z)",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
        f"{-0.5 * params.width:.17g} {0.5 * params.width:.17g} xlo xhi",
        f"0 {top:.17g} ylo yhi",
        "-0.5 0.5 zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    # density is a placeholder: the deck sets every mass to 1 after reading
    lines += [f"{i} 1 {d:.17g} 1 {x:.17g} {y:.17g} 0" for i, (x, y) in zip(ids, bed.positions)]
    lines += ["", "Velocities", ""]
    lines += [f"{i} {vx:.17g} {vy:.17g} 0 0 0 0" for i, (vx, vy) in zip(ids, bed.velocities)]
    Path(path).write_text("\n".join(lines) + "\n")
