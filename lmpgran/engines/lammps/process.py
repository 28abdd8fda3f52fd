"""A child process group that cannot outlive lmpgran.

The child starts a session of its own (so a terminal's Ctrl-C reaches lmpgran, which then ends
the group) with the kernel's parent-death signal set to SIGTERM (Linux ``prctl``): if lmpgran
is killed outright (SIGKILL), the child gets SIGTERM, and ``mpirun``/``srun`` pass it on to their
ranks.  Leaving the ``with`` block for any reason but the child's own exit sends SIGTERM to the
whole group, then SIGKILL after ``grace`` seconds.  The child ignores SIGXFSZ, as lmpgran itself does.

Also the environment of a process that is one core (:func:`one_core_environment`).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
from pathlib import Path
from typing import IO, Sequence

#: what keeps a run's process on its one core: OpenBLAS's thread pool (one thread per core, which
#: numpy starts at its import, ~0.06 s) is of no use to a run, which does no linear algebra
ONE_CORE_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1"}

#: prctl option that sets the signal a process gets when its parent thread dies (linux/prctl.h)
_PR_SET_PDEATHSIG = 1


def one_core_environment() -> None:
    """Put :data:`ONE_CORE_ENVIRONMENT` into ``os.environ`` where the user has not set it: for
    this process if numpy is not imported yet, and for every process started after."""
    for name, value in ONE_CORE_ENVIRONMENT.items():
        os.environ.setdefault(name, value)


def die_with_parent() -> None:
    """Have the kernel send this process SIGTERM when its parent thread dies (Linux ``prctl``).

    Runs in a child between fork and exec, or first thing in a worker process.
    """
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)


def _child_setup() -> None:
    """In the child between fork and exec: die with lmpgran, and ignore SIGXFSZ as Python does, so
    that a write past the file size limit (``ulimit -f``) fails with EFBIG instead of killing the
    child: its output then stops short, which the run's check of its outputs names."""
    die_with_parent()
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


class ProcessGroup:
    """``with ProcessGroup(command, ...) as group``: a child in a process group of its own.

    Parameters
    ----------
    command : the program and its arguments.
    cwd, env : working directory and environment (None: this process's).
    output : file receiving the child's stdout and stderr.
    hold_fds : file descriptors the child inherits (e.g. the run lock, held while it lives).
    grace : seconds between SIGTERM and SIGKILL when the group is ended [s].
    """

    def __init__(self, command: Sequence[str], cwd: Path, env: dict | None, output: IO[bytes],
                 hold_fds: Sequence[int] = (), grace: float = 5.0):
        self.command, self.cwd, self.env, self.output = list(command), cwd, env, output
        self.hold_fds, self.grace = tuple(hold_fds), grace
        self.proc: subprocess.Popen | None = None

    def __enter__(self) -> "ProcessGroup":
        self.proc = subprocess.Popen(self.command, cwd=self.cwd, env=self.env, stdout=self.output,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True,
                                     pass_fds=self.hold_fds, preexec_fn=_child_setup)
        return self

    def poll(self) -> int | None:
        return self.proc.poll()

    @property
    def returncode(self) -> int | None:
        return self.proc.returncode

    def end(self) -> None:
        """SIGTERM to the whole group; SIGKILL to what is left of it after ``grace`` seconds; reap the child."""
        self._signal_group(signal.SIGTERM)
        try:
            self.proc.wait(timeout=self.grace)
        except subprocess.TimeoutExpired:
            pass
        self._signal_group(signal.SIGKILL)        # members of the group may outlive its leader
        self.proc.wait()

    def _signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None or self.proc.poll() is None:
            self.end()
