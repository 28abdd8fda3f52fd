"""The in-situ outputs of a run, as the deck's fixes write them.

``series.dat`` (fix ave/time): one line per sample, ``step L L_net cm_y ke resets``, with
``L = sum_i |x_i v_yi| / N`` as the paper prints it and ``L_net = |sum_i x_i v_yi| / N``.

``profile.dat`` (fix ave/chunk over ``compute chunk/atom bin/1d y 0 d``, compressed to the
rows holding atoms): per sample a line ``step n_rows total_count``, then one line per row
``chunk orig_id y_centre count mean_vy``.  Rows are those of the paper's lattice of d x d
cells, counted from the bottom up to ``SimulationParams.profile_top`` (a disk above it is
counted in the top row), so the counts of a sample sum to the number of disks.  The reference engine writes both files in the same format.

With ``SimulationParams.structure_interval`` > 0 the LAMMPS deck also writes the solid structure
of :mod:`lmpgran.analysis.structure`, measured by the plugin's ``compute solid/atom``:
``structure.dat`` (fix ave/time), one line per sample, ``step n_solid largest_cluster mean_psi6``
(solid disks, disks in the largest cluster of touching solid disks, mean |psi6| over all disks);
``solid_profile.dat`` (fix ave/chunk on the same rows as profile.dat), per sample a line
``step n_rows total_count``, then per row ``chunk orig_id y_centre count solid_mean``, the mean
solid flag of the row's disks (its solid centres: count x solid_mean).  The reference engine
refuses structure_interval > 0.

Each file is read into NumPy columns (``*_columns``: what the Parquet export of a run writes);
the ``read_*`` functions give the same as a pandas DataFrame, importing pandas only then.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

SERIES_COLUMNS = ("step", "L", "L_net", "cm_y", "ke", "resets")
SERIES_HEADER = "# TimeStep v_L v_L_net v_cm_y c_ke f_bottom\n"
PROFILE_HEADER = "# Timestep Number-of-chunks Total-count\n# Chunk OrigID Coord1 Ncount vy\n"
PROFILE_COLUMNS = ("step", "y", "count", "vy")
STRUCTURE_COLUMNS = ("step", "n_solid", "largest_cluster", "mean_psi6")
SOLID_PROFILE_COLUMNS = ("step", "y", "count", "solid")

#: the unit of each column of the tables read from the in-situ files (their Parquet caches carry
#: them: lmpgran.io.tables), by table: series, profile, structure, solid_profile
UNITS = {
    "series": {"step": "-", "time": "tau", "L": "d^2/tau", "L_net": "d^2/tau", "cm_y": "d", "ke": "m d^2/tau^2",
               "resets": "-"},
    "profile": {"step": "-", "y": "d", "count": "-", "vy": "d/tau"},
    "structure": {"step": "-", "n_solid": "-", "largest_cluster": "-", "mean_psi6": "-"},
    "solid_profile": {"step": "-", "y": "d", "count": "-", "solid": "-"},
}

#: the columns of a table read from an in-situ file: name -> values, one per sample (or row of a sample)
Columns = dict[str, np.ndarray]


def _sample_lines(path: str | Path) -> tuple[list[str], list[int]]:
    """The whole non-comment, non-blank lines and their line numbers; a torn last line (no newline) is left out."""
    with open(path, errors="replace") as fh:
        lines = fh.read().split("\n")[:-1]             # the last piece is torn or empty
    numbers = [number for number, line in enumerate(lines, start=1) if line.strip() and not line.startswith("#")]
    return [lines[number - 1] for number in numbers], numbers


def _parse_numbers(lines: list[str], numbers: list[int], n_fields: int, complaint) -> np.ndarray:
    """``lines`` as an (n_lines, n_fields) float array, or ValueError(complaint(number, line)) naming
    the first line that is not ``n_fields`` numbers."""
    try:
        table = np.loadtxt(lines, comments=None, ndmin=2) if lines else np.empty((0, n_fields))
    except ValueError:
        table = None
    if table is None or table.shape[1] != n_fields:
        number, line = next((number, line) for number, line in zip(numbers, lines)
                            if not _holds_numbers(line, n_fields))
        raise ValueError(complaint(number, line))
    return table


def _holds_numbers(line: str, n_fields: int) -> bool:
    """Whether ``line`` is ``n_fields`` numbers (as :func:`numpy.loadtxt` reads them)."""
    try:
        return np.loadtxt([line], comments=None, ndmin=2).shape == (1, n_fields)
    except ValueError:
        return False


def _refuse_unless(ok: np.ndarray, lines: list[str], numbers: list[int], complaint) -> None:
    """ValueError(complaint(number, line)) for the first line whose ``ok`` is False."""
    if not ok.all():
        first = int(np.argmin(ok))
        raise ValueError(complaint(numbers[first], lines[first]))


def _whole(values: np.ndarray) -> np.ndarray:
    """Whether each value is a finite whole number."""
    return np.isfinite(values) & (values == np.floor(values))


def _keep_last(columns: Columns, *keys: str) -> Columns:
    """The rows of ``columns`` that are the last of their value of ``keys``, in file order (a resumed
    run's file may repeat the steps at which it resumed)."""
    n_rows = len(columns[keys[0]])
    order = np.lexsort((np.arange(n_rows), *(columns[key] for key in reversed(keys))))
    last = np.ones(n_rows, dtype=bool)
    last[:-1] = np.any([columns[key][order][1:] != columns[key][order][:-1] for key in keys], axis=0)
    kept = np.sort(order[last])
    return {name: values[kept] for name, values in columns.items()}


def _read_rows(path: str | Path, columns: tuple[str, ...], valid=None) -> Columns:
    """A one-line-per-sample file as columns named ``columns`` (step int64, the rest float64), the
    last line of a repeated step kept.

    Raises ValueError naming the line when a whole line is not a sample: not len(columns)
    numbers, a step that is not a whole number, or ``valid(table)`` (a bool per line) False.
    """
    lines, numbers = _sample_lines(path)

    def complaint(number: int, line: str) -> str:
        return f"line {number} of {path} is not a sample ({' '.join(columns)}): {line.strip()[:60]!r}"

    table = _parse_numbers(lines, numbers, len(columns), complaint)
    ok = _whole(table[:, 0])
    if valid is not None:
        ok &= valid(table)
    _refuse_unless(ok, lines, numbers, complaint)
    read = {name: table[:, i] for i, name in enumerate(columns)}
    read["step"] = read["step"].astype(np.int64)
    return _keep_last(read, "step")


def series_columns(path: str | Path, time_step: float) -> Columns:
    """Series as columns step, time [tau], L, L_net [d^2/tau], cm_y [d], ke [m d^2/tau^2], resets [-];
    a partly written last line is dropped.

    Raises ValueError naming the line when a whole line is not a sample.
    """
    read = _read_rows(path, SERIES_COLUMNS)
    read["resets"] = read["resets"].astype(np.int64)
    return {"step": read["step"], "time": read["step"] * time_step,
            **{name: read[name] for name in SERIES_COLUMNS[1:]}}


def read_series(path: str | Path, time_step: float) -> pd.DataFrame:
    """:func:`series_columns` as a DataFrame."""
    import pandas as pd
    return pd.DataFrame(series_columns(path, time_step))


#: bytes of a file's end read first when looking for its last whole sample (doubled until one is found)
TAIL_BYTES = 4096


def _tail_lines(path: str | Path, size: int) -> tuple[list[bytes], bool]:
    """The whole lines among the last ``size`` bytes of ``path`` (a torn last line left out) and
    whether they reach back to the file's start."""
    with open(path, "rb") as fh:
        start = max(0, fh.seek(0, 2) - size)
        fh.seek(start)
        lines = fh.read().split(b"\n")[:-1]            # the last piece is torn or empty
    return (lines if start == 0 else lines[1:]), start == 0     # the first may be the end of a line


def last_block_step(path: str | Path, is_header, measure) -> int | None:
    """Step of the last whole block of a file of blocks, reading only as much of its end as that takes;
    None when it holds no whole block.

    A block is a line for which ``is_header(line)`` holds and the lines after it;
    ``measure(lines, i)`` gives (step, number of lines) of the block starting at ``lines[i]`` and
    raises ValueError or IndexError for one it cannot read (which is passed over).
    """
    size = TAIL_BYTES
    while True:
        lines, at_start = _tail_lines(path, size)
        starts = [i for i, line in enumerate(lines) if is_header(line)]
        for i, end in zip(reversed(starts), [len(lines), *reversed(starts[1:])]):
            try:
                step, length = measure(lines, i)
            except (ValueError, IndexError):
                continue
            if end - i >= length:
                return step
        if at_start:
            return None
        size *= 2


def _is_sample_line(line: bytes) -> bool:
    """Whether ``line`` is a sample (or, in a chunk file, a sample's header): not blank, a comment or a row."""
    return bool(line.strip()) and not line[:1].isspace() and not line.startswith(b"#")


def last_sample_step(path: str | Path, default: int | None = 0) -> int | None:
    """Step of the last complete line of a one-line-per-sample file (series.dat, structure.dat), reading
    only the file's tail (cheap while a run writes); ``default`` when it holds none or cannot be read."""
    try:
        step = last_block_step(path, _is_sample_line, lambda lines, i: (int(lines[i].split()[0]), 1))
    except OSError:
        return default
    return default if step is None else step


def last_chunk_sample_step(path: str | Path) -> int | None:
    """Step of the last sample of a fix ave/chunk file (profile.dat, solid_profile.dat) whose rows are all
    there, None when it holds none; reads only the file's tail."""
    def measure(lines: list[bytes], i: int) -> tuple[int, int]:
        step, n_rows = lines[i].split()[:2]
        return int(step), 1 + int(n_rows)

    return last_block_step(path, _is_sample_line, measure)


def format_series_row(step: int, L: float, L_net: float, cm_y: float, ke: float, resets: int) -> str:
    """One series.dat line: L, L_net [d^2/tau], cm_y [d], ke [m d^2/tau^2], resets [-]."""
    return f"{step} {L:.12g} {L_net:.12g} {cm_y:.12g} {ke:.12g} {resets}\n"


def _read_chunk_samples(path: str | Path, value_name: str) -> Columns:
    """Columns step, y, count, value (step and count int64) of every row of every complete sample of a
    fix ave/chunk file, the last of a repeated (step, y) kept.

    A sample is a header line ``step n_rows total`` and the ``n_rows`` lines ``chunk id y count
    value`` after it; a sample cut short (a torn file) is left out.  Raises ValueError naming the
    line when a line is neither.
    """
    lines, numbers = _sample_lines(path)

    def complaint(number: int, line: str) -> str:
        return (f"line {number} of {path} is neither a sample header (step n_rows total) nor a row "
                f"(chunk id y count {value_name}): {line.strip()[:60]!r}")

    is_header = np.array([not line[0].isspace() for line in lines], dtype=bool)
    header_at = np.flatnonzero(is_header)
    steps, expected = [], []
    for i in header_at:
        fields = lines[i].split()
        try:
            steps.append(int(fields[0]))
            expected.append(int(fields[1]))
        except (ValueError, IndexError):
            raise ValueError(complaint(numbers[i], lines[i])) from None
    row_at = np.flatnonzero(~is_header)
    sample = np.searchsorted(header_at, row_at) - 1         # the header each row follows (-1: none)
    if len(row_at) and sample[0] < 0:
        raise ValueError(complaint(numbers[row_at[0]], lines[row_at[0]]))
    row_lines, row_numbers = [lines[i] for i in row_at], [numbers[i] for i in row_at]
    rows = _parse_numbers(row_lines, row_numbers, 5, complaint)
    _refuse_unless(np.isfinite(rows[:, 3]), row_lines, row_numbers, complaint)     # a count
    steps, expected = np.array(steps, dtype=np.int64), np.array(expected, dtype=np.int64)
    rank = np.arange(len(row_at)) - np.searchsorted(sample, sample)    # position of each row in its sample
    found = np.bincount(sample, minlength=len(header_at))
    complete = (found >= expected)[sample] & (rank < expected[sample])
    return _keep_last({"step": steps[sample][complete], "y": rows[complete, 2],
                       "count": rows[complete, 3].astype(np.int64), "value": rows[complete, 4]}, "step", "y")


def profile_columns(path: str | Path) -> Columns:
    """Rows of every complete profile sample: step, y (row centre [d]), count, vy (row mean [d/tau])."""
    read = _read_chunk_samples(path, "vy")
    return {"step": read["step"], "y": read["y"], "count": read["count"], "vy": read["value"]}


def read_profile(path: str | Path) -> pd.DataFrame:
    """:func:`profile_columns` as a DataFrame."""
    import pandas as pd
    return pd.DataFrame(profile_columns(path))


def structure_columns(path: str | Path) -> Columns:
    """structure.dat as columns step, n_solid, largest_cluster (int64), mean_psi6 [-]; a torn last line is dropped.

    Raises ValueError naming the line when a whole line is not a sample (four numbers, the counts
    whole numbers in [0, inf), |psi6| in [0, 1]).
    """
    def valid(table: np.ndarray) -> np.ndarray:
        n_solid, largest, psi6 = table[:, 1], table[:, 2], table[:, 3]
        return _whole(n_solid) & _whole(largest) & (largest >= 0) & (largest <= n_solid) & (psi6 >= 0) & (psi6 <= 1)

    read = _read_rows(path, STRUCTURE_COLUMNS, valid)
    return {**read, "n_solid": read["n_solid"].astype(np.int64),
            "largest_cluster": read["largest_cluster"].astype(np.int64)}


def read_structure(path: str | Path) -> pd.DataFrame:
    """:func:`structure_columns` as a DataFrame."""
    import pandas as pd
    return pd.DataFrame(structure_columns(path))


def solid_profile_columns(path: str | Path) -> Columns:
    """Rows of every complete solid-profile sample: step, y (row centre [d]), count, solid (solid centres).

    The file holds each row's mean solid flag; solid = count x mean, a whole number.  Raises
    ValueError naming the line when a line is neither a header nor a row, or a row's mean is
    not a fraction of its count.
    """
    read = _read_chunk_samples(path, "solid_mean")
    count, mean = read["count"], read["value"]
    solid = np.round(count * mean)
    bad = np.flatnonzero(~((mean >= 0) & (mean <= 1) & (np.abs(count * mean - solid) < 1e-6)))
    if len(bad):
        step, y, count_there, mean_there = (read["step"][bad[0]], read["y"][bad[0]], count[bad[0]],
                                            float(mean[bad[0]]))
        raise ValueError(f"{path}: at step {step}, row y = {y:g}: a mean solid flag {mean_there!r} that is not a "
                         f"fraction k/{count_there} of the row's {count_there} centres")
    return {"step": read["step"], "y": read["y"], "count": count, "solid": solid.astype(np.int64)}


def read_solid_profile(path: str | Path) -> pd.DataFrame:
    """:func:`solid_profile_columns` as a DataFrame."""
    import pandas as pd
    return pd.DataFrame(solid_profile_columns(path))


def format_profile_sample(step: int, positions: np.ndarray, velocities: np.ndarray, diameter: float) -> str:
    """One sample of profile.dat for given centres [d] and velocities [d/tau] (rows of height d from y = 0)."""
    rows = np.floor(positions[:, 1] / diameter).astype(np.int64)
    occupied, counts = np.unique(rows, return_counts=True)
    mean_vy = np.bincount(np.searchsorted(occupied, rows), weights=velocities[:, 1]) / counts
    lines = [f"{step} {len(occupied)} {len(rows)}\n"]
    lines += [f"  {i + 1} {row + 1} {(row + 0.5) * diameter:.12g} {count} {vy:.12g}\n"
              for i, (row, count, vy) in enumerate(zip(occupied, counts, mean_vy))]
    return "".join(lines)


def truncate_text_samples(path: Path, before_step: int) -> None:
    """Drop the samples of a series-like (series.dat, structure.dat) or chunk file (profile.dat,
    solid_profile.dat) at or after ``before_step``, and a torn last line.

    Raises ValueError naming the line when a sample's step cannot be read.
    """
    kept, keep = [], True
    for number, line in enumerate(path.read_text(errors="replace").splitlines(keepends=True), start=1):
        if line.startswith("#"):
            kept.append(line)
            continue
        if line.strip() and not line[0].isspace():   # a series row or a profile sample header
            try:
                keep = line.endswith("\n") and int(line.split()[0]) < before_step
            except ValueError:
                raise ValueError(f"line {number} does not start with a step: {line.strip()[:60]!r}") from None
        if keep and line.endswith("\n"):
            kept.append(line)
    path.write_text("".join(kept))
