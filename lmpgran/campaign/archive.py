"""Carry a study directory between machines without its bulk: pack it into a compressed tar of what
its stages replay and its report reads, and unpack it where the study goes on.

A study (a preset of ``lmpgran reproduce``, a transition or boundary study, sweeps) is resumed by
replaying its stages over its runs, cached by run id.  What a replay of a finished run reads is
small: params.json, status.json, manifest.json, series.dat, structure.dat (the stopping rule's
second signal), the snapshot structures of the eta* points (``point_structure-*.json``) and the
stored analyses (``analysis/``).  So a packed run that is complete or stopped at a step, and
analysed (or holding neither dump nor profile, as a calibration probe), keeps those and the last
frame of its dump (Fig. 1, and the start bed of runs that start from it), and drops its restarts,
logs, deck, bed, raw Parquet caches, profile.dat and solid_profile.dat; it is marked with
:data:`~lmpgran.lifecycle.rundir.PACKED_FILE`, so that a new analysis of it is refused rather than
made from a dump cut to one frame, and a stage that asks it to go further runs it again from its
start.  Any other run (not analysed but holding a dump or profile, interrupted, failed) is packed
whole but for its Parquet caches, so that it resumes.  Runs whose lock is held (running now) are
left out.  Study-level files (JSON, CSV, Parquet, TOML) go in whole.

Archives are incremental: given earlier archives, a pack leaves out every file they hold with the
same size and modification time, and unpacking the archives in order rebuilds the directory.  The
members keep their modification times, which decide whether a stored analysis or a Parquet cache is
still current.

Units: sizes [bytes].
"""

from __future__ import annotations

import io
import json
import os
import tarfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from lmpgran.errors import InputFileError, ParameterError, RunDirectoryError, path_argument
from lmpgran.io import dumps
from lmpgran.io.jsonfile import read_json
from lmpgran.lifecycle.rundir import PACKED_FILE, RunDirectory

#: what a thinned run keeps besides analysis/ and the last frame of its dump
THINNED_KEEPS = ("params.json", "status.json", "manifest.json", "series.dat", "structure.dat")
#: the prefix of the eta* points' stored snapshot structures (campaign.transition.STRUCTURE_FILE)
POINT_STRUCTURES = "point_structure-"
#: files never packed: locks (they mean a process, not data) and half-written temporaries
_NEVER = (".lock", ".tmp")
#: the raw outputs whose Parquet caches are left out (they are rebuilt by the first reader)
_CACHED = ("series", "profile", "structure", "solid_profile")


@dataclass(frozen=True)
class Packed:
    """What one pack wrote: the archive, its members, the runs thinned, kept whole and left out
    (running), and the bytes of the files read and of the archive."""

    archive: Path
    members: int
    thinned: int
    whole: int
    running: int
    bytes_read: int
    bytes_written: int


def pack(root: str | Path, archive: str | Path, after: Iterable[str | Path] = ()) -> Packed:
    """Pack the study directory ``root`` into the xz-compressed tar ``archive``, leaving out what the
    archives ``after`` already hold (same name, size and modification time).  Refused, writing
    nothing, when ``root`` is no directory, ``archive`` exists, or one of ``after`` cannot be read."""
    root = path_argument("root", root, "a study directory").absolute()
    archive = path_argument("archive", archive, "the path of a new .tar.xz file").absolute()
    if not root.is_dir():
        raise ParameterError("root", str(root), "an existing study directory")
    if archive.exists():
        raise ParameterError("archive", str(archive), "a path where no file is yet (archives are never overwritten)")
    if archive.is_relative_to(root):
        raise ParameterError("archive", str(archive), f"a path outside the directory packed ({root})")
    held = _held(after)
    counts = {"thinned": 0, "whole": 0, "running": 0}
    members = read = 0
    partial = archive.with_name(f".{archive.name}.{os.getpid()}.tmp")
    try:
        with tarfile.open(partial, "w:xz", format=tarfile.PAX_FORMAT) as tar:
            for entry in _entries(root, counts):
                name = entry.path.relative_to(root).as_posix()
                size = entry.size
                if held.get(name) == (size, entry.mtime):
                    continue
                info = tarfile.TarInfo(name)
                info.size, info.mtime, info.mode = size, entry.mtime, 0o644
                if entry.data is None:
                    with open(entry.path, "rb") as fh:
                        tar.addfile(info, fh)
                    read += size
                else:
                    tar.addfile(info, io.BytesIO(entry.data))
                members += 1
        os.replace(partial, archive)
    finally:
        partial.unlink(missing_ok=True)
    return Packed(archive, members, counts["thinned"], counts["whole"], counts["running"], read,
                  archive.stat().st_size)


def unpack(archives: Iterable[str | Path], root: str | Path) -> int:
    """Extract ``archives`` in order into ``root`` (made if missing), later members replacing earlier
    ones, modification times kept; returns the members extracted.  A member that would land outside
    ``root`` (an absolute path, ``..``, a link) is refused by tarfile's data filter, naming it."""
    root = path_argument("root", root, "a directory to unpack into").absolute()
    paths = [path_argument("archive", a, "a .tar.xz written by lmpgran pack").absolute() for a in archives]
    if not paths:
        raise ParameterError("archives", "none", "one or more .tar.xz files written by lmpgran pack")
    for path in paths:
        if not path.is_file():
            raise ParameterError("archive", str(path), "an existing .tar.xz written by lmpgran pack")
    root.mkdir(parents=True, exist_ok=True)
    extracted = 0
    for path in paths:
        try:
            with tarfile.open(path, "r:xz") as tar:
                members = tar.getmembers()
                tar.extractall(root, members=members, filter="data")
        except (tarfile.TarError, EOFError, OSError) as exc:
            raise InputFileError(f"{path}: cannot be unpacked ({exc}); restore it from where it was kept") from None
        extracted += len(members)
    return extracted


def _held(archives: Iterable[str | Path]) -> dict[str, tuple[int, float]]:
    """name -> (size, mtime) of the files the earlier ``archives`` hold (the latest of each name)."""
    held = {}
    for archive in archives:
        path = Path(archive)
        try:
            with tarfile.open(path, "r:xz") as tar:
                held.update({m.name: (m.size, m.mtime) for m in tar.getmembers() if m.isfile()})
        except (tarfile.TarError, EOFError, OSError) as exc:
            raise InputFileError(f"{path}: cannot be read as an earlier archive ({exc})") from None
    return held


@dataclass(frozen=True)
class _Entry:
    """One member of an archive: where it goes (under the packed root), its modification time, and
    its bytes when they are not the file's own (a dump cut to its last frame, a run's packed marker)."""

    path: Path
    mtime: float
    data: bytes | None = None

    @property
    def size(self) -> int:
        return self.path.stat().st_size if self.data is None else len(self.data)


def _entries(root: Path, counts: dict) -> Iterator[_Entry]:
    """Everything packed, in order; ``counts`` tallies the runs thinned, kept whole and running."""
    for directory, subdirs, files in os.walk(root):
        directory = Path(directory)
        subdirs.sort()
        if (directory / "params.json").exists() and (directory / "status.json").exists():
            subdirs.clear()                 # a run directory: its analysis/ is walked by _run_entries
            yield from _run_entries(RunDirectory(directory), counts)
            continue
        for name in sorted(files):
            if not name.endswith(_NEVER):
                path = directory / name
                yield _Entry(path, path.stat().st_mtime)


def _run_entries(run_dir: RunDirectory, counts: dict) -> Iterator[_Entry]:
    if run_dir.is_locked():
        counts["running"] += 1
        return
    try:
        state = run_dir.status()["state"]
    except RunDirectoryError:
        state = "unreadable"
    dump, profile = run_dir / "dump.lammpstrj", run_dir / "profile.dat"
    analysed = any((run_dir.path / "analysis").glob("*/summary.json"))
    thin = state in ("complete", "stopped") and (analysed or not (dump.exists() or profile.exists()))
    counts["thinned" if thin else "whole"] += 1
    cached = {f"{name}.parquet" for name in _CACHED}
    dropped = []
    for path in sorted(p for p in run_dir.path.rglob("*") if p.is_file()):
        name = path.relative_to(run_dir.path).as_posix()
        if name.endswith(_NEVER) or name in cached or (thin and name == PACKED_FILE):
            continue                        # a thinned run's marker is written anew below
        if not thin or name in THINNED_KEEPS or name.startswith(("analysis/", POINT_STRUCTURES)):
            yield _Entry(path, path.stat().st_mtime)
        elif path == dump:
            yield _Entry(path, path.stat().st_mtime, dumps.last_frame_text(path))
        else:
            dropped.append(name)
    if thin:
        earlier = run_dir / PACKED_FILE         # thinned before (by a stage): what it dropped then too
        if earlier.exists():
            dropped = sorted(set(dropped) | set(read_json(earlier, f"delete {earlier}").get("dropped", [])))
        marker = {"dump": "last frame only" if dump.exists() else "none", "dropped": dropped}
        yield _Entry(run_dir / PACKED_FILE, (run_dir / "status.json").stat().st_mtime,
                     (json.dumps(marker, indent=2) + "\n").encode())
