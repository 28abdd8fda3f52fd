"""Parquet tables with units: every table lmpgran writes goes through :func:`write_parquet`.

Each column's unit is in its Arrow field metadata under ``b"unit"`` (e.g. ``b"d^2/tau"``; ``-``
for a count or a pure number), in the package's units: LAMMPS ``lj`` with m = 1, lengths in d,
times in tau.  Text columns and columns of no known unit carry none.  Read them back with
:func:`read_units` or ``pyarrow.parquet.read_schema(path).field(name).metadata``; tables lmpgran
reads back go through :func:`read_table`, which refuses one it cannot use in one line.
"""

from __future__ import annotations

import json

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lmpgran.errors import InputFileError, one_line

if TYPE_CHECKING:
    import pandas as pd

#: the key of what a table was made from in its Arrow schema metadata
SOURCE_KEY = b"lmpgran_source"
#: the key of a column's unit in its Arrow field metadata
UNIT_KEY = b"unit"
#: the NumPy column types :func:`write_parquet` takes without pandas
_NUMPY_TYPES = (np.dtype(np.int64), np.dtype(np.float64))


def _arrow_table(table):
    """``table`` (int64/float64 NumPy columns, or a DataFrame) as a pyarrow Table.

    NumPy columns become Arrow arrays from their buffers: ``pyarrow.table`` and ``pyarrow.array``
    import pandas, which a run does not otherwise need.
    """
    import pyarrow as pa

    if not isinstance(table, Mapping):
        return pa.Table.from_pandas(table, preserve_index=False)
    arrays = []
    for name, values in table.items():
        if values.dtype not in _NUMPY_TYPES:
            raise TypeError(f"column {name!r} is {values.dtype}, not int64 or float64")
        values = np.ascontiguousarray(values)
        arrays.append(pa.Array.from_buffers(pa.from_numpy_dtype(values.dtype), len(values),
                                            [None, pa.py_buffer(values)]))
    return pa.Table.from_arrays(arrays, names=list(table))


def write_parquet(table: Mapping[str, np.ndarray] | pd.DataFrame, path: str | Path,
                  units: Mapping[str, str], source: Mapping[str, int] | None = None) -> None:
    """Write ``table`` to ``path`` as Parquet, each column named in ``units`` with its unit.

    Parameters
    ----------
    table : mapping of str to numpy.ndarray, or pandas.DataFrame
        NumPy columns (int64 or float64: written without importing pandas) or a DataFrame
        (written as ``DataFrame.to_parquet(index=False)`` writes it).
    path : str or Path
        The file to write.
    units : mapping of str to str
        Column name -> unit text (``"d^2/tau"``, ``"-"`` for a pure number); names that are no
        column of ``table`` are ignored, so one mapping may serve several tables.
    source : mapping of str to int, optional
        What the table was made from (e.g. the size and mtime of a raw file), kept in the schema's
        metadata for :func:`read_source`.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = _arrow_table(table)
    fields = [field.with_metadata({**(field.metadata or {}), UNIT_KEY: units[field.name].encode()})
              if field.name in units else field for field in arrow.schema]
    metadata = dict(arrow.schema.metadata or {})
    if source is not None:
        metadata[SOURCE_KEY] = json.dumps(dict(source), sort_keys=True).encode()
    schema = pa.schema(fields, metadata=metadata or None)
    pq.write_table(pa.Table.from_arrays(arrow.columns, schema=schema), path)


def read_source(path: str | Path) -> dict | None:
    """The ``source`` :func:`write_parquet` recorded in the Parquet table at ``path``, None without one."""
    import pyarrow.parquet as pq

    recorded = (pq.read_schema(path).metadata or {}).get(SOURCE_KEY)
    return None if recorded is None else json.loads(recorded)


def read_units(path: str | Path) -> dict[str, str]:
    """Column name -> unit of the Parquet table at ``path``, for the columns that carry one."""
    import pyarrow.parquet as pq

    return {field.name: field.metadata[UNIT_KEY].decode() for field in pq.read_schema(path)
            if field.metadata and UNIT_KEY in field.metadata}


def parameter_units() -> dict[str, str]:
    """The unit of every simulation parameter, by name (:class:`lmpgran.model.params.SimulationParams`)."""
    from lmpgran.model.params import field_docs

    return {name: unit for name, unit, _, _ in field_docs()}


def read_table(path: str | Path, columns: Mapping[str, str], fix: str,
               error: type[Exception] = InputFileError) -> pd.DataFrame:
    """The CSV or Parquet table at ``path`` (by its suffix), refused with ``error`` naming the file, what
    is wrong and ``fix`` when it cannot be read or lacks one of ``columns`` (name -> "number", "text" or
    "bool", the kind the values of a table with rows must have; other columns are not checked)."""
    import pandas as pd
    import pyarrow as pa

    path = Path(path)
    if path.is_dir():
        raise error(f"{path}: is a directory, not a table; {fix}")
    try:
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except (OSError, ValueError, pa.ArrowException) as exc:   # parser, empty-data and decoding errors
        raise error(f"{path}: cannot be read as a table ({one_line(exc, 200)}); {fix}") from None
    types = pd.api.types
    tests = {"number": lambda v: types.is_numeric_dtype(v) and not types.is_bool_dtype(v),
             "bool": types.is_bool_dtype,
             "text": lambda v: types.is_object_dtype(v) or types.is_string_dtype(v)}
    for name, kind in columns.items():
        if name not in frame.columns:
            raise error(f"{path}: has no column '{name}'; {fix}")
        values = frame[name]
        if len(values) and not tests[kind](values) or (kind == "text" and not values.map(lambda v: isinstance(v, str)).all()):
            raise error(f"{path}: column '{name}' holds {values.dtype} values, expected {kind}s; {fix}")
    return frame
