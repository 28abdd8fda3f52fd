"""The run directory: what one simulation leaves on disk, and how to read it.

Layout of ``runs/<run id>/``::

    params.json        parameters and derived values, written once
    bed.data           initial bed (LAMMPS data file)
    in.lammps          the deck; in.resume.lammps when a run was resumed
    log.lammps         LAMMPS log (log.resume-<step>.lammps for lmp resumes)
    series.dat         in-situ series as LAMMPS writes it (step L cm_y ke resets)
    series.parquet     the same with a time column, written when the run ends
    dump.lammpstrj     trajectory, if dumps were asked for
    restart.<step>.bin restart files (restart.<step>.npz: reference engine)
    status.json        state: running | interrupted | failed | complete
    manifest.json      versions, plugin hash, command line, timings

The id is a hash of the canonical parameters, so the same parameters always
map to the same directory; runs of the NumPy reference engine go to
``<run id>-reference`` with the same layout (no deck or log).
"""

from __future__ import annotations

import fcntl
import json
import os
import re
from contextlib import contextmanager
from pathlib import Path

import pandas as pd

from .errors import RunDirectoryError
from .params import SimulationParams

SERIES_COLUMNS = ("step", "L", "cm_y", "ke", "resets")
#: LAMMPS restart files (.bin) and reference-engine checkpoints (.npz)
_RESTART = re.compile(r"^restart\.(\d+)\.(bin|npz)$")


def _write_json(path: Path, data) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


class RunDirectory:
    """One run's directory under a runs root; paths and state, no simulation."""

    def __init__(self, path: str | Path):
        self.path = Path(path).absolute()        # runs chdir into it: keep paths valid

    @classmethod
    def for_params(cls, params: SimulationParams, runs_root: str | Path = "runs",
                   reference: bool = False) -> "RunDirectory":
        """``<root>/<run id>`` for LAMMPS, ``<root>/<run id>-reference`` for the NumPy reference engine."""
        return cls(Path(runs_root) / (params.run_id + ("-reference" if reference else "")))

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    # ----- parameters ------------------------------------------------------
    def write_params(self, params: SimulationParams) -> None:
        """Write params.json once; refuse if a different parameter set is already there."""
        target = self / "params.json"
        if target.exists():
            if self.params().canonical_json() != params.canonical_json():
                raise RunDirectoryError(f"{target} holds other parameters than this run's; refusing to overwrite")
            return
        self.path.mkdir(parents=True, exist_ok=True)
        _write_json(target, {"run_id": params.run_id, "params": params.to_dict(), "derived": params.derived()})

    def params(self) -> SimulationParams:
        return SimulationParams.from_json(self / "params.json")

    # ----- state -----------------------------------------------------------
    def status(self) -> dict:
        """Contents of status.json, or {'state': 'new'} for a run not started."""
        path = self / "status.json"
        return json.loads(path.read_text()) if path.exists() else {"state": "new"}

    def set_status(self, state: str, **info) -> None:
        _write_json(self / "status.json", {"state": state, **info})

    @property
    def is_complete(self) -> bool:
        return self.status()["state"] == "complete"

    def write_manifest(self, manifest: dict) -> None:
        _write_json(self / "manifest.json", manifest)

    def manifest(self) -> dict:
        return json.loads((self / "manifest.json").read_text())

    @contextmanager
    def lock(self):
        """Exclusive lock of the directory for the duration of a run."""
        self.path.mkdir(parents=True, exist_ok=True)
        with open(self / "run.lock", "w") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise RunDirectoryError(f"{self.path} is being run by another process") from None
            yield

    # ----- restart files ---------------------------------------------------
    def restart_files(self) -> list[tuple[int, Path]]:
        """(step, path) of every restart file, latest first."""
        found = []
        for entry in self.path.glob("restart.*"):
            match = _RESTART.match(entry.name)
            if match:
                found.append((int(match.group(1)), entry))
        return sorted(found, reverse=True)

    def prune_restarts(self, keep: int) -> None:
        """Delete all but the ``keep`` latest restart files."""
        for _, path in self.restart_files()[keep:]:
            path.unlink(missing_ok=True)

    def truncate_outputs(self, before_step: int) -> None:
        """Drop series rows and dump frames at or after ``before_step`` (a resume rewrites them)."""
        series = self / "series.dat"
        if series.exists():
            kept = [line for line in series.read_text().splitlines(keepends=True)
                    if line.startswith("#") or (line.strip() and int(line.split()[0]) < before_step)]
            series.write_text("".join(kept))
        dump = self / "dump.lammpstrj"
        if dump.exists():
            _truncate_dump(dump, before_step)

    # ----- results ---------------------------------------------------------
    def series(self) -> pd.DataFrame:
        """The in-situ series (step, time, L, cm_y, ke, resets): Parquet if written, else the raw file."""
        parquet = self / "series.parquet"
        if parquet.exists():
            return pd.read_parquet(parquet)
        return read_series_dat(self / "series.dat", self.params().time_step)

    def export_series(self) -> pd.DataFrame:
        frame = read_series_dat(self / "series.dat", self.params().time_step)
        frame.to_parquet(self / "series.parquet", index=False)
        return frame


def read_series_dat(path: str | Path, time_step: float) -> pd.DataFrame:
    """Read the fix ave/time output; a partly written last line (crash) is dropped."""
    rows = []
    with open(path) as fh:
        for line in fh:
            fields = line.split()
            if line.startswith("#") or len(fields) != len(SERIES_COLUMNS) or not line.endswith("\n"):
                continue
            rows.append([int(fields[0])] + [float(v) for v in fields[1:]])
    frame = pd.DataFrame(rows, columns=list(SERIES_COLUMNS))
    frame = frame.drop_duplicates("step", keep="last").reset_index(drop=True)
    frame["resets"] = frame["resets"].astype("int64")
    frame.insert(1, "time", frame["step"] * time_step)
    return frame


def _truncate_dump(path: Path, before_step: int) -> None:
    """Cut a LAMMPS text dump at the first frame whose timestep is >= ``before_step``."""
    with open(path, "rb+") as fh:
        while True:
            start = fh.tell()
            line = fh.readline()
            if not line:
                return
            if line.startswith(b"ITEM: TIMESTEP"):
                step_line = fh.readline()
                if not step_line.strip() or int(step_line) >= before_step:
                    fh.truncate(start)
                    return
