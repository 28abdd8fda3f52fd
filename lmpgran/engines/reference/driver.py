"""The NumPy reference simulator as an engine of the run lifecycle (engine ``reference``).

It writes what the LAMMPS deck writes, in the same formats: ``series.dat`` (the columns of the
deck's fix ave/time), ``profile.dat`` (fix ave/chunk), ``dump.lammpstrj`` and checkpoints
``restart.<step>.npz`` at the deck's restart interval and at the end.  Runs go to
``<run id>-reference`` (the exact model) or ``<run id>-reference-xmu<cap>`` (with gran/hooke's
Coulomb cap, as the statistical cross-check runs it).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from lmpgran import __version__
from lmpgran.engines.reference import simulator
from lmpgran.engines.reference.simulator import ReferenceState
from lmpgran.errors import ParameterError
from lmpgran.io import dumps, insitu
from lmpgran.model.bed import Bed, build_bed, write_data_file
from lmpgran.model.params import SimulationParams

#: steps advanced between looks at the clock before the throughput is known
FIRST_CHUNK_STEPS = 500


class ReferenceEngine:
    """The reference simulator in a run directory.

    Parameters
    ----------
    coulomb_cap : xmu of gran/hooke's cap ``|F_t| <= xmu |F_n|``; None (default) for the exact model.
    """

    name = "reference"
    checkpoint_suffix = ".npz"

    def __init__(self, coulomb_cap: float | None = None):
        self.coulomb_cap = coulomb_cap
        self.directory_suffix = "-reference" + ("" if coulomb_cap is None else f"-xmu{coulomb_cap:g}")
        self._state: ReferenceState | None = None
        self._checked: tuple[Path, ReferenceState] | None = None

    def check(self, params: SimulationParams) -> None:
        """Refuse the in-situ solid structure: it is measured by the LAMMPS plugin's compute solid/atom."""
        if params.structure_interval:
            raise ParameterError("structure_interval", params.structure_interval,
                                 "0 with the reference engine (the in-situ solid structure is LAMMPS's, by the "
                                 "plugin's compute solid/atom; for the reference engine set dump_interval and let "
                                 "lmpgran analyze measure it from the dump)")

    def checkpoint_readable(self, path: Path, params: SimulationParams) -> bool:
        """Whether ``path`` loads as a checkpoint of ``params`` (kept for :meth:`stage`)."""
        try:
            self._checked = (path, simulator.load_state(path, params))
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return False
        return True

    def stage(self, directory: Path, params: SimulationParams, checkpoint: Path | None, bed: Bed | None = None) -> str:
        """The state to start from: the checkpoint, else ``bed`` (default the lattice bed of ``params``),
        written as bed.data."""
        if checkpoint is not None:
            if self._checked is None or self._checked[0] != checkpoint:
                self.checkpoint_readable(checkpoint, params)
            self._state = self._checked[1]
        else:
            bed = bed if bed is not None else build_bed(params)
            write_data_file(bed, params, directory / "bed.data")
            self._state = simulator.initial_state(params, bed.positions, bed.velocities,
                                                  coulomb_cap=self.coulomb_cap)
        return "reference"

    def advance(self, directory: Path, params: SimulationParams, start_step: int, end_step: int,
                progress: Callable[[int], None], hold_fds: Sequence[int] = ()) -> dict:
        """Advance to ``end_step``, writing every sample, profile, frame and checkpoint on its step.

        Returns the paper's displacement bound reached, ``max_step_displacement`` = max |v| dt [d].
        """
        state = self._state
        sample_every, dump_every = params.sample_every, params.dump_every
        restart_every, profile_every = params.restart_every, params.profile_every
        series_file, profile_file = directory / "series.dat", directory / "profile.dat"
        if not series_file.exists():
            series_file.write_text("# reference engine: the columns of the deck's fix ave/time\n"
                                   + insitu.SERIES_HEADER)
        if profile_every and not profile_file.exists():
            profile_file.write_text("# reference engine: the format of the deck's fix ave/chunk\n"
                                    + insitu.PROFILE_HEADER)
        chunk = FIRST_CHUNK_STEPS
        with open(series_file, "a") as series:
            while True:
                if state.step % sample_every == 0:
                    obs = simulator.observables(state)
                    series.write(insitu.format_series_row(state.step, obs["L"], obs["L_net"], obs["cm_y"],
                                                          obs["ke"], state.bottom_resets))
                    series.flush()
                if profile_every and state.step % profile_every == 0:
                    with open(profile_file, "a") as profile:
                        profile.write(insitu.format_profile_sample(state.step, state.positions, state.velocities,
                                                                   params.diameter))
                if dump_every and state.step % dump_every == 0:
                    dumps.append_frame(directory / "dump.lammpstrj", state.step, state.positions,
                                       state.velocities, params)
                if state.step % restart_every == 0 and state.step > 0:
                    simulator.save_state(state, directory / f"restart.{state.step}.npz")
                if state.step >= end_step:
                    break
                events = [end_step, state.step + chunk] + [
                    (state.step // every + 1) * every
                    for every in (sample_every, profile_every, dump_every, restart_every) if every]
                state = simulator.advance(state, params, min(events) - state.step, coulomb_cap=self.coulomb_cap)
                progress(state.step)
        simulator.save_state(state, directory / f"restart.{state.step}.npz")
        self._state = state
        return {"max_step_displacement": state.max_step_displacement}

    def provenance(self, directory: Path) -> dict:
        """What produced the numbers: this simulator and its options."""
        return {"reference_engine": f"lmpgran {__version__} NumPy reference", "coulomb_cap": self.coulomb_cap,
                "numpy_version": np.__version__}
