"""A directory that lmpgran is about to write into: checked before it writes anything, and locked
while one process writes it."""

from __future__ import annotations

import fcntl
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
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


@contextmanager
def locked(lock_file: Path, busy: Exception) -> Iterator[int]:
    """Hold an exclusive lock of ``lock_file`` (made if missing, never written) while the block runs;
    yields its file descriptor (a child process given it keeps the lock).  Raises ``busy`` at once
    when another process holds it.  The lock ends with the process that holds it, however it ends."""
    with open(lock_file, "a") as fh:            # "a": taking the lock writes nothing
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise busy from None
        yield fh.fileno()
