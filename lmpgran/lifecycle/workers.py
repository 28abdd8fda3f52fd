"""The worker processes that run runs side by side (sweeps, searches, studies), one core each.

Workers are spawned, never forked (a fork of a process that may hold LAMMPS or MPI state is
unsafe), and each asks the kernel for SIGTERM when its parent dies: a worker whose sweep or
study process is killed or ended marks its run interrupted (the run lifecycle's SIGTERM
handling) and frees its lock, so the same command resumes it instead of finding it locked by
an orphan.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

from lmpgran.engines.lammps.process import die_with_parent, one_core_environment


def worker_pool(workers: int, max_tasks_per_child: int | None = 1) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes that die with this one.

    ``max_tasks_per_child`` = 1 (default) gives every task a fresh process (LAMMPS instances
    and MPI start clean); None keeps processes for many tasks.  The workers get
    :func:`one_core_environment`.
    """
    one_core_environment()
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               max_tasks_per_child=max_tasks_per_child, initializer=die_with_parent)
