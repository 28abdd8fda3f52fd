"""A table of the runs under a directory, found by their parameters (``lmpgran runs``).

Every directory holding a ``params.json`` is a run, read through :class:`RunDirectory`; other
directories are searched below (a study's ``runs/`` may sit a few levels down), run directories
are not.  A run whose params.json or status.json cannot be read is listed with status
``unreadable`` and the reason in ``note``, never dropped; so is a directory named like a run id
that has no params.json.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

from lmpgran.errors import ParameterError, RunDirectoryError
from lmpgran.lifecycle.rundir import RUN_NAME, RunDirectory
from lmpgran.model.params import SimulationParams

if TYPE_CHECKING:
    import pandas as pd

#: the parameters the table shows, in its column order
KEY_PARAMETERS = ("width", "bed_height", "eta", "k", "gravity", "seed", "run_time")
#: the table's columns: id (the directory relative to the root), status (status.json's state, or
#: 'new', or 'unreadable'), the key parameters, time_done [tau], state of the latest analysis
#: ('1D', '2D', 'bistable'; None if not analysed), note (why a directory is unreadable), path
COLUMNS = ("id", "status", *KEY_PARAMETERS, "time_done", "state", "note", "path")
#: names --where takes besides the parameters
STATUS_NAMES = ("status", "state")
#: a run's analyses: analysis/index.json names the latest key, analysis/<key>/summary.json holds its
#: state (lmpgran.analysis.run_analysis's ANALYSIS_DIR, INDEX_FILE, SUMMARY_FILE; not imported: it
#: loads the analyses)
ANALYSIS_DIR, INDEX_FILE, SUMMARY_FILE = "analysis", "index.json", "summary.json"
#: relative tolerance of a numeric --where match
MATCH_RTOL = 1e-9

_PARAMETER_FIELDS = {f.name: f for f in fields(SimulationParams)}


@dataclass(frozen=True)
class RunEntry:
    """One directory of the table: its run's parameters and status, or why they cannot be read."""

    path: Path
    params: SimulationParams | None
    status: str
    time_done: float
    state: str | None
    note: str | None


def _where_value(name: str, value):
    """``value`` of a --where ``name`` as the table holds it (a number or a text), or ParameterError."""
    if name in STATUS_NAMES:
        return str(value)
    meta = _PARAMETER_FIELDS[name].metadata
    if meta["kind"] == "choice":
        if str(value) not in meta["choices"]:
            raise ParameterError(f"--where {name}", value, "one of " + ", ".join(meta["choices"]))
        return str(value)
    if meta["kind"] == "run_id":
        return str(value)
    if meta["kind"] == "float_or_none" and str(value) == "None":
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number) or (meta["kind"] == "int" and not number.is_integer()):
        unit = meta["unit"]
        raise ParameterError(f"--where {name}", value,
                             "a whole number" if meta["kind"] == "int" else f"a finite number [{unit}]")
    return number


def parse_where(conditions: Mapping[str, object] | Iterable[str] | None) -> dict[str, object]:
    """The conditions of a table, checked: ``name=value`` texts (the command line) or a mapping.

    Names are those of :class:`SimulationParams` and ``status`` / ``state``; values are parsed as
    the parameter's kind (numbers for numbers, so 1 and 1.0 are the same).  Raises ParameterError
    for an unknown name, a text without '=' or a value that is not of the parameter's kind.
    """
    if conditions is None:
        return {}
    names = ", ".join((*STATUS_NAMES, *_PARAMETER_FIELDS))
    if isinstance(conditions, Mapping):
        pairs = list(conditions.items())
    else:
        pairs = []
        for text in conditions:
            name, equals, value = str(text).partition("=")
            if not equals:
                raise ParameterError("--where", text, f"NAME=VALUE, NAME one of {names}")
            pairs.append((name.strip(), value.strip()))
    parsed = {}
    for name, value in pairs:
        if name not in _PARAMETER_FIELDS and name not in STATUS_NAMES:
            raise ParameterError("--where", f"{name}={value}", f"NAME=VALUE, NAME one of {names}")
        parsed[name] = _where_value(name, value)
    return parsed


def _matches(entry: RunEntry, where: Mapping[str, object]) -> bool:
    """Whether ``entry`` meets every condition (numbers to MATCH_RTOL); an unreadable one meets
    every condition on a parameter (it cannot be ruled out), not those on status or state."""
    for name, wanted in where.items():
        if name not in STATUS_NAMES and entry.params is None:
            continue
        value = getattr(entry, name) if name in STATUS_NAMES else getattr(entry.params, name)
        if isinstance(wanted, float) and isinstance(value, (int, float)):
            if not math.isclose(value, wanted, rel_tol=MATCH_RTOL):
                return False
        elif value != wanted:
            return False
    return True


def _latest_state(run_dir: RunDirectory) -> str | None:
    """The state of the run's latest analysis (index.json's 'latest'), or None if it has none readable."""
    try:
        index = json.loads((run_dir / ANALYSIS_DIR / INDEX_FILE).read_text())
        summary = json.loads((run_dir / ANALYSIS_DIR / index["latest"] / SUMMARY_FILE).read_text())
        state = summary["state"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return state if isinstance(state, str) else None


def _entry(path: Path) -> RunEntry:
    """The entry of the directory ``path``, unreadable with the reason if its files are."""
    run_dir = RunDirectory(path)
    if not (run_dir / "params.json").exists():
        return RunEntry(run_dir.path, None, "unreadable", math.nan, None,
                        "named like a run but holds no params.json")
    try:
        params = run_dir.params()
        status = run_dir.status()
    except RunDirectoryError as exc:
        return RunEntry(run_dir.path, None, "unreadable", math.nan, None, str(exc))
    step = status.get("step", 0)
    time_done = step * params.time_step if isinstance(step, int) and not isinstance(step, bool) else math.nan
    return RunEntry(run_dir.path, params, status["state"], time_done, _latest_state(run_dir), None)


def find_runs(root: str | Path = "runs") -> list[RunEntry]:
    """Every run directory under ``root`` (or ``root`` itself if it is one), sorted by path.

    Raises ParameterError if ``root`` is not a directory.
    """
    root = Path(root)
    if not root.is_dir():
        raise ParameterError("ROOT", str(root), "a directory holding run directories (default runs)")
    entries = []
    for directory, subdirectories, files in os.walk(root):
        here = Path(directory)
        if "params.json" in files or RUN_NAME.fullmatch(here.name):
            entries.append(_entry(here))
            subdirectories.clear()                  # a run's analysis/ is no run
        else:
            subdirectories.sort()
    return sorted(entries, key=lambda entry: entry.path)


def runs_table(root: str | Path = "runs", where: Mapping[str, object] | Iterable[str] | None = None) -> pd.DataFrame:
    """The runs under ``root`` as a DataFrame of :data:`COLUMNS`, one row per run directory.

    Parameters
    ----------
    root : str or Path
        A directory of run directories, searched below (default ``runs``), or one run directory.
    where : mapping or iterable of str, optional
        Conditions every listed run meets: ``{"eta": 1.0, "status": "complete"}`` or
        ``["eta=1", "status=complete"]``, names of :class:`SimulationParams` and ``status``,
        ``state``; numbers match to a relative 1e-9.  Unreadable directories meet every condition
        on a parameter (they cannot be ruled out); ``status="unreadable"`` lists them alone.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: parameters in their units (width, bed_height [d], eta [1/tau],
        k [m/tau^2], gravity [d/tau^2], run_time [tau]), time_done (the last step recorded in
        status.json times the time step) [tau]; NaN for an unreadable directory.

    Raises
    ------
    lmpgran.errors.ParameterError
        ``root`` is not a directory, or a condition names no column or has a value that is not
        of the parameter's kind.
    """
    import pandas as pd

    where = parse_where(where)
    entries = [entry for entry in find_runs(root) if _matches(entry, where)]
    rows = []
    for entry in entries:
        relative = entry.path.relative_to(Path(root).absolute()).as_posix()
        rows.append({"id": entry.path.name if relative == "." else relative, "status": entry.status,
                     **{name: getattr(entry.params, name) if entry.params else math.nan for name in KEY_PARAMETERS},
                     "time_done": entry.time_done, "state": entry.state, "note": entry.note, "path": str(entry.path)})
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    return table.astype({"seed": "Int64"})              # a whole number, missing where unreadable


def format_table(table: pd.DataFrame) -> str:
    """``table`` (:func:`runs_table`) as text: one line per run without note and path, then a count
    of the runs by status and one line per unreadable directory with its reason."""
    if table.empty:
        return "no runs"
    shown = table.drop(columns=["note", "path"]).astype(object)
    shown = shown.where(shown.notna(), "-")
    formatters, header = {name: _number for name in (*KEY_PARAMETERS, "time_done")}, list(shown.columns)
    for name in ("id", "status", "state"):             # texts to the left, their headings too
        width = max(len(name), *(len(str(value)) for value in shown[name]))
        formatters[name] = lambda value, width=width: str(value).ljust(width)
        header[header.index(name)] = name.ljust(width)
    text = "\n".join(line.rstrip() for line in shown.to_string(index=False, formatters=formatters,
                                                               header=header).splitlines())
    counts = ", ".join(f"{n} {status}" for status, n in table["status"].value_counts(sort=False).items())
    lines = [text, f"{len(table)} run{'s' if len(table) != 1 else ''}: {counts}"]
    lines += [f"note: {row.id}: {row.note}" for row in table.itertuples() if isinstance(row.note, str)]
    return "\n".join(lines)


def _number(value) -> str:
    """A parameter or time as the user typed it: 9 not 9.0, '-' where missing."""
    return value if isinstance(value, str) else f"{value:g}"
