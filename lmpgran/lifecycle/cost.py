"""What runs cost: atom-steps, the throughput runs measured, and the plan line a command prints first.

The throughput of a runs tree is the median atom-steps/s [1/s per core] its manifests
recorded; before any run has measured one, :data:`ASSUMED_THROUGHPUT` stands in, and the plan
line says which of the two it used.
"""

from __future__ import annotations

from pathlib import Path

from lmpgran.errors import InputFileError
from lmpgran.io.jsonfile import NUMBER, read_json
from lmpgran.model.params import SimulationParams

#: atom-steps/s per core assumed for an estimate before a run has measured one [1/s]
ASSUMED_THROUGHPUT = 3e7
#: the newest manifests a throughput is the median of
MANIFESTS_READ = 100


def atom_steps(params: SimulationParams, from_step: int = 0) -> float:
    """Disks x steps of ``params`` from ``from_step`` to its end [-]."""
    return float(params.n_disks) * max(params.n_steps - from_step, 0)


def measured_throughput(root: str | Path) -> tuple[float, bool]:
    """(median atom-steps/s of the newest manifests under ``root``, True), else (:data:`ASSUMED_THROUGHPUT`, False)."""
    paths = list(Path(root).rglob("manifest.json")) if Path(root).is_dir() else []
    paths.sort(key=lambda path: path.stat().st_mtime, reverse=True)
    rates = []
    for path in paths[:MANIFESTS_READ]:
        try:
            rate = read_json(path, "", {"atom_steps_per_s": NUMBER})["atom_steps_per_s"]
        except InputFileError:
            continue                    # an unreadable manifest is refused where its run is read, not here
        if rate > 0:
            rates.append(float(rate))
    rates.sort()
    return (rates[len(rates) // 2], True) if rates else (ASSUMED_THROUGHPUT, False)


def duration_text(seconds: float) -> str:
    """``seconds`` as s, min or h."""
    if seconds < 1:
        return "under 1 s"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def plan_text(what: str, total_atom_steps: float, workers: int, rate: float, measured: bool,
              bound: bool = False) -> str:
    """'plan: <what>: A atom-steps, ~T on W cores at R atom-steps/s each (measured|assumed)'."""
    about = "at most " if bound else "~"
    seconds = total_atom_steps / rate / max(workers, 1)
    return (f"plan: {what}: {about}{total_atom_steps:.3g} atom-steps, {about if seconds >= 1 else ''}"
            f"{duration_text(seconds)} on {workers} core{'s' * (workers != 1)} at "
            f"{rate:.3g} atom-steps/s each ({'measured by earlier runs' if measured else 'assumed: no run measured yet'})")
