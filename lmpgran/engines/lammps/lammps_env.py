"""Where the PyPI LAMMPS wheel keeps its pieces, and how to open it in-process.

The wheel's ``liblammps.so`` needs ``libmpi.so.12`` from the ``mpich`` wheel,
which is not on the loader's path; it is preloaded here (RTLD_GLOBAL) so that
nobody has to set LD_LIBRARY_PATH before starting Python.
"""

from __future__ import annotations

import ctypes
import datetime
import functools
import importlib.util
import os
import shutil
import sys
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path

from lmpgran.errors import LammpsError


def _mpich_file(name: str) -> Path | None:
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return None
    for entry in files:
        if entry.name == name:
            return Path(entry.locate()).resolve()
    return None


@functools.cache
def preload_mpi() -> None:
    """Load the mpich wheel's libmpi.so.12 globally, once (a no-op without that wheel)."""
    lib = _mpich_file("libmpi.so.12")
    if lib is not None:
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)


def lammps_package_dir() -> Path:
    """Directory of the installed ``lammps`` Python package."""
    import lammps
    return Path(lammps.__file__).parent


def lammps_include_dir() -> Path:
    """C++ headers shipped inside the wheel."""
    return lammps_package_dir() / "include" / "lammps"


def mpi_include_dir() -> Path | None:
    """Directory of the mpich wheel's ``mpi.h``, if that wheel is installed."""
    header = _mpich_file("mpi.h")
    return header.parent if header else None


def lammps_version_date() -> int:
    """LAMMPS version as YYYYMMDD, read without starting LAMMPS."""
    import lammps
    return int(lammps.__version__)


def lammps_version_string(date: int | None = None) -> str:
    """LAMMPS's own version text, e.g. '22 Jul 2025' (what plugins must declare)."""
    day = datetime.datetime.strptime(str(date or lammps_version_date()), "%Y%m%d")
    return f"{day.day} {day.strftime('%b %Y')}"


def lmp_binary() -> tuple[list[str], dict | None]:
    """The wheel's LAMMPS binary itself (not its Python wrapper ``lmp``) and the environment it needs.

    Started directly, the binary is the child that signals reach.  Falls back to ``lmp`` from
    this environment or PATH (with the inherited environment) when there is no wheel.
    """
    spec = importlib.util.find_spec("lammps")
    binary = Path(spec.submodule_search_locations[0]) / "lmp" if spec and spec.submodule_search_locations else None
    if binary is None or not binary.exists():
        return [executable("lmp")], None
    env = dict(os.environ)
    mpi = _mpich_file("libmpi.so.12")
    if mpi is not None:
        env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (env.get("LD_LIBRARY_PATH"), str(mpi.parent)) if p)
    return [str(binary)], env


def executable(name: str) -> str:
    """Full path of a command of this environment (``lmp``, ``mpirun``), else from PATH."""
    local = Path(sys.executable).parent / name
    if local.exists():
        return str(local)
    found = shutil.which(name)
    if not found:
        raise LammpsError(f"command '{name}' not found beside {sys.executable} nor on PATH")
    return found


@contextmanager
def working_directory(path: str | Path):
    """Run LAMMPS inside ``path``: it resolves a deck's relative file names against the process's directory."""
    previous = Path.cwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(previous)


#: None until this process first starts LAMMPS, then whether freud's locality module was loaded
#: before it: the LAMMPS library (loaded RTLD_GLOBAL) exports a voro++ of its own, and a freud
#: loaded after it calls that one from its Voronoi and crashes (lmpgran.analysis.structure)
freud_loaded_first: bool | None = None


def open_lammps(log_file: str | Path | None = None):
    """A ``lammps.lammps`` instance with screen output off and LAMMPS errors as exceptions."""
    global freud_loaded_first
    preload_mpi()
    if freud_loaded_first is None:
        freud_loaded_first = "freud.locality" in sys.modules
    import lammps
    args = ["-screen", "none", "-nocite", "-log", "none"]
    try:
        lmp = lammps.lammps(cmdargs=args)
    except Exception as exc:  # the wheel raises bare Exception/OSError
        raise LammpsError(f"could not start LAMMPS: {exc}") from exc
    if log_file is not None:
        command(lmp, f"log {log_file} append")
    return lmp


def command(lmp, text: str) -> None:
    """Run LAMMPS commands, turning its errors into :class:`LammpsError` with LAMMPS's message."""
    try:
        lmp.commands_string(text)
    except Exception as exc:
        raise LammpsError(str(exc).strip()) from exc
