"""Run segments, the unit of work of every study, and how a planner asks for them.

A stage of a study is a planner: a replay of its search over the run directories on disk that
either has its result or raises :class:`Pending` with the run segments (:class:`Task`) it needs
next.  An executor (:mod:`lmpgran.campaign.executors`) runs them and asks again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from lmpgran.lifecycle import runner
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams


@dataclass(frozen=True)
class Task:
    """A run to advance: its parameters, where it lives, and the time to stop at (None: its end)."""

    params: SimulationParams
    runs_root: str
    until: float | None
    kind: str                  # what the run is to its stage, e.g. "calibration", "width", "narrow", "point"
    engine: str = "python"     # as for lmpgran.lifecycle.runner.run

    @property
    def run_dir(self) -> RunDirectory:
        return RunDirectory.for_params(self.params, self.runs_root, self.engine)

    def end_reached(self) -> int | None:
        """The step the run has reached, if that is the task's end or beyond; else None."""
        reached = runner.reached_step(self.run_dir)
        return reached if reached is not None and reached >= runner.stop_step(self.params, self.until) else None

    def shortfall(self) -> str | None:
        """None if the run has reached the task's end, else what its status says instead (the test
        an executor makes of a task, whatever its launcher reported)."""
        if self.end_reached() is not None:
            return None
        status = self.run_dir.status()
        return (f"its run is {status['state']} at step {status.get('step', 0)} of "
                f"{runner.stop_step(self.params, self.until)}" + (f": {status['error']}" if status.get("error") else ""))


class Pending(Exception):
    """Raised inside a replay when runs it needs have not reached the step asked for."""

    def __init__(self, *tasks: Task):
        super().__init__(f"{len(tasks)} run segment(s) pending")
        self.tasks = tasks


def advanced(params: SimulationParams, runs_root: str | Path, until: float | None, kind: str) -> tuple[RunDirectory, int]:
    """The run directory of ``params`` and the step it has reached, if that is ``until`` [tau] (None:
    its end), else raise Pending with its task."""
    task = Task(params, str(runs_root), until, kind)
    reached = task.end_reached()
    if reached is None:
        raise Pending(task)
    return task.run_dir, reached


def planned(kind: str) -> Callable[[SimulationParams, Path, float | None], RunDirectory]:
    """A planner's way to get a run to a time (lmpgran.campaign.calibrate.Advance): its directory if it
    has got there, else Pending with its task (of ``kind``)."""
    def advance(params: SimulationParams, runs_root: Path, until: float | None) -> RunDirectory:
        return advanced(params, runs_root, until, kind)[0]
    return advance
