"""Exceptions raised by lmpgran.

Each message says what was wrong, the offending value, and what would be
accepted.  All subclass built-in exceptions so callers may catch either.
"""

import os
from pathlib import Path


class LmpgranError(Exception):
    """Base class of every lmpgran error."""


#: longest value text quoted in a message; longer ones (400-digit numbers, binary junk) are cut.
#: Strings, such as file paths, may be four times as long.
MAX_VALUE_TEXT = 80


def _quoted(value) -> str:
    """repr(value), cut to MAX_VALUE_TEXT characters (strings: 4 x) with its full length said."""
    try:
        text = repr(value)
    except ValueError:                   # an int beyond Python's digit limit for str()
        return f"<an integer of about {value.bit_length() * 0.30103:.0f} digits>"
    limit = MAX_VALUE_TEXT * (4 if isinstance(value, str) else 1)
    if len(text) <= limit:
        return text
    return f"{text[:limit - 20]}...<{len(text)} characters>"


def one_line(name: str, limit: int = MAX_VALUE_TEXT) -> str:
    """A name fit for a one-line message: escaped if it holds line breaks or other unprintable
    characters, cut to ``limit`` characters."""
    text = str(name)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= limit else text[:limit - 3] + "..."


class ParameterError(LmpgranError, ValueError):
    """A parameter or setting (of a simulation, an analysis, a command) is of the wrong type or out of range."""

    def __init__(self, field: str, value, accepted: str):
        self.field = field
        self.value = value
        self.accepted = accepted
        super().__init__(f"parameter '{one_line(field)}' = {_quoted(value)} is refused: expected {accepted}")

    def __reduce__(self):
        # rebuilt from its three fields, so that one raised in a worker process reaches the caller
        # (the default rebuilds from the message alone and breaks the process pool)
        return type(self), (self.field, self.value, self.accepted)


class LimitError(ParameterError):
    """A value beyond a resource limit that an environment variable sets (e.g. LMPGRAN_MAX_DISKS); the
    message names the variable."""


def path_argument(name: str, value, what: str = "a path") -> Path:
    """``value`` as a Path; a ParameterError naming the argument ``name`` and ``what`` it is the path of
    when it is not a path (a non-empty str or an os.PathLike), e.g. a number or None."""
    if isinstance(value, (str, os.PathLike)) and str(value) and "\0" not in str(value):
        return Path(value)
    raise ParameterError(name, value, f"{what}: a str or a pathlib.Path")


class LammpsError(LmpgranError, RuntimeError):
    """LAMMPS stopped with an error; the message is LAMMPS's own."""


class PluginBuildError(LmpgranError, RuntimeError):
    """The bottom/reset plugin could not be compiled."""


class RunDirectoryError(LmpgranError, RuntimeError):
    """A run directory is in a state that forbids the requested action."""


class InputFileError(LmpgranError, ValueError):
    """A file lmpgran reads back (a study's, a preset's, an analysis's) cannot be read or holds values of
    the wrong kind; the message names the file, what is wrong and what to do."""


class DirectoryBusyError(LmpgranError, RuntimeError):
    """A study or preset directory is in use by another lmpgran process (it holds the directory's lock)."""


class RunOutputError(LmpgranError, RuntimeError):
    """A run's output stops short of its end step or is missing: a write failed (disk full, the file
    size limit) or the engine ended without writing it.  The run is marked failed."""


class SweepError(LmpgranError, ValueError):
    """A sweep file is malformed or one of its points is refused; the message names the point and field."""


class SlurmError(LmpgranError, RuntimeError):
    """sbatch, squeue or scontrol failed, or a job did not finish in time."""


class DumpFormatError(LmpgranError, ValueError):
    """A file is not a LAMMPS text dump the readers accept; the message names the file and line."""


class CalibrationError(LmpgranError, RuntimeError):
    """A calibration cannot be made or found: a pipe that is not narrow, a missing table or entry."""


class MissingDependencyError(LmpgranError, ImportError):
    """An optional dependency is not installed; the message names the pip extra that installs it."""


class RunInterrupted(KeyboardInterrupt):
    """A run was stopped by a signal (SIGTERM, SIGHUP); handled like Ctrl-C: the run is marked interrupted."""
