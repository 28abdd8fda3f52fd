"""LAMMPS text dumps of the pipe (``id type mass x y z vx vy vz``, sorted by id): writer and readers.

Every disk is type 1 of mass 1 [m]; dumps written before those two columns existed
(``id x y z vx vy vz``) are read as well.

:func:`iter_frames` is the fast streaming reader (pandas, imported when the first frame is
parsed); :func:`iter_frames_mdanalysis` gives the same frames through MDAnalysis, to float32
precision, for cross-checks.
"""

from __future__ import annotations

import io
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lmpgran.errors import DumpFormatError, ParameterError
from lmpgran.io import insitu
from lmpgran.model.params import SimulationParams
from lmpgran.optional import require

#: the columns the deck and :func:`append_frame` write
DUMP_COLUMNS = ("id", "type", "mass", "x", "y", "z", "vx", "vy", "vz")
#: the columns :func:`iter_frames_mdanalysis` needs (older dumps lack type and mass)
MDANALYSIS_COLUMNS = ("id", "x", "y", "z", "vx", "vy", "vz")


@dataclass(frozen=True)
class Frame:
    """One snapshot of the pipe, atoms in id order.

    Attributes
    ----------
    step : int
        Time step of the snapshot.
    ids : numpy.ndarray
        Atom ids, shape (N,), ascending.
    positions : numpy.ndarray
        Centres (x, y), shape (N, 2) float64 [d]; x = 0 is the pipe's axis, y = 0 the bottom.
    velocities : numpy.ndarray
        (v_x, v_y), shape (N, 2) float64 [d/tau].
    box : numpy.ndarray
        [[xlo, xhi], [ylo, yhi]] of the simulation box [d].
    """

    step: int
    ids: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    box: np.ndarray

    @property
    def n_atoms(self) -> int:
        return len(self.ids)


def append_frame(path: str | Path, step: int, positions: np.ndarray, velocities: np.ndarray,
                 params: SimulationParams) -> None:
    """Append one frame in the format of the deck's dump (10 significant digits).

    The box is the pipe, x in [-a/2, a/2], y from 0 to just above the highest disk [d]; every
    disk is type 1 of mass 1 [m].
    """
    n = len(positions)
    top = float(positions[:, 1].max()) + params.diameter if n else params.diameter
    table = np.column_stack([np.arange(1, n + 1), np.ones(n), np.ones(n), positions[:, 0], positions[:, 1],
                             np.zeros(n), velocities[:, 0], velocities[:, 1], np.zeros(n)])
    header = (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff fm pp\n"
              f"{-0.5 * params.width:.16e} {0.5 * params.width:.16e}\n0.0 {top:.16e}\n-0.5 0.5\n"
              f"ITEM: ATOMS {' '.join(DUMP_COLUMNS)}\n")
    with open(path, "a") as fh:
        fh.write(header)
        np.savetxt(fh, table, fmt=["%d", "%d"] + ["%.10g"] * 7)


def truncate_dump(path: Path, before_step: int) -> None:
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



def last_frame_step(path: str | Path) -> int | None:
    """Timestep of the last whole frame of a text dump (its atom lines all there), None when it holds
    none; reads only the file's tail."""
    def measure(lines: list[bytes], i: int) -> tuple[int, int]:
        return int(lines[i + 1]), 9 + int(lines[i + 3])        # 9 header lines, then one per atom

    return insitu.last_block_step(path, lambda line: line.strip() == b"ITEM: TIMESTEP", measure)

def last_frame_text(path: str | Path) -> bytes:
    """The text of the last whole frame of a text dump, exactly as written (b"" when it holds none)."""
    import mmap

    step = last_frame_step(path)
    if step is None:
        return b""
    with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
        start = end = data.rfind(b"ITEM: TIMESTEP\n%d\n" % step)

        def skip(lines: int) -> int:
            at = end
            for _ in range(lines):
                at = data.find(b"\n", at) + 1
            return at

        end = skip(4)           # ITEM: TIMESTEP, the step, ITEM: NUMBER OF ATOMS, the number
        n_atoms = int(data[data.rfind(b"\n", start, end - 1) + 1:end])
        end = skip(5 + n_atoms)  # ITEM: BOX BOUNDS and its 3 lines, ITEM: ATOMS, one line per atom
        return data[start:end]


# ----- readers ---------------------------------------------------------------
#: bytes read from a dump at a time; a reader holds about this plus one frame
READ_CHUNK_BYTES = 1 << 20
#: small frames are parsed together, up to this many bytes of atom lines per pandas call
BATCH_BYTES = 1 << 18
#: columns the readers need in ``ITEM: ATOMS`` (any order; others are ignored)
NEEDED_COLUMNS = ("id", "x", "y", "vx", "vy")


class TruncatedDumpWarning(UserWarning):
    """The last frame of a dump is incomplete (the run stopped while writing it) and is skipped."""


class _Cut(Exception):
    """The file ends inside a frame."""


@dataclass(frozen=True)
class _RawFrame:
    """One complete frame as found in the file, its atom lines not parsed yet."""

    index: int                  # position among the frames of the file, from 0
    line: int                   # line number of its ``ITEM: TIMESTEP``, from 1
    step: int
    n_atoms: int
    box: np.ndarray             # [[xlo, xhi], [ylo, yhi]] [d]
    columns: tuple[str, ...]
    atoms: bytes                # its n_atoms lines after ``ITEM: ATOMS``


class _Lines:
    """A binary file consumed line by line or block by block, read READ_CHUNK_BYTES at a time.

    The buffer always keeps the byte before the read position (a newline at a line start; the
    file start counts as one), so that a block search for ``\\nITEM:`` also sees an empty block.
    """

    def __init__(self, fh):
        self._fh = fh
        self._buf = b"\n"
        self._pos = 1
        self.number = 1             # number of the next line

    def _fill(self) -> bool:
        """Append at least READ_CHUNK_BYTES (or the unread size: geometric growth); False at the end."""
        rest, self._buf = self._buf[self._pos - 1:], b""       # the old buffer freed before reading
        data = self._fh.read(max(READ_CHUNK_BYTES, len(rest)))
        self._buf = rest + data
        self._pos = 1
        return bool(data)

    def rest(self) -> bytes:
        """The partial line left at the end of the file, once next_line has returned None."""
        return self._buf[self._pos:]

    def next_line(self) -> bytes | None:
        """The next complete line without its newline, or None if the file ends first."""
        while (end := self._buf.find(b"\n", self._pos)) < 0:
            if not self._fill():
                return None
        line = self._buf[self._pos:end]
        self._pos = end + 1
        self.number += 1
        return line

    def block(self, n: int) -> tuple[bytes, int]:
        """The next ``n`` complete lines, or fewer if a line starting with ``ITEM:`` or the end of
        the file comes first; returned with their number."""
        scan = self._pos - 1
        while (cut := self._buf.find(b"\nITEM:", scan)) < 0:
            scanned = len(self._buf) - self._pos + 1
            if not self._fill():
                cut = self._buf.rfind(b"\n", self._pos - 1)
                break
            scan = max(0, scanned - 5)
        end = cut + 1
        found = self._buf.count(b"\n", self._pos, end)
        if found > n:
            end = self._pos
            for _ in range(n):
                end = self._buf.index(b"\n", end) + 1
        lines = self._buf[self._pos:end]
        self._pos = end
        self.number += min(found, n)
        return lines, min(found, n)


def _format_error(path: Path, line: int, expected: str, got: bytes) -> DumpFormatError:
    text = got.decode(errors="replace")
    text = text if len(text) <= 80 else text[:77] + "..."
    return DumpFormatError(f"{path}, line {line}: expected {expected}, got {text!r}")


def _numbers(line: bytes, path: Path, number: int, kind, count: int, expected: str) -> list:
    try:
        values = [kind(field) for field in line.split()]
    except ValueError:
        values = []
    if len(values) != count:
        raise _format_error(path, number, expected, line)
    return values


def _raw_frames(path: Path, text: bytes | None = None):
    """Yield the complete frames of ``path`` (or of ``text``, read as that file's) in file order; warn
    and stop at a truncated last one."""
    with open(path, "rb") if text is None else io.BytesIO(text) as fh:
        lines = _Lines(fh)
        index, first, step, n_atoms = 0, 1, None, 0

        def need() -> bytes:
            line = lines.next_line()
            if line is None:
                raise _Cut
            return line

        def expect(line: bytes, title: bytes, whole: bool) -> None:
            if not (line.strip() == title if whole else line.startswith(title)):
                raise _format_error(path, lines.number - 1, repr(title.decode()), line)

        try:
            while True:
                line = lines.next_line()
                while line is not None and not line.strip():
                    line = lines.next_line()
                first, previous, step = lines.number - (line is not None), step, None
                if line is None:
                    tail = lines.rest().strip()
                    if tail and b"ITEM: TIMESTEP".startswith(tail):
                        raise _Cut
                    if tail:
                        raise _format_error(path, lines.number, "'ITEM: TIMESTEP' (a LAMMPS text dump)", tail)
                    return
                if line.strip() != b"ITEM: TIMESTEP":
                    after = (f" after the {n_atoms} atom lines of the frame at step {previous}" if index else "")
                    raise _format_error(path, first, f"'ITEM: TIMESTEP' (a LAMMPS text dump){after}", line)
                step, = _numbers(need(), path, lines.number - 1, int, 1, "the time step (a whole number)")
                expect(need(), b"ITEM: NUMBER OF ATOMS", whole=True)
                n_atoms, = _numbers(need(), path, lines.number - 1, int, 1, "the number of atoms")
                bounds = need()
                expect(bounds, b"ITEM: BOX BOUNDS", whole=False)
                if b"xy" in bounds.split():
                    raise _format_error(path, lines.number - 1, "an orthogonal box (not triclinic)", bounds)
                box = np.array([_numbers(need(), path, lines.number - 1, float, 2, "'lo hi' of the box")
                                for _ in range(3)])[:2]
                header = need()
                expect(header, b"ITEM: ATOMS", whole=False)
                columns = tuple(header.decode(errors="replace").split()[2:])
                if any(name not in columns for name in NEEDED_COLUMNS):
                    raise _format_error(path, lines.number - 1, f"columns {' '.join(NEEDED_COLUMNS)} in any order",
                                        header)
                atoms, found = lines.block(n_atoms)
                if found < n_atoms:
                    if lines.next_line() is None:
                        raise _Cut
                    raise DumpFormatError(f"{path}, line {first}: the frame at step {step} declares {n_atoms} "
                                          f"atoms but has {found} atom lines before the next 'ITEM:' line")
                yield _RawFrame(index, first, step, n_atoms, box, columns, atoms)
                index += 1
        except _Cut:
            warnings.warn(f"{path}: the file ends inside its last frame (line {first}, step "
                          f"{'unknown' if step is None else step}), probably cut by a stopped run; "
                          f"skipped, {index} complete frames read", TruncatedDumpWarning, stacklevel=3)


def _atoms_error(batch: list[_RawFrame], path: Path) -> DumpFormatError:
    """Name the first atom line in ``batch`` that is not one number per column."""
    expected = f"{len(batch[0].columns)} numbers ({' '.join(batch[0].columns)})"
    for raw in batch:
        for k, line in enumerate(raw.atoms.splitlines()):
            try:
                numbers = [float(field) for field in line.split()]
            except ValueError:
                numbers = []
            if len(numbers) != len(raw.columns) or any(math.isnan(v) for v in numbers):
                return _format_error(path, raw.line + 9 + k, expected, line)
    return DumpFormatError(f"{path}, line {batch[0].line}: the atom lines of the frames from step {batch[0].step} "
                           f"could not be read as {expected}")


def _parse(batch: list[_RawFrame], path: Path) -> Iterator[Frame]:
    """The frames of ``batch`` (same columns), their atom lines parsed by one pandas call, sorted by id."""
    import pandas as pd

    # pandas >= 3 parses floats exactly (round trip) by default; older pandas must be asked to
    exact_floats = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    column = {name: i for i, name in enumerate(batch[0].columns)}
    counts = [raw.n_atoms for raw in batch]
    table = np.empty((0, len(column)))
    if sum(counts):
        try:
            table = pd.read_csv(io.BytesIO(b"".join(raw.atoms for raw in batch)), sep=r"\s+", header=None,
                                engine="c", na_filter=False, dtype=np.float64, **exact_floats).to_numpy()
        except ValueError as exc:           # pandas' ParserError and EmptyDataError included
            raise _atoms_error(batch, path) from exc
        if table.shape != (sum(counts), len(column)):
            raise _atoms_error(batch, path)
    for raw, rows in zip(batch, np.split(table, np.cumsum(counts)[:-1])):
        ids = rows[:, column["id"]].astype(np.int64)
        positions = rows[:, [column["x"], column["y"]]]           # copies: a frame holds no batch memory
        velocities = rows[:, [column["vx"], column["vy"]]]
        if np.any(ids[1:] <= ids[:-1]):
            order = np.argsort(ids, kind="stable")
            ids, positions, velocities = ids[order], positions[order], velocities[order]
            if np.any(twice := ids[1:] == ids[:-1]):
                raise DumpFormatError(f"{path}, line {raw.line}: atom id {ids[1:][twice][0]} appears more than "
                                      f"once in the frame at step {raw.step}")
        yield Frame(step=raw.step, ids=ids, positions=positions, velocities=velocities, box=raw.box)


def _check_slice(start, stop, step) -> None:
    for name, value, lowest in (("start", start, 0), ("stop", stop, 0), ("step", step, 1)):
        if not (value is None and name == "stop") and not (isinstance(value, int) and value >= lowest):
            raise ParameterError(name, value, f"a whole number >= {lowest}" + (" or None" if name == "stop" else ""))


def iter_frames(path: str | Path, start: int = 0, stop: int | None = None, step: int = 1) -> Iterator[Frame]:
    """Stream the frames of a LAMMPS text dump (NumPy/pandas, no MDAnalysis).

    Memory stays about READ_CHUNK_BYTES + BATCH_BYTES + one frame, whatever the file size.  The
    atom lines of consecutive frames, up to BATCH_BYTES (or one larger frame), are parsed by one
    pandas C-engine call, not line by line; values are the float64 nearest to the text written.

    Parameters
    ----------
    path : str or Path
        A dump in LAMMPS text format (``dump custom``): header items TIMESTEP, NUMBER OF ATOMS,
        orthogonal BOX BOUNDS, then ``ITEM: ATOMS`` naming the columns, which must include
        ``id x y vx vy`` in any order (others, e.g. z and vz, are ignored).
    start, stop, step : int
        Frames ``start, start + step, ...`` below ``stop`` (None: to the end), counted from 0 in
        file order, as in ``range``.  Skipped frames are delimited but not parsed.

    Yields
    ------
    Frame
        ids ascending (frames not sorted by id are sorted), positions (x, y) [d], velocities
        (v_x, v_y) [d/tau], box [[xlo, xhi], [ylo, yhi]] [d].  The number of atoms may change
        from frame to frame.

    Raises
    ------
    DumpFormatError
        The file is not such a dump, lacks a needed column, or a complete frame is malformed;
        the message names the file, the line and what was expected there.
    lmpgran.errors.ParameterError
        start, stop or step is not a whole number in range (start, stop >= 0, step >= 1).

    Warns
    -----
    TruncatedDumpWarning
        The file ends inside its last frame (a run stopped while writing): that frame is skipped
        after all complete frames were yielded.
    """
    _check_slice(start, stop, step)
    path = Path(path)
    batch, size = [], 0
    for raw in _raw_frames(path):
        if stop is not None and raw.index >= stop:
            break
        if raw.index < start or (raw.index - start) % step:
            continue
        if batch and (size + len(raw.atoms) > BATCH_BYTES or raw.columns != batch[0].columns):
            yield from _parse(batch, path)
            batch, size = [], 0
        batch.append(raw)
        size += len(raw.atoms)
    if batch:
        yield from _parse(batch, path)


def last_frame(path: str | Path) -> Frame | None:
    """The last whole frame of a text dump, as :func:`iter_frames` gives it, None when it holds none;
    reads only the file's tail (a line number in a DumpFormatError counts from that frame)."""
    text = last_frame_text(path)
    return next(_parse(list(_raw_frames(Path(path), text)), Path(path))) if text else None


def iter_frames_mdanalysis(path: str | Path, start: int = 0, stop: int | None = None,
                           step: int = 1) -> Iterator[Frame]:
    """The frames of :func:`iter_frames`, with positions, velocities and ids read by MDAnalysis.

    ``MDAnalysis.Universe(path, format="LAMMPSDUMP")`` (its DumpReader, which reads vx vy vz
    when all three columns are present, and sorts atoms by id).  It stores float32 and moves
    the box origin to 0; the origin (xlo, ylo) is added back here in float64, so positions and
    velocities are float64 arrays accurate to float32 only: about 6e-8 relative to each
    velocity, and to max(|x|, |x - xlo|) for a position.  MDAnalysis keeps only the box
    lengths, so steps and boxes come from a first pass over the headers with the fast reader's
    scanner, which also checks what MDAnalysis does not:

    - atom count changing between frames: MDAnalysis locates frames by counting
      N_first + 9 lines per frame, raises an unhelpful error on reaching such a frame or
      silently drops it when it is the last one; refused here before reading;
    - truncated last frame: MDAnalysis drops it silently if lines are missing, and fails on
      (or misreads) a last line cut mid-way; here it is skipped with the same
      TruncatedDumpWarning as :func:`iter_frames`, issued before the first frame.

    Parameters
    ----------
    path : str or Path
        A dump as for :func:`iter_frames`, with all of ``id x y z vx vy vz`` (``type`` and
        ``mass`` too in dumps of this version: without them MDAnalysis sets every type to 1
        and every mass to 1.0, which is what they are, and its warnings are silenced here).
    start, stop, step : int
        As for :func:`iter_frames`.

    Yields
    ------
    Frame
        As :func:`iter_frames`, to float32 precision.

    Raises
    ------
    DumpFormatError
        As :func:`iter_frames`; also if the number of atoms changes (use :func:`iter_frames`) or
        a column MDAnalysis needs is missing.
    """
    MDAnalysis = require("MDAnalysis", extra="mdanalysis")

    _check_slice(start, stop, step)
    path = Path(path)
    headers = [(raw.line, raw.step, raw.n_atoms, raw.box, raw.columns) for raw in _raw_frames(path)]
    if not headers:
        return
    _, step0, n0 = headers[0][:3]
    for line, at_step, n_atoms, _, columns in headers:
        if n_atoms != n0:
            raise DumpFormatError(
                f"{path}, line {line}: the number of atoms changes from {n0} (step {step0}) to {n_atoms} "
                f"(step {at_step}); MDAnalysis reads only dumps with a fixed number of atoms: "
                "read this file with lmpgran.io.dumps.iter_frames")
        if missing := [name for name in MDANALYSIS_COLUMNS if name not in columns]:
            raise DumpFormatError(f"{path}, line {line + 8}: the MDAnalysis reader needs columns "
                                  f"{' '.join(MDANALYSIS_COLUMNS)}; missing {' '.join(missing)} (iter_frames does "
                                  "not)")
    with warnings.catch_warnings():           # it guesses masses and types, which older dumps lack
        warnings.filterwarnings("ignore", r"(Guessed all Masses|Set all atom types)", UserWarning)
        universe = MDAnalysis.Universe(str(path), format="LAMMPSDUMP", dt=1.0)   # dt unused: no warning
    ids = universe.atoms.ids.astype(np.int64)
    stop = len(headers) if stop is None else min(stop, len(headers))
    for ts in universe.trajectory[start:stop:step]:
        line, at_step, _, box, _ = headers[ts.frame]
        if ts.data["step"] != at_step:
            raise RuntimeError(f"{path}: MDAnalysis read step {ts.data['step']} as frame {ts.frame}, "
                               f"which is step {at_step} (line {line})")
        yield Frame(step=at_step, ids=ids.copy(), positions=ts.positions[:, :2] + box[:, 0],
                    velocities=ts.velocities[:, :2].astype(np.float64), box=box.copy())
