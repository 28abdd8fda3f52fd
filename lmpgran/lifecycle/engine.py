"""What the run lifecycle asks of an engine, and the engines it knows by name.

The lifecycle (:mod:`lmpgran.lifecycle.runner`) owns everything common to every run: the
directory and its lock, params.json, status.json, which checkpoint to resume from, the manifest
and the Parquet exports.  An engine only integrates: it stages a fresh start or a resume, advances
to the end while reporting the step reached, and says what produced the numbers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Protocol, Sequence

from lmpgran.errors import ParameterError
from lmpgran.model.bed import Bed
from lmpgran.model.params import SimulationParams

ENGINES = ("python", "lmp", "reference")


class Engine(Protocol):
    """An engine of the run lifecycle."""

    #: the engine's name in status.json and the manifest ('python', 'lmp', 'reference')
    name: str
    #: appended to the run id to name the run directory ('' for LAMMPS)
    directory_suffix: str
    #: extension of its checkpoints, ``restart.<step><suffix>`` ('.bin', '.npz')
    checkpoint_suffix: str

    def check(self, params: SimulationParams) -> None:
        """Raise ParameterError for parameters this engine cannot run (before anything is written)."""

    def checkpoint_readable(self, path: Path, params: SimulationParams) -> bool:
        """Whether the checkpoint ``path`` can be resumed from (one cut short by a crash cannot)."""

    def stage(self, directory: Path, params: SimulationParams, checkpoint: Path | None, bed: Bed | None = None) -> str:
        """Write what a fresh start (``checkpoint`` None; from ``bed``, default the lattice of ``params``)
        or a resume needs; return a label for status.json."""

    def advance(self, directory: Path, params: SimulationParams, start_step: int, end_step: int,
                progress: Callable[[int], None], hold_fds: Sequence[int] = ()) -> dict:
        """Integrate from ``start_step`` to ``end_step``, calling ``progress(step)`` on the way.

        ``end_step`` is ``params.n_steps`` or, for a run stopped on the way, a multiple of
        ``params.restart_every`` below it: the engine leaves a checkpoint there.  Child processes
        inherit ``hold_fds`` (the run lock).  Returns facts for the manifest.
        """

    def provenance(self, directory: Path) -> dict:
        """Versions and options that produced the run, for the manifest."""


def make_engine(name: str, n_procs: int = 1, **options) -> Engine:
    """The engine called ``name``.

    Parameters
    ----------
    name : 'python' (LAMMPS in this process), 'lmp' (the executable) or 'reference' (NumPy).
    n_procs : MPI ranks, 'lmp' only.
    options : passed to the engine: ``plugin_file``, ``lmp_command``, ``launcher`` (lmp),
        ``coulomb_cap`` (reference).
    """
    if name not in ENGINES:
        raise ParameterError("engine", name, "one of " + ", ".join(ENGINES))
    if name != "lmp" and n_procs != 1:
        raise ParameterError("n_procs", n_procs, "1, except with the lmp engine (a whole number >= 1)")
    if name == "reference":
        from lmpgran.engines.reference.driver import ReferenceEngine
        return ReferenceEngine(**options)
    from lmpgran.engines.lammps.driver import LammpsExecutable, LammpsInProcess
    return LammpsExecutable(n_procs, **options) if name == "lmp" else LammpsInProcess(**options)
