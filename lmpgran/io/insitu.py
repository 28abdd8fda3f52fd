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
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

SERIES_COLUMNS = ("step", "L", "L_net", "cm_y", "ke", "resets")
SERIES_HEADER = "# TimeStep v_L v_L_net v_cm_y c_ke f_bottom\n"
PROFILE_HEADER = "# Timestep Number-of-chunks Total-count\n# Chunk OrigID Coord1 Ncount vy\n"
PROFILE_COLUMNS = ("step", "y", "count", "vy")
STRUCTURE_COLUMNS = ("step", "n_solid", "largest_cluster", "mean_psi6")
SOLID_PROFILE_COLUMNS = ("step", "y", "count", "solid")


def _sample_lines(path: str | Path):
    """(line number, line) of every whole non-comment line; a torn last line (no newline) is left out."""
    with open(path, errors="replace") as fh:
        for number, line in enumerate(fh, start=1):
            if line.endswith("\n") and not line.startswith("#") and line.strip():
                yield number, line


def _read_rows(path: str | Path, columns: tuple[str, ...], parse) -> pd.DataFrame:
    """The whole lines of a one-line-per-sample file, each ``parse``d from its fields (ValueError if it
    is not a sample), as a DataFrame of ``columns``, the last line of a repeated step kept.

    Raises ValueError naming the line when a whole line is not a sample.
    """
    rows = []
    for number, line in _sample_lines(path):
        fields = line.split()
        try:
            if len(fields) != len(columns):
                raise ValueError
            rows.append(parse(fields))
        except ValueError:
            raise ValueError(f"line {number} of {path} is not a sample ({' '.join(columns)}): "
                             f"{line.strip()[:60]!r}") from None
    frame = pd.DataFrame(rows, columns=list(columns))
    return frame.drop_duplicates("step", keep="last").reset_index(drop=True)


def read_series(path: str | Path, time_step: float) -> pd.DataFrame:
    """Series as a DataFrame (step, time [tau], L, L_net, cm_y, ke, resets); a partly written last line is dropped.

    Raises ValueError naming the line when a whole line is not a sample.
    """
    frame = _read_rows(path, SERIES_COLUMNS, lambda fields: [int(fields[0])] + [float(v) for v in fields[1:]])
    frame["resets"] = frame["resets"].astype("int64")
    frame.insert(1, "time", frame["step"] * time_step)
    return frame


def last_sample_step(path: str | Path, default: int = 0) -> int:
    """Step of the last complete line of series.dat, reading only the file's tail (cheap while a run writes)."""
    try:
        with open(path, "rb") as fh:
            fh.seek(0, 2)
            fh.seek(max(0, fh.tell() - 4096))
            lines = fh.read().split(b"\n")[:-1]            # the last piece is incomplete or empty
    except OSError:
        return default
    for line in reversed(lines):
        if line.strip() and not line.startswith(b"#"):
            try:
                return int(line.split()[0])
            except ValueError:
                continue
    return default


def format_series_row(step: int, L: float, L_net: float, cm_y: float, ke: float, resets: int) -> str:
    """One series.dat line: L, L_net [d^2/tau], cm_y [d], ke [m d^2/tau^2], resets [-]."""
    return f"{step} {L:.12g} {L_net:.12g} {cm_y:.12g} {ke:.12g} {resets}\n"


def _read_chunk_samples(path: str | Path, value_name: str) -> list[tuple[int, float, int, float]]:
    """(step, y, count, value) of every row of every complete sample of a fix ave/chunk file."""
    records, block, expected, step = [], [], 0, None
    for number, line in _sample_lines(path):
        fields = line.split()
        try:
            if not line[0].isspace():                    # a sample header: step n_rows total
                step, expected, block = int(fields[0]), int(fields[1]), []
            elif len(fields) == 5 and step is not None:
                block.append((step, float(fields[2]), int(float(fields[3])), float(fields[4])))
                if len(block) == expected:
                    records.extend(block)
            else:
                raise ValueError
        except (ValueError, IndexError):
            raise ValueError(f"line {number} of {path} is neither a sample header (step n_rows total) nor a "
                             f"row (chunk id y count {value_name}): {line.strip()[:60]!r}") from None
    return records


def read_profile(path: str | Path) -> pd.DataFrame:
    """Rows of every complete profile sample: step, y (row centre [d]), count, vy (row mean [d/tau])."""
    frame = pd.DataFrame(_read_chunk_samples(path, "vy"), columns=list(PROFILE_COLUMNS))
    return frame.drop_duplicates(["step", "y"], keep="last").reset_index(drop=True)


def read_structure(path: str | Path) -> pd.DataFrame:
    """structure.dat as a DataFrame (step, n_solid, largest_cluster, mean_psi6 [-]); a torn last line is dropped.

    Raises ValueError naming the line when a whole line is not a sample (four numbers, the counts
    whole numbers in [0, inf), |psi6| in [0, 1]).
    """
    def parse(fields: list[str]) -> list:
        step, n_solid, largest, psi6 = int(fields[0]), float(fields[1]), float(fields[2]), float(fields[3])
        if not (n_solid.is_integer() and largest.is_integer() and 0 <= largest <= n_solid and 0 <= psi6 <= 1):
            raise ValueError
        return [step, int(n_solid), int(largest), psi6]

    frame = _read_rows(path, STRUCTURE_COLUMNS, parse)
    return frame.astype({"step": "int64", "n_solid": "int64", "largest_cluster": "int64", "mean_psi6": "float64"})


def read_solid_profile(path: str | Path) -> pd.DataFrame:
    """Rows of every complete solid-profile sample: step, y (row centre [d]), count, solid (solid centres).

    The file holds each row's mean solid flag; solid = count x mean, a whole number.  Raises
    ValueError naming the line when a line is neither a header nor a row, or a row's mean is
    not a fraction of its count.
    """
    records = []
    for step, y, count, mean in _read_chunk_samples(path, "solid_mean"):
        solid = round(count * mean)
        if not (0 <= mean <= 1 and abs(count * mean - solid) < 1e-6):
            raise ValueError(f"{path}: at step {step}, row y = {y:g}: a mean solid flag {mean!r} that is not a "
                             f"fraction k/{count} of the row's {count} centres")
        records.append((step, y, count, solid))
    frame = pd.DataFrame(records, columns=list(SOLID_PROFILE_COLUMNS))
    frame = frame.drop_duplicates(["step", "y"], keep="last").reset_index(drop=True)
    return frame.astype({"step": "int64", "count": "int64", "solid": "int64"})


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
