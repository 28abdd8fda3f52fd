"""The run directory: what one simulation leaves on disk, and how to read it.

Layout of ``runs/<run id>/``::

    params.json        parameters and derived values, written once
    bed.data           initial bed (LAMMPS data file)
    in.lammps          the deck; in.resume.lammps when a run was resumed
    log.lammps         LAMMPS log (log.resume-<step>.lammps for lmp resumes)
    series.dat         in-situ series as LAMMPS writes it (step L L_net cm_y ke resets)
    series.parquet     the same with a time column: a cache, written by the first reader of a
                       finished run (see below)
    profile.dat        in-situ centre counts per row of d x d cells (profile.parquet: its cache)
    structure.dat      in-situ solid structure, if structure_interval > 0 (structure.parquet: its cache)
    solid_profile.dat  in-situ centres and solid centres per row (solid_profile.parquet: its cache)
    dump.lammpstrj     trajectory, if dumps were asked for
    restart.<step>.bin restart files (restart.<step>.npz: reference engine); a complete run keeps
                       the latest, at the last multiple of restart_interval
    status.json        state: running | interrupted | failed | stopped (at a step asked for) | complete
    manifest.json      versions, plugin hash, command line, timings
    packed.json        a run thinned by ``lmpgran pack`` (lmpgran.campaign.archive) or a stage: what it
                       dropped; it is not analysed afresh, and asked to go further it runs again from
                       its start

The id is a hash of the canonical parameters, so the same parameters always
map to the same directory; runs of the NumPy reference engine go to
``<run id>-reference`` with the same layout (no deck or log).

The in-situ text files are the record.  The Parquet tables are caches of them, written by the
first reader of a stopped or complete run (:meth:`RunDirectory.series` and the like) and read
instead of the text while they are newer than it: a run itself does not write them, so it
neither imports pyarrow nor spends its end on tables no one may read (a study reads each of its
runs in the parent process, which writes them).
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import resource
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lmpgran.errors import LimitError, ParameterError, RunDirectoryError, RunOutputError, path_argument
from lmpgran.io import dumps, insitu, tables
from lmpgran.io.directories import ensure_writable, locked
from lmpgran.io.jsonfile import NUMBER, WHOLE, one_of, read_json, write_json
from lmpgran.model.params import SimulationParams

if TYPE_CHECKING:
    from lmpgran.lifecycle.engine import Engine
    import pandas as pd

#: LAMMPS restart files (.bin) and reference-engine checkpoints (.npz)
_RESTART = re.compile(r"restart\.(\d+)\.(bin|npz)")


#: the marker of a run thinned by lmpgran pack (lmpgran.campaign.archive)
PACKED_FILE = "packed.json"

#: the in-situ text files a resume cuts back and appends to
INSITU_TEXT_FILES = ("series.dat", "profile.dat", "structure.dat", "solid_profile.dat")
#: what to do about an in-situ file that is damaged
DAMAGED = ("the in-situ file is damaged: restore it from a copy, or delete the run directory and run it again")

#: free space below which a file system counts as full when an output stops short [bytes]
FULL_DISK_BYTES = 1 << 20

#: the in-situ tables cached as <name>.parquet by their first reader
CACHED_TABLES = ("series", "profile", "structure", "solid_profile")
#: the states status.json may hold
STATES = ("running", "interrupted", "failed", "stopped", "complete")
#: what status.json holds: the state and the step the run has reached (every state records one)
STATUS_SCHEMA = {"state": one_of(*STATES), "step": WHOLE}
#: the parts of manifest.json that are read back: disks, wall time [s] and the segments' steps
MANIFEST_SCHEMA = {"n_atoms": WHOLE, "wall_time_s": NUMBER,
                   "segments": [{"start_step": WHOLE, "steps": WHOLE, "wall_time_s": NUMBER}]}
#: a directory named like a run: run id, then an engine suffix
RUN_NAME = re.compile(r"([0-9a-f]{16})(-reference.*)?")


def _frame(columns: insitu.Columns) -> pd.DataFrame:
    """``columns`` as a DataFrame (pandas is imported here: a run itself never needs it)."""
    import pandas as pd
    return pd.DataFrame(columns)


#: the column types of a run's tables: Arrow type name -> NumPy dtype
_DTYPES = {"int64": np.dtype(np.int64), "double": np.dtype(np.float64)}


def _read_parquet_columns(path: Path) -> insitu.Columns:
    """A Parquet table of int64 and double columns without nulls as NumPy columns.

    Read from the Arrow buffers, as :func:`lmpgran.io.tables.write_parquet` writes: pyarrow's ``read_table``
    and ``to_numpy`` import pandas.  Raises ValueError for any other column.
    """
    import pyarrow.parquet as pq

    table = pq.ParquetFile(path).read()
    columns = {}
    for name, column in zip(table.column_names, table.columns):
        dtype = _DTYPES.get(str(column.type))
        if dtype is None or column.null_count:
            raise ValueError(f"column {name!r} is {column.type} with {column.null_count} nulls, not int64 or "
                             "double without nulls")
        columns[name] = np.concatenate(                # a copy; the empty array: a column of no chunks
            [np.empty(0, dtype)] + [np.frombuffer(chunk.buffers()[1], dtype)[chunk.offset:chunk.offset + len(chunk)]
                                    for chunk in column.chunks])
    return columns


def _source_of(text: Path) -> dict:
    """What a Parquet cache of the raw file ``text`` records of it: its size [bytes] and mtime [ns]."""
    stat = text.stat()
    return {"size": stat.st_size, "mtime_ns": stat.st_mtime_ns}


def _cache_matches(parquet: Path, text: Path) -> bool:
    """Whether the Parquet cache ``parquet`` was made from ``text`` as it is now (the size and mtime it
    recorded, and units; a cache without them is read from the text again and rewritten); an
    unreadable one counts as matching, so that reading it reports the fault."""
    try:
        return bool(tables.read_units(parquet)) and tables.read_source(parquet) == _source_of(text)
    except (OSError, ValueError):
        return True


def write_failure(path: Path, error: int | None = None) -> str:
    """Why a write to ``path`` failed and what to do: from its errno ``error``, or (None) as far as the
    file's size and its file system tell; "fix the cause" for any other errno, which its message names."""
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    disk = os.statvfs(path.parent if path.parent.is_dir() else Path.cwd())
    free = disk.f_bavail * disk.f_frsize
    if error is None:
        size = path.stat().st_size if path.exists() else 0
        error = (errno.EFBIG if limit != resource.RLIM_INFINITY and size >= limit
                 else errno.ENOSPC if free < FULL_DISK_BYTES or disk.f_favail == 0 else None)
    if error == errno.EFBIG:
        return f"a file reached the file size limit of {limit} bytes (ulimit -f); raise the limit"
    if error in (errno.ENOSPC, errno.EDQUOT):
        return f"the file system of the run is full or over quota ({free} bytes free); free space"
    if error is None:
        return "the engine ended without writing it (its log in the run directory may say why); fix the cause"
    return "fix the cause"


class RunDirectory:
    """One run's directory under a runs root; paths and state, no simulation.

    Every file is read through a checked path: a corrupt or inconsistent file raises
    :class:`RunDirectoryError` naming the file, what is wrong and what to do.
    """

    def __init__(self, path: str | Path):
        # absolute: runs chdir into it, and the paths must stay valid
        self.path = path_argument("path", path, "the path of a run directory").absolute()

    @classmethod
    def for_params(cls, params: SimulationParams, runs_root: str | Path = "runs",
                   engine: str | Engine = "python") -> "RunDirectory":
        """The one name of a run's directory: ``<root>/<run id><the engine's directory_suffix>``
        (``<run id>`` for LAMMPS, ``<run id>-reference`` for the NumPy reference engine); ``engine`` a
        name of :data:`lmpgran.lifecycle.engine.ENGINES` or an engine."""
        return cls.for_run_id(params.run_id, runs_root, engine)

    @classmethod
    def for_run_id(cls, run_id: str, runs_root: str | Path = "runs", engine: str | Engine = "python") -> "RunDirectory":
        """As :meth:`for_params`, from the run id alone."""
        if isinstance(engine, str):
            from lmpgran.lifecycle.engine import make_engine
            engine = make_engine(engine)
        return cls(Path(runs_root) / (run_id + engine.directory_suffix))

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def __repr__(self) -> str:
        try:
            state = self.status()["state"]
        except (RunDirectoryError, OSError):
            state = "unreadable"
        return f"RunDirectory({str(self.path)!r}, state={state!r})"

    # ----- parameters ------------------------------------------------------
    def write_params(self, params: SimulationParams) -> None:
        """Write params.json once; refuse if a different parameter set is already there."""
        target = self / "params.json"
        if target.exists():
            if self.params().canonical_json() != params.canonical_json():
                raise RunDirectoryError(f"{target} holds other parameters than this run's; refusing to overwrite")
            return
        self.check_writable("params.json is written there: make it writable, or choose another directory "
                            "(-o, --runs-root)")
        write_json(target, {"run_id": params.run_id, "params": params.to_dict(), "derived": params.derived()},
                   sort_keys=True)

    def params(self) -> SimulationParams:
        """The parameters in params.json, checked against the run id it records and the directory's name."""
        path = self / "params.json"
        fix = "restore it, or start this run afresh in a new directory"
        data = read_json(path, fix, error=RunDirectoryError)
        try:
            params = SimulationParams.from_mapping(data["params"])
        except (KeyError, TypeError) as exc:
            raise RunDirectoryError(f"{path}: no valid 'params' section ({exc}); {fix}") from None
        except LimitError as exc:
            raise RunDirectoryError(f"{path}: its run is beyond a limit set for this session, not faulty: {exc}; "
                                    "raise the limit (or unset its variable) to read the run") from None
        except ParameterError as exc:
            raise RunDirectoryError(f"{path}: {exc}; {fix}") from None
        named = RUN_NAME.fullmatch(self.path.name)
        for source, recorded in (("its 'run_id'", data.get("run_id")), ("the directory's name", named and named[1])):
            if recorded is not None and recorded != params.run_id:
                raise RunDirectoryError(
                    f"{path}: its parameters have run id {params.run_id}, but {source} says {recorded}: the file "
                    f"was edited after the run started; {fix}")
        return params

    # ----- state -----------------------------------------------------------
    def status(self) -> dict:
        """Contents of status.json, or {'state': 'new'} for a run not started.

        A 'running' status whose lock nobody holds (its process is gone) reads as 'interrupted'.
        """
        path = self / "status.json"
        if not path.exists():
            return {"state": "new"}
        status = read_json(path, "delete it; running the same command again resumes the run", STATUS_SCHEMA,
                           RunDirectoryError)
        if status["state"] == "running" and not self.is_locked():
            status = {**status, "state": "interrupted", "note": "its process is gone"}
        return status

    def set_status(self, state: str, **info) -> None:
        write_json(self / "status.json", {"state": state, **info}, sort_keys=True)

    @property
    def is_complete(self) -> bool:
        return self.status()["state"] == "complete"

    def write_manifest(self, manifest: dict) -> None:
        write_json(self / "manifest.json", manifest, sort_keys=True)

    def manifest(self) -> dict:
        return read_json(self / "manifest.json", "restore it, or delete the run directory to run the run again",
                         MANIFEST_SCHEMA, RunDirectoryError)

    def check_not_packed(self, purpose: str) -> None:
        """Refuse with RunDirectoryError (ending in ``purpose``) a run thinned by lmpgran pack: its dump is
        cut to the last frame and its profiles are gone, so nothing may be measured on it afresh."""
        if (self / PACKED_FILE).exists():
            raise RunDirectoryError(f"{self.path}: packed (its dump holds the last frame alone and {PACKED_FILE} "
                                    f"lists what it dropped): {purpose}")

    def clear_packed(self) -> bool:
        """Empty a packed run's directory but its lock, for it to run again from its start (its restarts
        or outputs are gone; the same parameters give the same run to round-off); False, touching
        nothing, if it is not packed."""
        if not (self / PACKED_FILE).exists():
            return False
        for entry in self.path.iterdir():
            if entry.name == "run.lock":
                continue
            shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
        return True

    def check_writable(self, purpose: str) -> None:
        """Make the directory if missing; a RunDirectoryError ending in ``purpose`` (what would be written
        and what to do) unless a file can be made in it (not so under /proc, in a read-only or an
        immutable directory)."""
        try:
            ensure_writable(self.path)
        except OSError as exc:
            where = "" if exc.filename == str(self.path) else f"{exc.filename}: "
            raise RunDirectoryError(f"{self.path}: cannot be written ({where}{exc.strerror}); {purpose}") from None

    @contextmanager
    def lock(self):
        """Exclusive lock of the directory for the duration of a run; yields the lock's file descriptor."""
        self.check_writable("a run writes its outputs there: make it writable, or choose another runs root "
                            "(--runs-root)")
        with locked(self / "run.lock", RunDirectoryError(f"{self.path} is being run by another process")) as fd:
            yield fd

    def is_locked(self) -> bool:
        """Whether a process (or a LAMMPS child of one) holds the run lock now."""
        try:
            with open(self / "run.lock", "a") as fh:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                fcntl.flock(fh, fcntl.LOCK_UN)
                return False
        except BlockingIOError:
            return True
        except OSError:
            return False

    # ----- restart files ---------------------------------------------------
    def restart_files(self) -> list[tuple[int, Path]]:
        """(step, path) of every restart file, latest first."""
        found = []
        for entry in self.path.glob("restart.*"):
            match = _RESTART.fullmatch(entry.name)
            if match:
                found.append((int(match.group(1)), entry))
        return sorted(found, reverse=True)

    def prune_restarts(self, keep: int) -> None:
        """Delete all but the ``keep`` latest restart files."""
        for _, path in self.restart_files()[keep:]:
            path.unlink(missing_ok=True)

    def truncate_outputs(self, before_step: int) -> None:
        """Drop in-situ samples and dump frames at or after ``before_step`` (a resume rewrites them).

        A torn last line (a crash while writing) goes too; any other unreadable line is refused.
        """
        for name in INSITU_TEXT_FILES:
            if (self / name).exists():
                try:
                    insitu.truncate_text_samples(self / name, before_step)
                except ValueError as exc:
                    raise RunDirectoryError(f"{self / name}: {exc}; the run cannot resume from it: delete the "
                                            "run directory to start afresh") from None
        if (self / "dump.lammpstrj").exists():
            dumps.truncate_dump(self / "dump.lammpstrj", before_step)

    def short_output(self, params: SimulationParams, step: int) -> tuple[Path, int | None, int] | None:
        """The first of the series, profile, structure and dump that lacks a sample due at or before
        ``step`` (its last one there is missing: a write failed, or the engine ended without writing
        it), as (path, step of its last whole sample or None, step due); None when all hold theirs."""
        def last_line(path: Path) -> int | None:
            return insitu.last_sample_step(path, default=None)

        last_chunk = insitu.last_chunk_sample_step
        outputs = [("series.dat", params.sample_every, last_line), ("profile.dat", params.profile_every, last_chunk),
                   ("structure.dat", params.structure_every, last_line),
                   ("solid_profile.dat", params.structure_every, last_chunk),
                   ("dump.lammpstrj", params.dump_every, dumps.last_frame_step)]
        for name, every, last_step in outputs:
            if not every:
                continue
            path, due = self / name, step - step % every
            reached = last_step(path) if path.exists() else None
            if reached is None or reached < due:
                return path, reached, due
        return None

    def check_outputs(self, params: SimulationParams, end_step: int) -> None:
        """Refuse with :class:`RunOutputError` a run whose outputs stop short of ``end_step``
        (:meth:`short_output`), whatever its engine said of itself."""
        short = self.short_output(params, end_step)
        if short is not None:
            path, reached, due = short
            found = "not written" if reached is None else f"its last whole sample is at step {reached}"
            raise RunOutputError(f"{path}: {found}, short of the run's end step {end_step} (a sample was due at "
                                 f"step {due}): {write_failure(path)}, then run the same command again to resume "
                                 "the run")

    # ----- results ---------------------------------------------------------
    def series(self) -> pd.DataFrame:
        """The in-situ series (step, time, L, cm_y, ke, resets), from its Parquet cache or the raw file."""
        return _frame(self.series_columns())

    def series_columns(self, cache: bool = True) -> insitu.Columns:
        """:meth:`series` as NumPy columns, read without pandas; with ``cache`` False the Parquet
        cache is not written (``lmpgran run``'s report: a run does not import pyarrow)."""
        return self._columns("series.parquet",
                             lambda: insitu.series_columns(self / "series.dat", self.params().time_step), cache)

    def profile(self) -> pd.DataFrame:
        """The in-situ row profile (step, y, count, vy), from its Parquet cache or the raw file."""
        return _frame(self._columns("profile.parquet", lambda: insitu.profile_columns(self / "profile.dat")))

    def structure(self) -> pd.DataFrame:
        """The in-situ solid structure (step, n_solid, largest_cluster, mean_psi6), from its Parquet cache or the raw file."""
        return _frame(self._columns("structure.parquet", lambda: insitu.structure_columns(self / "structure.dat")))

    def solid_profile(self) -> pd.DataFrame:
        """The in-situ solid row profile (step, y, count, solid), from its Parquet cache or the raw file."""
        return _frame(self._columns("solid_profile.parquet",
                                    lambda: insitu.solid_profile_columns(self / "solid_profile.dat")))

    def _columns(self, parquet_name: str, read_text, cache: bool = True) -> insitu.Columns:
        """The Parquet cache if it is newer than the raw in-situ file, else the raw file (then, with
        ``cache``, cached when the run is finished: :meth:`_cache`), each read through a checked path."""
        parquet = self / parquet_name
        text = parquet.with_suffix(".dat")
        fresh = parquet.exists() and (not text.exists() or _cache_matches(parquet, text))
        try:
            columns = _read_parquet_columns(parquet) if fresh else read_text()
        except FileNotFoundError as exc:
            raise RunDirectoryError(f"{self.path}: no {Path(exc.filename).name} (the run has not written any "
                                    "samples yet)") from None
        except (OSError, ValueError) as exc:        # pyarrow's ArrowInvalid is a ValueError
            if fresh:
                raise RunDirectoryError(f"{parquet}: unreadable ({exc}); delete the Parquet file to fall back on "
                                        f"the raw in-situ file {text.name}") from None
            raise RunDirectoryError(f"{text}: unreadable ({exc}); {DAMAGED}") from None
        if not columns or len(next(iter(columns.values()))) == 0:
            raise RunDirectoryError(f"{self.path}: {parquet_name.split('.')[0]} holds no samples yet")
        problem = self._impossible(text.stem, columns)
        if problem:
            raise RunDirectoryError(f"{parquet if fresh else text}: {problem}, which the run cannot have written; "
                                    + (f"delete the Parquet file to fall back on the raw in-situ file {text.name}"
                                       if fresh and text.exists() else DAMAGED)) from None
        if cache and not fresh:
            self._cache(columns, parquet)
        return columns

    def _impossible(self, stem: str, columns: insitu.Columns) -> str:
        """What in-situ samples (``stem``: series, profile, structure, solid_profile) hold that a run of
        this directory's parameters cannot have written: steps out of order or past the end step,
        counts above the run's disks, rows outside the profile's height, or (a complete or stopped
        run) a last sample short of the step it reached; "" when nothing."""
        params = self.params()
        step = columns["step"]
        rows = "y" in columns                        # a chunk file: several rows per step
        if np.any(np.diff(step) < 0) or (not rows and np.any(np.diff(step) == 0)):
            first = int(np.flatnonzero(np.diff(step) < (0 if rows else 1))[0]) + 1
            return f"samples out of order (step {int(step[first])} after step {int(step[first - 1])})"
        if step[-1] > params.n_steps or step[0] < 0:
            return f"a sample at step {int(step[-1] if step[-1] > params.n_steps else step[0])}, outside the run's " \
                   f"steps 0-{params.n_steps}"
        for name in ("n_solid", "largest_cluster", "count"):
            if name in columns and (np.any(columns[name] > params.n_disks) or np.any(columns[name] < 0)):
                bad = columns[name][(columns[name] > params.n_disks) | (columns[name] < 0)][0]
                return f"{name} = {int(bad)} in a sample, outside 0-{params.n_disks} (the run's disks)"
        if rows:
            top = params.profile_top + params.diameter
            outside = ~np.isfinite(columns["y"]) | (columns["y"] < 0) | (columns["y"] > top)
            if np.any(outside):
                return f"a row at y = {float(columns['y'][outside][0])!r}, outside the profile's 0-{top:g} d"
        every = {"series": params.sample_every, "profile": params.profile_every,
                 "structure": params.structure_every, "solid_profile": params.structure_every}[stem]
        status = self.status()
        reached = status.get("step")
        if status.get("state") in ("complete", "stopped") and isinstance(reached, int) and every:
            due = reached - reached % every
            if step[-1] < due:
                return (f"a last sample at step {int(step[-1])}, short of the one due at step {due} of a run "
                        f"{status['state']} at step {reached}")
        return ""

    def _cache(self, columns: insitu.Columns, parquet: Path) -> None:
        """Write ``columns`` as the Parquet cache ``parquet`` if the run is stopped or complete and no
        process holds its lock; written beside it and renamed, and skipped where the directory is
        not writable.  The table has the columns and dtypes of ``DataFrame.to_parquet(index=False)``,
        without its pandas schema metadata (``pandas.read_parquet`` gives the same DataFrame), and
        each column's unit (:data:`lmpgran.io.insitu.UNITS`)."""
        try:
            finished = self.status().get("state") in ("stopped", "complete") and not self.is_locked()
        except RunDirectoryError:
            return
        if not finished:
            return
        partial = parquet.with_name(f".{parquet.name}.{os.getpid()}.tmp")
        try:
            tables.write_parquet(columns, partial, insitu.UNITS[parquet.stem], _source_of(parquet.with_suffix(".dat")))
            os.replace(partial, parquet)
        except OSError:
            partial.unlink(missing_ok=True)

    def remove_caches(self) -> None:
        """Delete the Parquet caches (a run that goes on makes them stale)."""
        for name in CACHED_TABLES:
            (self / f"{name}.parquet").unlink(missing_ok=True)
