"""e' measured the way the paper defines e: a head-on collision of two disks, in LAMMPS.

docs/model.md §2: the closed form e = exp(-pi eta / sqrt(2k - eta^2)) is exact for the continuous
contact; the time-discrete contact at the production dt differs slightly (the dashpot sees the
half-step velocity), and analyses report against the value measured here.  The contact starts
half-way through a step (a step landing on r = d to rounding would let the dashpot act one extra
step at zero overlap).

e' depends only on k, eta, dt and d (the mass is 1), so :func:`cached_inelasticity` measures it
once per such set and keeps it in ``inelasticity.json`` under the lmpgran cache directory
(:func:`lmpgran.engines.lammps.plugin.cache_dir`); analyses take it as an input.
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from lmpgran.engines.lammps.plugin import cache_dir, writable_cache_dir
from lmpgran.engines.lammps.session import lammps_session
from lmpgran.errors import ParameterError
from lmpgran.model.bed import Bed
from lmpgran.model.params import SimulationParams, params_argument

#: closing speed of the two disks [d/tau] (e is independent of it in this linear model)
APPROACH_SPEED = 1.0
#: whole steps of free flight before the contact
APPROACH_STEPS = 100
#: the cache of measured e', in the lmpgran cache directory
CACHE_FILE = "inelasticity.json"


def measured_inelasticity(params: SimulationParams, plugin_file: str | Path | None = None) -> float:
    """e' = 1 - e of a head-on pair with the k, eta, d and dt of ``params`` (no gravity, far from walls)."""
    d = params.diameter
    probe = params.replace(width=max(params.width, 30.0 * d), gravity=0.0, run_time=1.0, dump_interval=0.0,
                           profile_interval=0.0, sample_interval=min(params.sample_interval, 1.0),
                           restart_interval=max(params.restart_interval, 1.0))
    approach = APPROACH_STEPS + 0.5                              # contact half-way through a step
    half = 0.5 * (d + approach * probe.time_step * APPROACH_SPEED)
    bed = Bed(positions=np.array([[-half, 10.0 * d], [half, 10.0 * d]]),
              velocities=np.array([[0.5 * APPROACH_SPEED, 0.0], [-0.5 * APPROACH_SPEED, 0.0]]))
    steps = APPROACH_STEPS + int(np.ceil(4.0 * probe.contact_time / probe.time_step))
    with lammps_session(probe, bed, plugin_file=plugin_file) as session:
        session.run(steps)
        v = session.velocities()
    restitution = -(v[0, 0] - v[1, 0]) / APPROACH_SPEED
    return float(1.0 - restitution)


def inelasticity_key(params: SimulationParams) -> str:
    """The cache key of e': k [m/tau^2], eta [1/tau], dt [tau] and d [d] of ``params``, exactly (repr)."""
    return f"k={params.k!r} eta={params.eta!r} dt={params.time_step!r} diameter={params.diameter!r}"


def cached_inelasticity(params: SimulationParams, plugin_file: str | Path | None = None) -> float:
    """e' of :func:`measured_inelasticity`, measured once per (k, eta, dt, d) and then read from the cache.

    The cache is ``$LMPGRAN_CACHE/inelasticity.json`` (default ``~/.cache/lmpgran``), one entry per
    :func:`inelasticity_key`.  An unreadable cache, or an entry that is not an e' in [0, 1), is
    measured again and rewritten; a cache that cannot be written is left as it is, with a warning
    (e' is then measured on every call).  Writers replace the file atomically after merging what
    is there, so parallel runs lose no entry but may measure the same key twice.
    """
    params = params_argument(params)
    path = cache_dir() / CACHE_FILE
    key = inelasticity_key(params)
    stored = _stored_inelasticity(_read_cache(path).get(key))
    if stored is not None:
        return stored
    value = measured_inelasticity(params, plugin_file)
    try:
        directory = writable_cache_dir()
    except ParameterError as exc:
        warnings.warn(f"e' is not cached: {exc}", stacklevel=2)
        return value
    entries = _read_cache(path)
    entries[key] = {"k": params.k, "eta": params.eta, "dt": params.time_step, "diameter": params.diameter,
                    "inelasticity": value}
    with tempfile.NamedTemporaryFile("w", dir=directory, suffix=".tmp", delete=False) as fh:
        json.dump(entries, fh, indent=1, sort_keys=True)
    os.replace(fh.name, path)
    return value


def _stored_inelasticity(entry) -> float | None:
    """The e' of a cache entry if it holds one (a number in [0, 1)), else None."""
    value = entry.get("inelasticity") if isinstance(entry, dict) else None
    if isinstance(value, (int, float)) and not isinstance(value, bool) and 0.0 <= value < 1.0:
        return float(value)
    return None


def _read_cache(path: Path) -> dict:
    try:
        entries = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return entries if isinstance(entries, dict) else {}
