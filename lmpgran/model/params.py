"""Parameters of one simulation of the pipe model, validated on construction.

Units are LAMMPS ``lj`` units with particle mass m = 1 and diameter d (default
1): lengths in [d], times in [tau], velocities in [d/tau], g in [d/tau^2],
k in [m/tau^2], eta in [1/tau].  Derived values (restitution, contact time,
default time step, particle count) are computed here and nowhere else.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import os
import re
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from lmpgran.errors import LimitError, ParameterError
from lmpgran.model import contact

BED_LAYOUTS = ("square", "triangular")
#: fewest time steps per contact accepted; velocity Verlet on the contact
#: oscillator is stable up to dt < t_c * 2/pi, accuracy needs far more steps
MIN_STEPS_PER_CONTACT = 10
DEFAULT_STEPS_PER_CONTACT = 50
#: most time steps of a run and of every output interval: the deck's ``run N upto`` from step 0 and
#: the N of fix ave/time, fix ave/chunk, restart and dump are 32-bit ints in LAMMPS (MAXSMALLINT)
MAX_STEPS = 2**31 - 1
#: default most disks of one run: LAMMPS needs ~0.7 KiB per disk (measured: 2.6e5 disks, 258 MiB),
#: rendering the bed ~0.4 KiB, so 10^6 disks take ~1 GiB and several runs side by side fit a
#: 24 GiB machine; the paper's largest bed has 8000 disks
DEFAULT_MAX_DISKS = 1_000_000
#: environment variable overriding DEFAULT_MAX_DISKS
MAX_DISKS_VARIABLE = "LMPGRAN_MAX_DISKS"
#: most rows of d x d cells the in-situ profile covers above the bed: LAMMPS sets up every row of
#: its range on each profile sample (8 bytes and a few ns per row)
MAX_PROFILE_EXTRA_ROWS = 10**6
#: the in-situ profile reaches this many ballistic heights V^2/(2g) above the bed: a disk that high
#: needs 10 V, the kinetic energy of 100 disks leaving the bottom
PROFILE_BALLISTIC_HEIGHTS = 100
#: largest parameter or sweep file read [bytes]; such files are a few hundred bytes
MAX_INPUT_BYTES = 1 << 20


def _param(default, unit: str, doc: str, kind: str, **bounds):
    return field(default=default, metadata={"unit": unit, "doc": doc, "kind": kind, **bounds})


@dataclass(frozen=True)
class SimulationParams:
    """One point of the model: geometry, contact law, drive and run control."""

    width: float = _param(9.0, "d", "pipe width a (side-wall surfaces at x = +-a/2)", "float", min_excl=0.0)
    bed_height: float = _param(30.0, "d", "initial bed height b (rows of the lattice = round(b/d))", "float", min_excl=0.0)
    eta: float = _param(1.0, "1/tau", "dashpot coefficient on the full relative velocity", "float", min_incl=0.0)
    k: float = _param(8000.0, "m/tau^2", "normal spring constant (8000: docs/model.md §3)", "float", min_excl=0.0)
    diameter: float = _param(1.0, "d", "particle diameter d (mass is always 1)", "float", min_excl=0.0)
    bottom_velocity: float = _param(2.0, "d/tau", "V: vertical velocity a particle leaves the bottom with", "float", min_excl=0.0)
    gravity: float = _param(0.003, "d/tau^2", "g: gravitational acceleration, pointing to -y", "float", min_incl=0.0)
    dt: float | None = _param(None, "tau", "time step, refused above t_c/10", "float_or_none", min_excl=0.0)
    run_time: float = _param(100.0, "tau", "simulated time of the run", "float", min_excl=0.0)
    sample_interval: float = _param(0.05, "tau", "interval of the in-situ series L, CM, KE", "float", min_excl=0.0)
    profile_interval: float = _param(1.0, "tau", "interval of the in-situ row profile, rounded to a whole number "
                                     "of sample_interval (0: none)", "float", min_incl=0.0)
    dump_interval: float = _param(0.0, "tau", "interval of trajectory dumps (0: no dumps)", "float", min_incl=0.0)
    restart_interval: float = _param(50.0, "tau", "interval of restart files", "float", min_excl=0.0)
    seed: int = _param(1, "-", "seed of the initial velocities", "int", min_incl=1, max_incl=2**31 - 1)
    bed_layout: str = _param("square", "-", "initial lattice of the bed: " + " or ".join(BED_LAYOUTS), "choice", choices=BED_LAYOUTS)
    initial_velocity: float = _param(0.01, "d/tau", "std of the random initial velocity components", "float", min_incl=0.0)
    structure_interval: float = _param(0.0, "tau", "interval of the in-situ solid structure (structure.dat, "
                                       "solid_profile.dat), rounded to a whole number of sample_interval (0: none)",
                                       "float", min_incl=0.0)
    start_from: str = _param("", "-", "run id of a complete run in the same runs directory whose last dumped frame "
                             "is the initial bed, positions and velocities (empty: the lattice of bed_layout)", "run_id")

    def __new__(cls, *args, **values):
        cls._refuse_unknown(values)          # by name, before the dataclass's __init__ raises a TypeError
        return super().__new__(cls)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _validated(f, getattr(self, f.name)))
        if self.width < self.diameter:
            raise ParameterError("width", self.width, f">= diameter = {self.diameter} [d]")
        self._check_disk_count()
        if not math.isfinite(2.0 * self.k):
            raise ParameterError("k", self.k, f"<= {sys.float_info.max / 2:.6g} [m/tau^2] (2k must be a finite number)")
        try:
            t_c = contact.contact_time(self.k, self.eta)
        except ValueError:
            raise ParameterError("eta", self.eta, f"eta^2 < 2k = {2 * self.k:g} (underdamped contact)") from None
        if self.dt is not None and self.dt > t_c / MIN_STEPS_PER_CONTACT:
            raise ParameterError(
                "dt", self.dt,
                f"dt <= t_c/{MIN_STEPS_PER_CONTACT} = {t_c / MIN_STEPS_PER_CONTACT:.6g} tau "
                f"(contact time t_c = {t_c:.6g} tau)")
        for name in ("sample_interval", "restart_interval", "dump_interval", "profile_interval", "structure_interval"):
            value = getattr(self, name)
            if value and value < self.time_step:
                raise ParameterError(name, value, f"0 or at least one time step ({self.time_step:.6g} tau)")
        if self.sample_interval > self.run_time:
            raise ParameterError("sample_interval", self.sample_interval, f"<= run_time = {self.run_time}")
        longest = MAX_STEPS * self.time_step
        for name in ("run_time", "sample_interval", "restart_interval", "dump_interval", "profile_interval",
                     "structure_interval"):
            if getattr(self, name) / self.time_step >= MAX_STEPS + 0.5:      # steps() would round above
                raise ParameterError(name, getattr(self, name),
                                     f"<= {MAX_STEPS} time steps = {longest:.6g} tau at dt = {self.time_step:.6g} tau "
                                     "(LAMMPS counts the steps of a run and of an output interval in 32 bits)")
        for name, every in (("profile_interval", self.profile_every), ("structure_interval", self.structure_every)):
            if every > MAX_STEPS:
                raise ParameterError(name, getattr(self, name),
                                     f"<= {MAX_STEPS} time steps = {longest:.6g} tau, once rounded to a whole number "
                                     f"of sample_interval = {self.sample_interval} tau")

    def _check_disk_count(self) -> None:
        """Refuse a bed of more than max_disks() disks, before any of it is laid out."""
        limit = max_disks()
        for name in ("width", "bed_height"):
            if not getattr(self, name) / self.diameter <= limit:        # also refuses an infinite ratio
                raise LimitError(name, getattr(self, name),
                                     f"<= {limit} diameters (diameter = {self.diameter:g} d): a bed of at most "
                                     f"{limit} disks ({MAX_DISKS_VARIABLE})")
        if self.n_disks > limit:
            raise LimitError("bed_height", self.bed_height,
                                 f"a bed of at most {limit} disks ({MAX_DISKS_VARIABLE}); width = {self.width:g} d "
                                 f"and bed_height = {self.bed_height:g} d make {self.n_disks} disks of "
                                 f"diameter {self.diameter:g} d")

    # ----- derived values -------------------------------------------------
    @property
    def contact_time(self) -> float:
        """Head-on contact duration t_c = pi/sqrt(2k - eta^2) [tau]."""
        return contact.contact_time(self.k, self.eta)

    @property
    def restitution(self) -> float:
        """Normal restitution e = exp(-pi eta / sqrt(2k - eta^2)) [-]."""
        return contact.restitution(self.k, self.eta)

    @property
    def inelasticity(self) -> float:
        """e' = 1 - e [-]."""
        return 1.0 - self.restitution

    @property
    def time_step(self) -> float:
        """dt actually used: the given one or t_c/50 [tau]."""
        return self.dt if self.dt is not None else self.contact_time / DEFAULT_STEPS_PER_CONTACT

    @property
    def effective_mass(self) -> float:
        """m_eff = m_i m_j / (m_i + m_j) = 1/2 for unit masses [m]."""
        return 0.5

    @property
    def gran_gamma(self) -> float:
        """gamma of pair gran/hooke: it multiplies gamma by m_eff, so gamma = eta/m_eff = 2 eta [1/tau]."""
        return self.eta / self.effective_mass

    @property
    def width_reduced(self) -> float:
        """a' = a/d [-]."""
        return self.width / self.diameter

    @property
    def bed_height_reduced(self) -> float:
        """b' = b/d [-]."""
        return self.bed_height / self.diameter

    @property
    def inelasticity_times_height(self) -> float:
        """e'b', the paper's control parameter of the solid structure [-]."""
        return self.inelasticity * self.bed_height_reduced

    @property
    def wall_centre_x(self) -> float:
        """|x| of the wall planes seen by particle centres, a/2 - d/2 [d]."""
        return 0.5 * (self.width - self.diameter)

    @property
    def n_columns(self) -> int:
        """Columns of the bed lattice that fit between the walls [-]."""
        return int(math.floor(self.width / self.diameter + 1e-9))

    @property
    def n_rows(self) -> int:
        """Rows of the bed lattice, round(b/d) (at least 1) [-]."""
        return max(1, int(round(self.bed_height / self.diameter)))

    @property
    def n_disks(self) -> int:
        """Disks of the initial bed (rows of a triangular bed alternate n_columns, n_columns - 1) [-]."""
        if self.bed_layout == "triangular" and self.n_columns > 1:
            return (self.n_rows + 1) // 2 * self.n_columns + self.n_rows // 2 * (self.n_columns - 1)
        return self.n_rows * self.n_columns

    @property
    def profile_top(self) -> float:
        """Top of the in-situ profile's rows [d]: the bed's rows plus PROFILE_BALLISTIC_HEIGHTS ballistic
        heights V^2/(2g), at most MAX_PROFILE_EXTRA_ROWS rows more; the deck counts a disk above it in the top row."""
        scale = 2.0 * self.gravity * self.diameter
        ballistic = PROFILE_BALLISTIC_HEIGHTS * self.bottom_velocity ** 2 / scale if scale else math.inf
        return (self.n_rows + math.ceil(min(ballistic, MAX_PROFILE_EXTRA_ROWS))) * self.diameter

    def steps(self, interval: float) -> int:
        """A time interval [tau] as a whole number of time steps (at least 1)."""
        return max(1, int(round(interval / self.time_step)))

    @property
    def n_steps(self) -> int:
        """Steps of the whole run [-]."""
        return self.steps(self.run_time)

    @property
    def sample_every(self) -> int:
        """Steps between samples of the in-situ series [-]."""
        return self.steps(self.sample_interval)

    @property
    def restart_every(self) -> int:
        """Steps between restart files (checkpoints of the reference engine) [-]."""
        return self.steps(self.restart_interval)

    @property
    def dump_every(self) -> int:
        """Steps between trajectory frames, 0 without dumps [-]."""
        return self.steps(self.dump_interval) if self.dump_interval else 0

    @property
    def profile_every(self) -> int:
        """Steps between in-situ profile samples, a whole number of series samples (0: none) [-].

        Each profile sample then has the series' CM_y of the same step beside it.
        """
        return self._every_sample(self.profile_interval)

    @property
    def structure_every(self) -> int:
        """Steps between in-situ solid-structure samples, a whole number of series samples (0: none) [-].

        Each structure sample then has the series' CM_y of the same step beside it.
        """
        return self._every_sample(self.structure_interval)

    def _every_sample(self, interval: float) -> int:
        """``interval`` [tau] as steps, rounded to a whole number (>= 1) of series samples; 0 for 0."""
        if not interval:
            return 0
        return self.sample_every * max(1, round(interval / self.sample_interval))

    # ----- serialisation --------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Canonical parameter values (floats as floats, ints as ints)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def derived(self) -> dict[str, float]:
        """Derived values, for params.json and reports."""
        return {
            "restitution": self.restitution, "inelasticity": self.inelasticity,
            "contact_time": self.contact_time, "time_step": self.time_step,
            "gran_gamma": self.gran_gamma, "width_reduced": self.width_reduced,
            "bed_height_reduced": self.bed_height_reduced,
            "inelasticity_times_height": self.inelasticity_times_height,
            "n_steps": self.n_steps, "wall_centre_x": self.wall_centre_x,
        }

    def canonical_json(self) -> str:
        """Sorted, type-normalised JSON of the parameters: the input of the run id.

        The rule that keeps run ids stable: a field added after the first schema
        (:data:`LATER_FIELDS`) is left out while it holds its default, so every parameter set
        that could be written before the field existed keeps its id.  A new field must be
        appended to LATER_FIELDS, and its default must mean what runs did before it.
        """
        values = self.to_dict()
        for name in LATER_FIELDS:
            if values[name] == _DEFAULTS[name]:
                del values[name]
        return json.dumps(values, sort_keys=True, separators=(",", ":"))

    @property
    def run_id(self) -> str:
        """First 16 hex digits of the SHA-256 of the canonical parameters."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()[:16]

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "SimulationParams":
        """Build from a mapping, refusing unknown keys by name."""
        cls._refuse_unknown(values)
        return cls(**dict(values))

    @classmethod
    def _refuse_unknown(cls, values: Mapping[str, Any]) -> None:
        """ParameterError for the first key of ``values`` that is no parameter, naming the ones close to it."""
        known = [f.name for f in dataclasses.fields(cls)]
        for key in values:
            if key not in known:
                close = difflib.get_close_matches(str(key), known, n=3)
                raise ParameterError(str(key), values[key], "one of the known parameters: " + ", ".join(sorted(known))
                                     + (f" (the closest: {', '.join(close)})" if close else ""))

    @classmethod
    def from_toml(cls, path: str | Path) -> "SimulationParams":
        """Load from a TOML file of ``name = value`` lines (top level only)."""
        text = read_input_text(path)
        try:
            values = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
            raise ParameterError("<file>", str(path), f"valid TOML ({exc})") from None
        return cls.from_mapping(values)

    @classmethod
    def from_json(cls, path: str | Path) -> "SimulationParams":
        """Load a params.json written by a run (its 'params' section)."""
        try:
            return cls.from_mapping(json.loads(Path(path).read_text())["params"])
        except (OSError, ValueError, KeyError) as exc:
            raise ParameterError("<file>", str(path), f"a params.json written by lmpgran ({exc})") from None

    def replace(self, **changes) -> "SimulationParams":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


#: fields added after the first schema of the run id, left out of canonical_json at their default
LATER_FIELDS = ("structure_interval", "start_from")
_DEFAULTS = {f.name: f.default for f in dataclasses.fields(SimulationParams)}


def limit_from_environment(variable: str, default: int, counted: str) -> int:
    """A resource limit: the whole number >= 1 in ``$variable`` if set, else ``default``."""
    text = os.environ.get(variable)
    if text is None:
        return default
    try:
        limit = int(text)
    except ValueError:
        limit = 0
    if limit < 1:
        raise ParameterError(variable, text, f"a whole number of {counted} >= 1 (environment variable)")
    return limit


def max_disks() -> int:
    """Most disks of one run: ``$LMPGRAN_MAX_DISKS`` if set, else DEFAULT_MAX_DISKS [-]."""
    return limit_from_environment(MAX_DISKS_VARIABLE, DEFAULT_MAX_DISKS, "disks")


def read_input_text(path: str | Path) -> str:
    """The text of a parameter or sweep file: UTF-8 (a BOM allowed), at most MAX_INPUT_BYTES bytes."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_INPUT_BYTES + 1)
    except OSError as exc:
        raise ParameterError("<file>", str(path), f"a readable file ({exc.strerror})") from None
    if len(data) > MAX_INPUT_BYTES:
        raise ParameterError("<file>", str(path), f"a file of at most {MAX_INPUT_BYTES} bytes (a TOML file of "
                                                  "parameters is a few hundred)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError("<file>", str(path), f"UTF-8 text (byte {data[exc.start]:#04x} at offset {exc.start} "
                                                  "is not; save the file as UTF-8)") from None


def params_argument(value, name: str = "params") -> SimulationParams:
    """``value`` if it is a SimulationParams, else a ParameterError naming the argument ``name`` and, for a
    path, how to read one from it."""
    if isinstance(value, SimulationParams):
        return value
    hint = (" (SimulationParams.from_toml(path) reads one from a TOML file, RunDirectory(path).params() from a "
            "run directory)" if isinstance(value, (str, os.PathLike)) else "")
    raise ParameterError(name, value, f"a SimulationParams, e.g. SimulationParams(width=9.0){hint}")


def field_docs() -> list[tuple[str, str, str, Any]]:
    """(name, unit, description, default) of every parameter, for help texts."""
    return [(f.name, f.metadata["unit"], f.metadata["doc"], f.default) for f in dataclasses.fields(SimulationParams)]


def _validated(f: dataclasses.Field, value):
    meta = f.metadata
    kind = meta["kind"]
    if kind == "float_or_none":
        if value is None:
            return None
        kind = "float"
    if kind == "run_id":
        if not isinstance(value, str) or not (value == "" or re.fullmatch("[0-9a-f]{16}", value)):
            raise ParameterError(f.name, value, "a run id (16 hex digits), or empty")
        return value
    if kind == "choice":
        if not isinstance(value, str) or value not in meta["choices"]:
            raise ParameterError(f.name, value, "one of " + ", ".join(repr(c) for c in meta["choices"]))
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f.name, value, f"a number [{meta['unit']}]" if kind == "float" else "a whole number")
    if kind == "int":
        if isinstance(value, float):
            if not value.is_integer():
                raise ParameterError(f.name, value, "a whole number")
            value = int(value)
    else:
        try:
            value = float(value)
        except OverflowError:            # an int of hundreds of digits
            raise ParameterError(f.name, value, f"a finite number [{meta['unit']}]") from None
        if not math.isfinite(value):
            raise ParameterError(f.name, value, f"a finite number [{meta['unit']}]")
    for bound, ok, word in (("min_excl", lambda v, b: v > b, ">"), ("min_incl", lambda v, b: v >= b, ">="),
                            ("max_incl", lambda v, b: v <= b, "<=")):
        if bound in meta:
            if not ok(value, meta[bound]):
                raise ParameterError(f.name, value, f"{word} {meta[bound]} [{meta['unit']}]")
    return value
