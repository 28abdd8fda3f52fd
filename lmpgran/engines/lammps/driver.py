"""The two LAMMPS engines of the run lifecycle: in-process (LAMMPS Python module) and the executable.

Both run the identical rendered deck.  ``python`` issues the deck's closing ``run ${n_steps}
upto`` as a sequence of shorter ``run ... upto`` commands so that it can report progress; ``lmp``
starts the executable (optionally under ``mpirun -np N`` or a given launcher such as ``srun``) in
a process group of its own, which ends with lmpgran: SIGTERM to the whole group when lmpgran stops
for any reason it can see (Ctrl-C, SIGTERM, SIGHUP, an error), and the kernel's parent-death
signal when lmpgran is killed outright.  The child also inherits the run lock, so no second
lmpgran can write the same run while any LAMMPS process of it is alive.

Each engine satisfies :class:`lmpgran.lifecycle.engine.Engine`; the lifecycle
(:mod:`lmpgran.lifecycle.runner`) owns the run directory, its status and its manifest.
"""

from __future__ import annotations

import contextlib
import os
import re
import shlex
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

from lmpgran.engines.lammps import deck, lammps_env, plugin
from lmpgran.engines.lammps.process import ProcessGroup
from lmpgran.errors import LammpsError, ParameterError
from lmpgran.io import insitu
from lmpgran.model.bed import Bed
from lmpgran.model.params import SimulationParams

#: wall time aimed at for one chunk of the in-process engine [s]
CHUNK_SECONDS = 2.0
#: steps of the first chunk, before the throughput is known
FIRST_CHUNK_STEPS = 500
#: how often the executable engine looks at its series for progress [s]
POLL_SECONDS = 0.5
#: the rank count in LAMMPS' closing line of a run, 'Loop time of 0.1 on 2 procs for 100 steps ...'
LOOP_TIME_RANKS = re.compile(r"^Loop time of \S+ on (\d+) procs", re.M)


class _LammpsEngine:
    """What both LAMMPS engines share: the plugin, staging and resuming a deck, provenance."""

    directory_suffix = ""
    checkpoint_suffix = ".bin"

    def __init__(self, plugin_file: str | Path | None = None):
        # a relative path is the caller's: the engines run in the run directory
        self._plugin_file = None if plugin_file is None else Path(plugin_file).absolute()
        self.deck_file: Path | None = None

    @property
    def plugin_file(self) -> Path | str:
        """The bottom/reset plugin the decks load (the wheel's, built on first use, unless given)."""
        if self._plugin_file is None:
            self._plugin_file = plugin.ensure_wheel_plugin()
        return self._plugin_file

    def check(self, params: SimulationParams) -> None:
        """Every valid parameter set runs in LAMMPS; the plugin is found (or built) now, so that a cache
        that cannot hold it is refused before anything is written."""
        self.plugin_file

    def stage(self, directory: Path, params: SimulationParams, checkpoint: Path | None, bed: Bed | None = None) -> str:
        """Write the deck and ``bed`` (default the lattice bed of ``params``) that start the run, or the
        deck that resumes it from ``checkpoint``.

        A fresh start uses a deck and bed already in ``directory`` as they are (written by
        ``lmpgran render`` or a Slurm export, perhaps edited by hand); the plugin is then set with
        the deck's ``plugin_file`` variable.
        """
        if checkpoint is None:
            self.deck_file = directory / deck.DECK_NAME
            if not (self.deck_file.exists() and (directory / "bed.data").exists()):
                deck.write_deck_files(directory, params, self.plugin_file, bed)
        else:
            self.deck_file = directory / deck.RESUME_DECK_NAME
            self.deck_file.write_text(deck.render_resume_deck(params, self.plugin_file, checkpoint.name))
        return self.deck_file.name

    def provenance(self, directory: Path) -> dict:
        """LAMMPS version and plugin identity for the manifest."""
        return {"plugin_hash": plugin.source_hash(), "plugin_file": str(self.plugin_file),
                **self._lammps_version(directory)}

    def _lammps_version(self, directory: Path) -> dict:
        return {"lammps_version": lammps_env.lammps_version_string(),
                "lammps_version_date": lammps_env.lammps_version_date()}


class LammpsInProcess(_LammpsEngine):
    """LAMMPS through its Python module, in this process (engine ``python``)."""

    name = "python"

    def checkpoint_readable(self, path: Path, params: SimulationParams) -> bool:
        """Whether LAMMPS reads the restart file ``path`` (one cut short by a crash is not)."""
        lmp = lammps_env.open_lammps()
        try:
            lammps_env.command(lmp, f"read_restart {path}")
            return True
        except LammpsError:
            return False
        finally:
            lmp.close()

    def advance(self, directory: Path, params: SimulationParams, start_step: int, end_step: int,
                progress: Callable[[int], None], hold_fds: Sequence[int] = ()) -> dict:
        """Run the staged deck up to ``end_step`` in chunks of ~CHUNK_SECONDS, reporting each."""
        setup = deck.split_run_command(self.deck_file.read_text())
        with lammps_env.working_directory(directory):
            lmp = lammps_env.open_lammps(log_file="log.lammps")
            try:       # an index variable set first wins over the deck's own
                lammps_env.command(lmp, f"variable plugin_file index {deck.safe_path('plugin_file', self.plugin_file)}")
                lammps_env.command(lmp, setup)
                step, chunk, first = start_step, FIRST_CHUNK_STEPS, True
                while step < end_step:
                    target = min(end_step, step + chunk)
                    tick = time.perf_counter()
                    lammps_env.command(lmp, f"run {target} upto pre {'yes' if first else 'no'} post no")
                    rate = (target - step) / max(time.perf_counter() - tick, 1e-9)
                    step, first, chunk = target, False, max(FIRST_CHUNK_STEPS, int(rate * CHUNK_SECONDS))
                    progress(step)
            finally:
                lmp.close()
        return {}


class LammpsExecutable(_LammpsEngine):
    """The LAMMPS executable as a child process group (engine ``lmp``).

    Parameters
    ----------
    n_procs : MPI ranks, started with ``mpirun -np n_procs`` (ignored with ``launcher``).
    lmp_command : the LAMMPS executable and its leading words (default: the wheel's binary).
    launcher : words put before it, e.g. ``srun --mpi=pmi2 -n 4`` on a Slurm node.
    plugin_file : a bottom/reset plugin built for that LAMMPS (default: the wheel's).
    """

    name = "lmp"

    def __init__(self, n_procs: int = 1, lmp_command: str | Sequence[str] | None = None,
                 launcher: str | Sequence[str] | None = None, plugin_file: str | Path | None = None):
        super().__init__(plugin_file)
        if not (isinstance(n_procs, int) and not isinstance(n_procs, bool) and n_procs >= 1):
            raise ParameterError("n_procs", n_procs, "a whole number >= 1")
        self.n_procs = n_procs
        self._lmp_words = _command("lmp_command", lmp_command)
        self._launcher = _command("launcher", launcher)

    def _lmp(self) -> tuple[list[str], dict | None]:
        """The LAMMPS command and the environment it needs."""
        if self._lmp_words:
            return list(self._lmp_words), None
        return lammps_env.lmp_binary()

    def checkpoint_readable(self, path: Path, params: SimulationParams) -> bool:
        """Whether the executable reads the restart file ``path`` (one serial LAMMPS, a one-line deck)."""
        command, env = self._lmp()
        with tempfile.TemporaryDirectory(prefix="lmpgran-restart-check-") as scratch:
            check, log = Path(scratch) / "in.check", Path(scratch) / "log.check"
            check.write_text(f"read_restart {path.absolute()}\n")
            command += ["-in", str(check), "-log", str(log), "-screen", "none", "-nocite"]
            proc = _start(command, lambda: subprocess.run(command, cwd=scratch, env=env, stdout=subprocess.DEVNULL,
                                                          stderr=subprocess.DEVNULL))
            # a program that is not LAMMPS would otherwise have every good checkpoint called unreadable
            _refuse_unless_lammps_ran(shlex.join(command[:1]), proc.returncode, log)
        return proc.returncode == 0

    def advance(self, directory: Path, params: SimulationParams, start_step: int, end_step: int,
                progress: Callable[[int], None], hold_fds: Sequence[int] = ()) -> dict:
        """Run the staged deck to ``end_step`` (its ``n_steps`` variable) in a child process group;
        report the series' last step."""
        log_name = "log.lammps" if start_step == 0 else f"log.resume-{start_step}.lammps"
        lmp, env = self._lmp()
        command = lmp + ["-in", self.deck_file.name, "-var", "plugin_file", str(self.plugin_file), "-log", log_name,
                         "-screen", "none", "-nocite"]
        if end_step != params.n_steps:
            command += ["-var", "n_steps", str(end_step)]
        launcher = list(self._launcher) if self._launcher else (
            [lammps_env.executable("mpirun"), "-np", str(self.n_procs)] if self.n_procs > 1 else [])
        command = launcher + command
        series, log = directory / "series.dat", directory / log_name
        log.unlink(missing_ok=True)           # LAMMPS writes it anew: its presence tells that LAMMPS ran
        with open(directory / "lmp.out", "ab") as out, contextlib.ExitStack() as stack:
            group = _start(command, lambda: stack.enter_context(
                ProcessGroup(command, cwd=directory, env=env, output=out, hold_fds=hold_fds)))
            while group.poll() is None:
                time.sleep(POLL_SECONDS)
                progress(insitu.last_sample_step(series, start_step))
        if group.returncode != 0:
            raise LammpsError(_lammps_error(log, directory / "lmp.out", group.returncode))
        _refuse_unless_lammps_ran(shlex.join(launcher + lmp), group.returncode, log)
        return {"command": command, "launcher": launcher or None, "n_procs": _ranks_in_log(directory / log_name)}

    def _lammps_version(self, directory: Path) -> dict:
        """The version the executable printed in its log banner (``LAMMPS (22 Jul 2025 - ...)``)."""
        log = directory / "log.lammps"
        first = log.read_text(errors="replace").split("\n", 1)[0].strip() if log.exists() else ""
        return {"lammps_version": first.removeprefix("LAMMPS (").removesuffix(")") if first.startswith("LAMMPS (")
                else None}


def _command(name: str, value: str | Sequence[str] | None) -> tuple[str, ...]:
    """The words of the command ``value``, its program found now: on PATH, or a path taken from the
    current directory (made absolute, as the engine runs in the run directory)."""
    if value is None:
        return ()
    try:
        words = shlex.split(value) if isinstance(value, str) else [str(w) for w in value]
    except ValueError:
        words = []
    if not words or any("\n" in w or "\0" in w for w in words):
        raise ParameterError(name, value, "a command, e.g. 'lmp' or 'srun --mpi=pmi2 -n 4'")
    program = str(Path(words[0]).absolute()) if "/" in words[0] else shutil.which(words[0])
    if program is None or not (os.path.isfile(program) and os.access(program, os.X_OK)):
        missing = f"no executable file {program}" if "/" in words[0] else f"no {words[0]!r} on PATH"
        raise ParameterError(name, value, f"a command whose program can be run ({missing})")
    return (program if "/" in words[0] else words[0], *words[1:])


def _start(command: Sequence[str], start):
    """``start()``, which starts ``command``; an OSError of starting it (no such file, not executable)
    as a LammpsError naming the program."""
    try:
        return start()
    except OSError as exc:
        raise LammpsError(f"cannot start {command[0]}: {exc.strerror or exc}; check the launcher and the LAMMPS "
                          "executable (--launcher, --lmp)") from None


def _refuse_unless_lammps_ran(program: str, code: int, log: Path) -> None:
    """A LammpsError unless LAMMPS wrote ``log`` (its banner, ``LAMMPS (...)``, first): ``program`` (the
    launcher and executable) exited with ``code`` without running LAMMPS."""
    if log.exists():
        with open(log, "rb") as fh:
            if fh.read(8) == b"LAMMPS (":
                return
    raise LammpsError(f"{program} exited with code {code}, but LAMMPS produced no output (no log {log.name}): "
                      "the launcher or the executable ran, but not LAMMPS; check the launcher and the LAMMPS "
                      "executable (--launcher, --lmp)")


def _ranks_in_log(log: Path) -> int | None:
    """The MPI rank count LAMMPS reports in its last ``Loop time of ... on N procs`` line, else None."""
    if not log.exists():
        return None
    counts = LOOP_TIME_RANKS.findall(log.read_text(errors="replace"))
    return int(counts[-1]) if counts else None


def _lammps_error(log: Path, output: Path, code: int) -> str:
    """The ERROR line LAMMPS wrote, else the exit code."""
    for path in (log, output):
        if path.exists():
            errors = [line for line in path.read_text(errors="replace").splitlines() if "ERROR" in line]
            if errors:
                return errors[-1].strip()
    return f"lmp exited with code {code} and wrote no ERROR line"

