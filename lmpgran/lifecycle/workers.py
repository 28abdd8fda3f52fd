"""The worker processes that run runs side by side (sweeps, searches, studies), one core each.

Workers are spawned, never forked (a fork of a process that may hold LAMMPS or MPI state is
unsafe), and each asks the kernel for SIGTERM when its parent dies: a worker whose sweep or
study process is killed or ended marks its run interrupted (the run lifecycle's SIGTERM
handling) and frees its lock, so the same command resumes it instead of finding it locked by
an orphan.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

from lmpgran import notes
from lmpgran.engines.lammps.process import die_with_parent, one_core_environment


def run_task(values: dict, runs_root: str, until: float | None = None, engine: str = "python") -> str | None:
    """A worker's task: the run of ``values`` (SimulationParams as a dict) advanced to ``until``
    [tau] (None: its end) under ``runs_root``; returns the error text, or None when it got there.

    It lives here, beside the pool, so that a spawned worker imports the run lifecycle alone:
    a task of a campaign module would make every worker import it, and with it pandas and
    pyarrow (~0.5-1 s of each task's process).
    """
    from lmpgran.errors import LmpgranError
    from lmpgran.lifecycle import runner
    from lmpgran.model.params import SimulationParams

    try:
        runner.run(SimulationParams.from_mapping(values), runs_root, engine=engine, progress=False, until=until)
    except LmpgranError as exc:        # the caller records it and goes on
        return str(exc)
    except Exception as exc:
        return f"{type(exc).__name__}: {exc}"
    return None


def _start_worker() -> None:
    """A worker's first act: die with the parent, show notes as the parent does, and leave the
    parent's process group (a terminal's Ctrl-C then reaches the parent alone, which decides what
    it stops: :func:`lmpgran.campaign.tasks.run_tasks`)."""
    die_with_parent()
    notes.install_if_asked()
    os.setpgrp()


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes that die with this one, a fresh process per task
    (LAMMPS instances and MPI start clean).

    The workers get :func:`one_core_environment` and show notes as this process does
    (:mod:`lmpgran.notes`).
    """
    one_core_environment()
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               max_tasks_per_child=1, initializer=_start_worker)
