"""A wheel of the running lmpgran, shipped with an exported directory to install it on a cluster.

Run from a git checkout, the checkout is built (``pip wheel``, which fetches its build backend
from the package index as an install does); installed from a wheel, the installed files are packed again with their
own METADATA, WHEEL and entry points and a RECORD of their hashes. Either way the cluster
installs exactly the code that wrote the export.
"""

from __future__ import annotations

import atexit
import base64
import functools
import hashlib
import shutil
import subprocess
import sys
import tempfile
import zipfile
from importlib import metadata
from pathlib import Path

from lmpgran import __version__
from lmpgran.errors import SlurmError
from lmpgran.lifecycle.manifest import source_commit

#: the checkout this module lives in, when it runs from one
CHECKOUT = Path(__file__).resolve().parents[2]
#: files of an installed distribution that belong to the installation, not to the wheel
INSTALLER_FILES = ("INSTALLER", "REQUESTED", "direct_url.json", "RECORD")


def wheel_name() -> str:
    return f"lmpgran-{__version__}-py3-none-any.whl"


def ship_wheel(directory: str | Path) -> Path:
    """Copy the wheel of the running lmpgran (made once per process) into ``directory``; return its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return Path(shutil.copy2(_built_wheel(), directory / wheel_name()))


@functools.cache
def _built_wheel() -> Path:
    scratch = Path(tempfile.mkdtemp(prefix="lmpgran-wheel-"))
    atexit.register(shutil.rmtree, scratch, ignore_errors=True)
    target = scratch / wheel_name()
    if source_commit() is not None:
        _build_checkout(scratch)
    else:
        _repack_installed(target)
    if not target.is_file():
        raise SlurmError(f"no {target.name} was made of lmpgran")
    return target


def _build_checkout(directory: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                           "-w", str(directory), str(CHECKOUT)], capture_output=True, text=True, cwd=directory)
    if proc.returncode != 0:
        lines = [line.strip() for line in proc.stderr.splitlines() if "error" in line.lower()] or ["no message"]
        raise SlurmError(f"building a wheel of {CHECKOUT} failed: {lines[0]}")


def _repack_installed(target: Path) -> None:
    distribution = metadata.distribution("lmpgran")
    files = [f for f in distribution.files or ()       # scripts (../bin/) are made anew from entry_points.txt
             if "__pycache__" not in f.parts and ".." not in f.parts
             and not (f.parts[0].endswith(".dist-info") and f.name in INSTALLER_FILES)]
    if not any(str(f) == "lmpgran/__init__.py" for f in files):
        raise SlurmError("the installed lmpgran lists no package files to pack (an editable install outside a "
                         "git checkout?); install it from a wheel or run it from its checkout")
    info = next(f.parts[0] for f in files if f.parts[0].endswith(".dist-info"))
    record = []
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as wheel:
        for f in files:
            data = Path(distribution.locate_file(f)).read_bytes()
            wheel.writestr(str(f), data)
            digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
            record.append(f"{f},sha256={digest},{len(data)}")
        record.append(f"{info}/RECORD,,")
        wheel.writestr(f"{info}/RECORD", "\n".join(record) + "\n")
