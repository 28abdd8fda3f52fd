"""One-line notes on stderr for what a command wants a user to know but is no error.

The analyses say what they could not do with Python warnings (a script may filter or raise
them); the ``lmpgran`` command shows each as one line ``lmpgran: note: <text>`` through the
``lmpgran`` logger, with no file name, line or source, and shows a note of one kind (the same
text up to its numbers) once, with the count of repeats at the end. Warnings of other
libraries get the same one line, naming the library. Spawned worker processes inherit the
setting through :data:`ENVIRONMENT_VARIABLE`.
"""

from __future__ import annotations

import atexit
import logging
import os
import re
import sys
import warnings
from pathlib import Path

#: set (to 1) for worker processes of a command that shows notes
ENVIRONMENT_VARIABLE = "LMPGRAN_NOTES"
#: the directory of the lmpgran package: a warning raised from a file under it is lmpgran's own
PACKAGE_DIR = Path(__file__).resolve().parent
#: numbers in a note's text; a note's kind is its text with them replaced
NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")

logger = logging.getLogger("lmpgran")


class _OncePerKind(logging.Filter):
    """Pass the first note of each kind; count the rest."""

    def __init__(self):
        super().__init__()
        self.repeats: dict[str, tuple[str, int]] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        kind = NUMBER.sub("#", text)
        first, count = self.repeats.get(kind, (text, 0))
        self.repeats[kind] = (first, count + 1)
        return count == 0

    def summary(self) -> list[str]:
        """One line per kind that came more than once."""
        return [f"{count - 1} more like: {first}" for first, count in self.repeats.values() if count > 1]


def _source(filename: str) -> str | None:
    """The library a warning came from, None for lmpgran itself."""
    path = Path(filename).resolve()
    if path.is_relative_to(PACKAGE_DIR):
        return None
    parts = path.parts
    for marker in ("site-packages", "dist-packages"):
        if marker in parts and parts.index(marker) + 1 < len(parts):
            return parts[parts.index(marker) + 1].removesuffix(".py")
    return path.stem


def _show(message, category, filename, lineno, file=None, line=None) -> None:
    text = " ".join(str(message).split())
    source = _source(filename)
    logger.warning(text if source is None else f"{source} says: {text}")


class _Stderr(logging.Handler):
    """Write to whatever ``sys.stderr`` is when a note comes (a test harness may swap it)."""

    def emit(self, record: logging.LogRecord) -> None:
        self.write(self.format(record))

    @staticmethod
    def write(line: str) -> None:
        try:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()
        except (ValueError, OSError):             # stderr closed: the note is lost, the command goes on
            pass


def install() -> None:
    """Show warnings and the ``lmpgran`` logger's records as one-line notes on stderr."""
    warnings.showwarning = _show
    os.environ[ENVIRONMENT_VARIABLE] = "1"
    if getattr(logger, "_lmpgran_notes", False):
        return
    handler = _Stderr()
    handler.setFormatter(logging.Formatter("lmpgran: note: %(message)s"))
    once = _OncePerKind()
    handler.addFilter(once)
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    logger._lmpgran_notes = True

    def summarise() -> None:
        for line in once.summary():
            handler.write(f"lmpgran: note: {line}")

    atexit.register(summarise)


def install_if_asked() -> None:
    """:func:`install` in a worker process whose parent shows notes."""
    if os.environ.get(ENVIRONMENT_VARIABLE) == "1":
        install()
