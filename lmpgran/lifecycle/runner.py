"""The life of one run, the same for every engine: lock, params, resume, advance, outputs, manifest.

:func:`run` finds (or makes) the directory of a parameter set under a runs root;
:func:`run_directory` continues a directory that is already staged (what a Slurm array task
does with an exported point).  Both then:

1. return at once if status.json says complete (or stopped at or after the step asked for);
2. take the directory's lock (a second process is refused; the lock passes to LAMMPS child
   processes, so it stays held while any of them lives);
3. write params.json once (a directory holding other parameters is refused); a packed run (one
   thinned by ``lmpgran pack`` or a stage: its checkpoints or outputs dropped) is first emptied, to
   run again from its start (the same run to round-off, see below);
4. resume from the latest readable checkpoint before which the outputs lack no sample (an
   unreadable one, e.g. cut short by a crash, is renamed ``*.unreadable``), dropping series and
   profile samples and dump frames from its step on; without one, start afresh (from the lattice
   bed, or the last frame of the run ``start_from`` names: :func:`initial_bed`) and remove the
   outputs of any earlier attempt;
5. let the engine advance to ``n_steps`` (or, asked to stop ``until`` a time, to the checkpoint
   at or after it: :func:`stop_step`), with a progress bar, status.json updated as steps
   complete and only the latest KEPT_RESTARTS checkpoints kept;
6. on Ctrl-C, SIGTERM or SIGHUP mark the run interrupted, on an error (also of step 7) failed, with
   the message;
7. check that the in-situ files and the dump reach ``end_step`` (a write that failed, e.g. on a full
   disk or past the file size limit, or an engine that wrote nothing, fails the run);
8. at the end keep the latest checkpoint, write the manifest (:mod:`lmpgran.lifecycle.manifest`)
   and mark the run complete, or **stopped** at its step when it was asked to stop before
   ``n_steps``.  The Parquet tables are left to the first reader (:mod:`lmpgran.lifecycle.rundir`).

A stopped run is whole up to its step (in-situ files, manifest) and continues from its
checkpoint when it is run again with a later ``until`` or none.  A run continued from a
checkpoint is the same run to round-off, not bit for bit (LAMMPS rebuilds its neighbour
lists there), so a run stopped at 2000 tau and continued differs in its last digits after
2000 tau from one run straight through; the stop steps are part of how a run was made and
the manifest lists them (``segments``).
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from lmpgran.errors import ParameterError, RunInterrupted, RunOutputError, path_argument
from lmpgran.io import insitu
from lmpgran.lifecycle.engine import ENGINES, Engine, make_engine
from lmpgran.lifecycle.manifest import build_manifest
from lmpgran.lifecycle.progress import ProgressView
from lmpgran.lifecycle.rundir import INSITU_TEXT_FILES, RunDirectory, write_failure
from lmpgran.model.bed import Bed
from lmpgran.model.params import SimulationParams, params_argument

__all__ = ["ENGINES", "RunResult", "initial_bed", "reached_step", "run", "run_directory", "stop_step"]

#: checkpoints kept while a run goes on (the latest may be cut short by a crash)
KEPT_RESTARTS = 2
#: outputs of an earlier attempt that a fresh start must not append to
STALE_OUTPUTS = (*INSITU_TEXT_FILES, "dump.lammpstrj")
#: least time between two status.json updates while running [s]
STATUS_SECONDS = 1.0
#: signals that end a run as interrupted
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


@dataclass(frozen=True)
class RunResult:
    """A run that reached the step asked for: its directory and what it cost."""

    run_dir: RunDirectory
    wall_time: float      # [s] of this invocation (0 when nothing had to run)
    steps_done: int       # steps integrated by this invocation
    already_done: bool    # the run was complete (or stopped at or after the step asked for): nothing ran
    end_step: int         # the step the run has reached (params.n_steps when complete)


def stop_step(params: SimulationParams, until: float | None) -> int:
    """The step a run asked to stop at time ``until`` [tau] ends at.

    The first multiple of ``restart_interval`` at or after ``until`` (so that a checkpoint is
    there to continue from), at most ``n_steps``; ``n_steps`` for ``until`` None.
    """
    if until is None:
        return params.n_steps
    if not (isinstance(until, (int, float)) and not isinstance(until, bool) and until > 0 and math.isfinite(until)):
        raise ParameterError("until", until, "a time > 0 [tau], or None for the whole run")
    every = params.restart_every
    return min(params.n_steps, -(-params.steps(until) // every) * every)


def run(params: SimulationParams, runs_root: str | Path = "runs", engine: str | Engine = "python",
        n_procs: int = 1, progress: bool | None = None, until: float | None = None) -> RunResult:
    """Run (or resume, or find finished) the simulation of ``params`` in ``<runs_root>/<run id>``.

    Parameters
    ----------
    engine : 'python' (LAMMPS Python module, in this process), 'lmp' (the executable), 'reference'
        (the NumPy reference simulator; its runs live in ``<run id>-reference``), or an engine
        made by :func:`lmpgran.lifecycle.engine.make_engine`.
    n_procs : MPI ranks for the 'lmp' engine named by string (``mpirun -np n_procs``); an engine object
        carries its own.
    progress : True a progress bar, False none, None (default) a bar on a terminal and a line every
        30 s elsewhere (:mod:`lmpgran.lifecycle.progress`).
    until : stop at this time [tau] (at the checkpoint at or after it, :func:`stop_step`) and
        mark the run stopped; None (default) runs to ``params.run_time``.
    """
    params = params_argument(params)
    runs_root = path_argument("runs_root", runs_root, "the directory of run directories")
    if isinstance(engine, str):
        engine = make_engine(engine, n_procs)
    run_dir = RunDirectory.for_params(params, runs_root, engine)
    return _live(run_dir, params, engine, getattr(engine, "n_procs", 1), progress, stop_step(params, until))


def run_directory(path: str | Path, engine: str | Engine = "python", n_procs: int = 1,
                  progress: bool | None = None, until: float | None = None) -> RunResult:
    """Run, resume or find finished the run directory ``path``, whose params.json says what to run."""
    if isinstance(engine, str):
        engine = make_engine(engine, n_procs)
    run_dir = RunDirectory(path)
    params = run_dir.params()
    return _live(run_dir, params, engine, getattr(engine, "n_procs", 1), progress, stop_step(params, until))


def reached_step(run_dir: RunDirectory) -> int | None:
    """The step a complete or stopped run has reached, else None."""
    status = run_dir.status()
    return int(status["step"]) if status["state"] in ("complete", "stopped") else None


def _live(run_dir: RunDirectory, params: SimulationParams, engine: Engine, n_procs: int,
          progress: bool | None, end_step: int) -> RunResult:
    reached = reached_step(run_dir)
    if reached is not None and reached >= end_step:
        return RunResult(run_dir, 0.0, 0, already_done=True, end_step=reached)
    engine.check(params)
    n_atoms = params.n_disks
    # a new run's start bed is checked before anything is written
    bed = initial_bed(params, run_dir.path.parent, engine) if not run_dir.restart_files() else None
    with run_dir.lock() as lock_fd, _write_failures_named(run_dir):
        reached = reached_step(run_dir)
        if reached is not None and reached >= end_step:     # done by another process while we waited
            return RunResult(run_dir, 0.0, 0, already_done=True, end_step=reached)
        if run_dir.clear_packed():          # its checkpoints or outputs were dropped: from its start again
            bed = initial_bed(params, run_dir.path.parent, engine)
        run_dir.write_params(params)
        start_step, checkpoint = _resume_point(run_dir, params, engine)
        run_dir.remove_caches()
        if start_step > end_step:       # a longer run was cut off past end_step: its checkpoint is the stop
            run_dir.set_status("stopped", step=start_step, engine=engine.name)
            return RunResult(run_dir, 0.0, 0, already_done=True, end_step=start_step)
        if checkpoint is None and bed is None:         # its checkpoints were unreadable: a fresh start
            bed = initial_bed(params, run_dir.path.parent, engine)
        label = engine.stage(run_dir.path, params, checkpoint, bed)
        status = {"engine": engine.name, "deck": label, "pid": os.getpid(), "host": socket.gethostname()}
        run_dir.set_status("running", step=start_step, **status)
        started = time.perf_counter()
        try:
            with _stop_signals_interrupt(), _Progress(run_dir, params, n_atoms, start_step, status,
                                                      progress) as report:
                facts = engine.advance(run_dir.path, params, start_step, end_step, report, hold_fds=(lock_fd,))
            run_dir.check_outputs(params, end_step)
            wall = time.perf_counter() - started
            run_dir.prune_restarts(keep=1)          # the latest checkpoint, for continuing by hand
            steps_done = end_step - start_step
            run_dir.write_manifest(build_manifest(
                run_dir.manifest() if (run_dir / "manifest.json").exists() else None, params, n_atoms, engine.name,
                facts, engine.provenance(run_dir.path),
                {"start_step": start_step, "steps": steps_done, "wall_time_s": wall, "n_procs": n_procs}))
            run_dir.set_status("complete" if end_step == params.n_steps else "stopped", step=end_step,
                               engine=engine.name)
        except KeyboardInterrupt:
            _mark(run_dir, "interrupted", status)
            raise
        except OSError as exc:
            error = _write_failure(run_dir, exc)
            _mark(run_dir, "failed", status, error=str(error))
            raise error from None
        except Exception as exc:
            _mark(run_dir, "failed", status, error=str(exc))
            raise
    return RunResult(run_dir, wall, steps_done, already_done=False, end_step=end_step)


def initial_bed(params: SimulationParams, runs_root: str | Path, engine: str | Engine = "python") -> Bed | None:
    """The bed a fresh run of ``params`` starts from: the last dumped frame of the complete run that
    ``params.start_from`` names, under ``runs_root`` and made by the same engine; None (the lattice
    of ``params``) when it names none.  ParameterError when that run cannot give the bed."""
    if not params.start_from:
        return None
    from lmpgran.io.dumps import last_frame        # pandas: not for every run's process

    start = RunDirectory.for_run_id(params.start_from, runs_root, engine)
    state = start.status()["state"]
    if state != "complete":
        raise ParameterError("start_from", params.start_from, f"a complete run under {runs_root} ({start.path} is {state})")
    pipe = start.params()
    if (pipe.width, pipe.diameter, pipe.n_disks) != (params.width, params.diameter, params.n_disks):
        raise ParameterError("start_from", params.start_from,
                             f"a run of the same pipe: width {params.width:g} d, diameter {params.diameter:g} d and "
                             f"{params.n_disks} disks (it has {pipe.width:g} d, {pipe.diameter:g} d, {pipe.n_disks})")
    dump = start / "dump.lammpstrj"
    last = last_frame(dump) if pipe.dump_interval and dump.exists() else None
    if last is None:
        raise ParameterError("start_from", params.start_from, f"a run with dumped frames ({start.path} has none)")
    return Bed(positions=last.positions, velocities=last.velocities)


def _write_failure(run_dir: RunDirectory, exc: OSError) -> RunOutputError:
    """An OSError of a write of lmpgran's own during a run (the reference engine's outputs, a deck,
    status.json, the manifest) as a RunOutputError naming its cause (a full disk, the file size limit)."""
    failed = Path(exc.filename) if exc.filename else run_dir.path
    return RunOutputError(f"{failed}: {exc.strerror}: {write_failure(failed, exc.errno)}, then run the same command "
                          "again to resume the run")


@contextlib.contextmanager
def _write_failures_named(run_dir: RunDirectory):
    """An OSError of the block as :func:`_write_failure`'s one-line error."""
    try:
        yield
    except OSError as exc:
        raise _write_failure(run_dir, exc) from None


def _mark(run_dir: RunDirectory, state: str, status: dict, **info) -> None:
    """status.json of a run that ended early: ``state`` at its series' last step; left as it is when even
    that cannot be written (a full disk), where it reads as interrupted once the lock is gone."""
    with contextlib.suppress(OSError):
        run_dir.set_status(state, step=insitu.last_sample_step(run_dir / "series.dat"), **status, **info)


def _resume_point(run_dir: RunDirectory, params: SimulationParams, engine: Engine) -> tuple[int, Path | None]:
    """The latest readable checkpoint before which every output is whole, and its step (outputs cut
    back to it), else (0, None) (outputs removed)."""
    for step, checkpoint in run_dir.restart_files():
        if checkpoint.suffix != engine.checkpoint_suffix or run_dir.short_output(params, step - 1) is not None:
            continue        # resumed there, the outputs would miss the samples they lost before it
        if not engine.checkpoint_readable(checkpoint, params):
            checkpoint.rename(checkpoint.with_name(checkpoint.name + ".unreadable"))
            continue
        run_dir.truncate_outputs(before_step=step)
        return step, checkpoint
    for stale in STALE_OUTPUTS:
        (run_dir / stale).unlink(missing_ok=True)
    return 0, None


class _Progress:
    """The engine's ``progress(step)``: throttled status.json, restart pruning, and the progress view
    (:class:`~lmpgran.lifecycle.progress.ProgressView`: a bar on a terminal, lines elsewhere, off when
    ``enabled`` is False)."""

    def __init__(self, run_dir: RunDirectory, params: SimulationParams, n_atoms: int, start_step: int,
                 status: dict, enabled: bool | None):
        self.run_dir, self.params, self.n_atoms, self.status = run_dir, params, n_atoms, status
        self.start_step, self.started = start_step, time.perf_counter()
        self.last_status = self.started
        self.view = ProgressView(params.n_steps, start_step, "step", f"run {params.run_id}", enabled)

    def __enter__(self) -> "_Progress":
        return self

    def __call__(self, step: int) -> None:
        now = time.perf_counter()
        if now - self.last_status >= STATUS_SECONDS or step >= self.params.n_steps:
            self.run_dir.set_status("running", step=step, **self.status)
            self.run_dir.prune_restarts(keep=KEPT_RESTARTS)
            self.last_status = now
        if step > self.view.n:
            rate = (step - self.start_step) / max(now - self.started, 1e-9)
            self.view.update_to(step, f"t={step * self.params.time_step:.1f} tau, "
                                      f"{rate * self.n_atoms:.3g} atom-steps/s")

    def __exit__(self, *exc) -> None:
        self.view.close()


@contextlib.contextmanager
def _stop_signals_interrupt():
    """SIGTERM and SIGHUP raise :class:`RunInterrupted` (like Ctrl-C) while a run advances.

    Only the main thread can take signals; elsewhere this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise RunInterrupted(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, interrupt) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
