"""JSON records written whole or not at all: a crash or a kill while one is written leaves the
previous file in place, never half of the new one (a resumed study reads them back)."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path


def write_json(path: str | Path, data, *, sort_keys: bool = False, default=None) -> Path:
    """Write ``data`` to ``path`` as indented JSON with a final newline, atomically; returns the path.

    The text goes to a temporary file beside ``path`` (named by process and thread, so concurrent
    writers never share one), which then replaces ``path`` in one rename.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=sort_keys, default=default) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
