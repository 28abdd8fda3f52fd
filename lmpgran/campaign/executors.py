"""Executors: what runs the tasks a planner asks for (:mod:`lmpgran.campaign.tasks`), then asks again.

- :class:`LocalWorkers`: ``workers`` spawned processes on this machine;
- :class:`JobSteps`: inside a Slurm allocation (``sbatch``/``salloc`` with N tasks), each task one
  job step (``srun``), N at a time: no queue wait between rounds, nothing run on the login node;
- :class:`SlurmWaves`: each round of tasks one job array, waited for, then a replay.

Local workers and job steps are given a task only when one is free, so nothing waits queued:
the first Ctrl-C (SIGINT) starts no further task and lets the running ones end, the second
stops them too (each marks its run interrupted).  The same study resumes under any executor.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import shlex
import subprocess
import sys
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from lmpgran.campaign import store
from lmpgran.campaign.tasks import Task
from lmpgran.errors import LmpgranError, ParameterError
from lmpgran.lifecycle.workers import run_task, worker_pool

#: the error of a task whose worker process died under it
WORKER_DIED = ("the worker process running this run died (crash, kill or out of memory); run the same command "
               "again to resume it")

#: look(ids of the running runs) -> the tasks to give out; on_done(task, error or None)
Look = Callable[[set[str]], list[Task]]
OnDone = Callable[[Task, "str | None"], None]


@dataclass(frozen=True)
class LocalWorkers:
    """``workers`` processes on this machine, one core each."""

    workers: int
    mode = "local"

    @property
    def cores(self) -> int:
        return self.workers

    def run(self, look: Look, on_done: OnDone, directory: Path, say: Callable[[str], None] = print) -> None:
        """Run what ``look`` asks for until it asks for nothing and nothing runs (:func:`_run_loop`)."""
        _run_loop(look, on_done, _ProcessLauncher(self.workers), say)


@dataclass(frozen=True)
class JobSteps:
    """Inside a Slurm allocation: every task a job step of one task and one core, ``ntasks`` at a time."""

    ntasks: int
    lmpgran_command: str = f"{shlex.quote(sys.executable)} -m lmpgran.cli"
    mode = "job steps"

    @property
    def cores(self) -> int:
        return self.ntasks

    def run(self, look: Look, on_done: OnDone, directory: Path, say: Callable[[str], None] = print) -> None:
        """As LocalWorkers.run; each step's output goes to ``directory``/steps/<run id>.out."""
        _run_loop(look, on_done, _StepLauncher(self.ntasks, self.lmpgran_command, Path(directory) / store.STEPS_DIR), say)

    @classmethod
    def of_allocation(cls) -> "JobSteps | None":
        """The job steps of the Slurm allocation this process runs in (SLURM_JOB_ID, SLURM_NTASKS), else None."""
        if not os.environ.get("SLURM_JOB_ID") or not os.environ.get("SLURM_NTASKS"):
            return None
        try:
            ntasks = int(os.environ["SLURM_NTASKS"])
        except ValueError:
            raise ParameterError("SLURM_NTASKS", os.environ["SLURM_NTASKS"], "a whole number >= 1") from None
        if ntasks < 1:
            raise ParameterError("SLURM_NTASKS", ntasks, "a whole number >= 1")
        return cls(ntasks)


@dataclass(frozen=True)
class SlurmWaves:
    """Every round of tasks one Slurm job array, ``run_wave(tasks, wave_dir, wave)`` (e.g.
    :func:`lmpgran.campaign.slurm.run_wave`, which waits for it), then a replay."""

    run_wave: Callable[[list[Task], Path, int], object]
    mode = "slurm"
    cores = None             # as many as the queue gives

    def run(self, look: Look, on_done: OnDone, directory: Path, say: Callable[[str], None] = print) -> None:
        """Waves into ``directory``/waves/<n>, numbered on from those already there; each task is
        judged by its run (Task.shortfall), whatever the array's exit codes."""
        waves = Path(directory) / store.WAVES_DIR
        for wave in itertools.count(store.waves_in(directory)):
            tasks = look(set())
            if not tasks:
                return
            self.run_wave(tasks, waves / str(wave), wave)
            for task in tasks:
                shortfall = task.shortfall()
                on_done(task, None if shortfall is None else f"after Slurm wave {wave}, {shortfall}")


class _ProcessLauncher:
    """Tasks in spawned worker processes (lmpgran.lifecycle.workers)."""

    def __init__(self, workers: int):
        self.workers, self.pool = workers, worker_pool(workers)

    def submit(self, task: Task) -> Future:
        return self.pool.submit(run_task, task.params.to_dict(), task.runs_root, task.until, task.engine)

    def renew(self) -> None:
        """A fresh pool after a worker died (the broken one has stopped every worker: wait for them)."""
        self.pool.shutdown(wait=True)
        self.pool = worker_pool(self.workers)

    def terminate(self) -> None:
        for child in multiprocessing.active_children():
            child.terminate()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class _StepLauncher:
    """Tasks as job steps: ``srun`` of ``lmpgran run <run directory> [--until t]`` on one core each."""

    def __init__(self, ntasks: int, lmpgran_command: str, log_dir: Path):
        self.workers, self.command, self.log_dir = ntasks, lmpgran_command, log_dir
        self.pool, self.steps = ThreadPoolExecutor(ntasks), set()

    def submit(self, task: Task) -> Future:
        task.run_dir.write_params(task.params)          # lmpgran run <directory> reads what to run from it
        return self.pool.submit(self._step, task)

    def _step(self, task: Task) -> str | None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log = self.log_dir / f"{task.params.run_id}.out"
        command = ["srun", "--ntasks=1", "--cpus-per-task=1", "--exclusive", "--kill-on-bad-exit=1",
                   *shlex.split(self.command), "run", str(Path(task.run_dir.path).absolute()), "--no-progress",
                   *([] if task.until is None else ["--until", repr(float(task.until))])]
        with open(log, "w") as out:
            try:
                step = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                        start_new_session=True)     # a terminal's Ctrl-C is lmpgran's to decide
            except FileNotFoundError:
                return "srun not found: job steps need Slurm's srun on PATH"
            self.steps.add(step)
            code = step.wait()
            self.steps.discard(step)
        shortfall = task.shortfall()
        if shortfall is None:
            return None
        tail = log.read_text(errors="replace").strip().splitlines()[-3:]
        return f"job step exited {code}, {shortfall}" + (f" ({' | '.join(tail)}; log {log})" if tail else "")

    def renew(self) -> None:            # a thread pool does not break
        pass

    def terminate(self) -> None:
        for step in list(self.steps):
            step.terminate()            # srun ends its step on SIGTERM

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def _run_loop(look: Look, on_done: OnDone, launcher, say: Callable[[str], None]) -> None:
    """Give out what ``look`` asks for, ``launcher.workers`` at a time, until it asks for nothing and
    nothing runs.

    ``look`` is asked again after every task that ends; ``on_done(task, error)`` hears of each
    (error None, or its text) before that.  A worker that dies fails its task with WORKER_DIED;
    the tasks its broken pool stopped are given out again.  An exception from ``on_done`` or
    ``look`` stops giving out tasks and, once the running ones have ended, is raised.
    """
    running: dict[str, tuple[Task, Future, int | None]] = {}
    try:
        while True:
            for task in look(set(running))[: launcher.workers - len(running)]:
                started = _mtime(task.run_dir.path / "status.json")
                running[task.params.run_id] = (task, launcher.submit(task), started)
            if not running:
                return
            done, _ = wait([future for _, future, _ in running.values()], return_when=FIRST_COMPLETED)
            if any(isinstance(future.exception(), BrokenProcessPool) for future in done):
                launcher.renew()
                ended, running = list(running.values()), {}
                for task, error in _after_broken_pool(ended):
                    on_done(task, error)
                continue
            for run_id, (task, future, _) in list(running.items()):
                if future in done:
                    del running[run_id]
                    on_done(task, future.result())
    except KeyboardInterrupt:
        _stop(running, launcher, say)
        raise
    finally:
        launcher.close()


def _after_broken_pool(ended: list[tuple[Task, Future, int | None]]) -> list[tuple[Task, str | None]]:
    """(task, error) for on_done of the tasks that were running when a worker died: WORKER_DIED for
    the one whose worker died (its run left "running"), their own result for those that ended
    first.  Those that never started, or that the broken pool stopped (run marked interrupted),
    are left out to be given out again, unless none had started at all (the pool runs nothing)."""
    results = []
    for task, future, started in ended:
        if not isinstance(future.exception(), BrokenProcessPool):
            results.append((task, future.result(), "ended"))
        elif _mtime(task.run_dir.path / "status.json") == started:
            results.append((task, None, "unstarted"))
        elif _stopped_cleanly(task):
            results.append((task, None, "stopped"))
        else:
            results.append((task, WORKER_DIED, "died"))
    if all(kind == "unstarted" for _, _, kind in results):
        return [(task, WORKER_DIED) for task, _, _ in results]
    return [(task, error) for task, error, kind in results if kind in ("ended", "died")]


def _stopped_cleanly(task: Task) -> bool:
    """The run's own process marked it interrupted (a run left "running" by a killed process reads as
    interrupted too, with a note)."""
    status = task.run_dir.status()
    return status["state"] == "interrupted" and "note" not in status


def _stop(running: dict, launcher, say: Callable[[str], None]) -> None:
    """After a first Ctrl-C: wait for the running tasks; after a second, stop them (SIGTERM: each marks
    its run interrupted)."""
    if not running:
        return
    say(f"lmpgran: interrupted: no further run starts; waiting for the {len(running)} running to end "
        "(Ctrl-C again stops them; the same command resumes)")
    try:
        wait([future for _, future, _ in running.values()])
    except KeyboardInterrupt:
        launcher.terminate()
        wait([future for _, future, _ in running.values()])


def _mtime(path: Path) -> int | None:
    return path.stat().st_mtime_ns if path.exists() else None


#: one of the executors above
Executor = LocalWorkers | JobSteps | SlurmWaves

#: the cores a plan counts on for Slurm waves (the queue gives as many as it has)
WAVE_CORES = 2


def cores_of(executor: Executor) -> int:
    """The runs ``executor`` runs at once, as a plan counts them: its workers or tasks, WAVE_CORES for waves."""
    return executor.cores or WAVE_CORES


def failed(task: Task, error: str, fix: str = "fix it and run the same command again to resume") -> LmpgranError:
    """The error of a stage whose run ``task`` failed with ``error``: the run, what it is, and ``fix``."""
    p = task.params
    return LmpgranError(f"{task.kind} run {p.run_id} (b = {p.bed_height:g} d, a = {p.width:g} d, eta = {p.eta:g}, "
                        f"g = {p.gravity:.4g}) failed: {error}; {fix}")
