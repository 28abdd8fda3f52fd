"""A directory that lmpgran is about to write into, checked before it writes anything."""

from __future__ import annotations

import tempfile
from pathlib import Path


def ensure_writable(directory: Path) -> None:
    """Make ``directory`` (and its parents) if missing, then make and remove a file in it.

    Raises the OSError of the step that fails, its ``filename`` the directory that could not be
    made, or ``directory`` itself when no file could be made in it (a read-only or immutable
    directory, /proc; root is refused by those too, unlike by mode bits alone).
    """
    directory.mkdir(parents=True, exist_ok=True)
    try:
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(directory)) from None
