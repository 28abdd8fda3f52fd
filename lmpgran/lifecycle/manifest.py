"""manifest.json: what produced a run, where, and what it cost.

One record per run directory, rewritten at the end of every invocation that advanced it: the
versions of lmpgran (and its git commit when it runs from a checkout), of the engine (LAMMPS and
the plugin, or the reference simulator) and of the numerical libraries; the host; and one
segment per invocation with its start step, steps, wall time and atom-steps/s; ``end_step``
is the step the run has reached (``n_steps``, or less for a stopped run).
"""

from __future__ import annotations

import functools
import platform
import socket
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from lmpgran import __version__
from lmpgran.model.params import SimulationParams

#: libraries whose versions are recorded
LIBRARIES = ("numpy", "scipy", "pandas", "pyarrow", "lammps")


@functools.cache
def source_commit() -> str | None:
    """The git commit of the lmpgran checkout this package runs from ('+dirty' if changed), else None."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def library_versions() -> dict[str, str | None]:
    """Installed versions of :data:`LIBRARIES` (None: not installed)."""
    versions = {}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def build_manifest(previous: dict | None, params: SimulationParams, n_atoms: int, engine_name: str,
                   engine_facts: dict, provenance: dict, segment: dict) -> dict:
    """The manifest after one more invocation: ``segment`` appended to the segments of ``previous``.

    ``segment`` holds start_step, steps, wall_time_s [s] and the n_procs asked for; its atom-steps/s
    [1/s], engine, command line and engine facts are added here. The facts win over the segment: the
    executable engine reports the launcher it used and the rank count its LAMMPS log states.
    """
    segments = list(previous.get("segments", [])) if previous else []
    wall = segment["wall_time_s"]
    segments.append({**segment, "engine": engine_name, "command_line": sys.argv,
                     "atom_steps_per_s": n_atoms * segment["steps"] / wall if wall > 0 else 0.0, **engine_facts})
    return {
        "run_id": params.run_id, "lmpgran_version": __version__, "lmpgran_commit": source_commit(),
        "seed": params.seed, "n_atoms": n_atoms, "n_steps": params.n_steps,
        "end_step": segments[-1]["start_step"] + segments[-1]["steps"],
        "wall_time_s": sum(s["wall_time_s"] for s in segments), "atom_steps_per_s": segments[-1]["atom_steps_per_s"],
        "segments": segments, "host": socket.gethostname(), "platform": platform.platform(),
        "python": sys.version.split()[0], "libraries": library_versions(), **provenance,
    }
