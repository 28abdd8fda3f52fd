"""LAMMPS text dumps of the pipe (``id x y z vx vy vz``, sorted by id)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .params import SimulationParams

DUMP_COLUMNS = ("id", "x", "y", "z", "vx", "vy", "vz")


@dataclass(frozen=True)
class Frame:
    """One snapshot of the pipe, atoms in id order.

    Attributes
    ----------
    step : int
        Time step of the snapshot.
    ids : numpy.ndarray
        Atom ids, shape (N,), ascending.
    positions : numpy.ndarray
        Centres (x, y), shape (N, 2) float64 [d]; x = 0 is the pipe's axis, y = 0 the bottom.
    velocities : numpy.ndarray
        (v_x, v_y), shape (N, 2) float64 [d/tau].
    box : numpy.ndarray
        [[xlo, xhi], [ylo, yhi]] of the simulation box [d].
    """

    step: int
    ids: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    box: np.ndarray

    @property
    def n_atoms(self) -> int:
        return len(self.ids)


def append_frame(path: str | Path, step: int, positions: np.ndarray, velocities: np.ndarray,
                 params: SimulationParams) -> None:
    """Append one frame in the format of the deck's dump (10 significant digits).

    The box is the pipe, x in [-a/2, a/2], y from 0 to just above the highest disk [d].
    """
    n = len(positions)
    top = float(positions[:, 1].max()) + params.diameter if n else params.diameter
    table = np.column_stack([np.arange(1, n + 1), positions[:, 0], positions[:, 1], np.zeros(n),
                             velocities[:, 0], velocities[:, 1], np.zeros(n)])
    header = (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff fm pp\n"
              f"{-0.5 * params.width:.16e} {0.5 * params.width:.16e}\n0.0 {top:.16e}\n-0.5 0.5\n"
              f"ITEM: ATOMS {' '.join(DUMP_COLUMNS)}\n")
    with open(path, "a") as fh:
        fh.write(header)
        np.savetxt(fh, table, fmt=["%d"] + ["%.10g"] * 6)


def truncate_dump(path: Path, before_step: int) -> None:
    """Cut a LAMMPS text dump at the first frame whose timestep is >= ``before_step``."""
    with open(path, "rb+") as fh:
        while True:
            start = fh.tell()
            line = fh.readline()
            if not line:
                return
            if line.startswith(b"ITEM: TIMESTEP"):
                step_line = fh.readline()
                if not step_line.strip() or int(step_line) >= before_step:
                    fh.truncate(start)
                    return
