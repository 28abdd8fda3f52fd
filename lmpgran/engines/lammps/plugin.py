"""Build and locate lmpgran's LAMMPS plugin: ``fix bottom/reset`` and ``compute solid/atom``.

The C++ source ships inside the package (``lmpgran/engines/lammps/plugin_src``, GPL-2.0-or-later
like LAMMPS).  Against the PyPI wheel it is compiled on first use and cached
under ``$LMPGRAN_CACHE`` (default ``~/.cache/lmpgran``) by a hash of the
sources, the LAMMPS version and the compiler.  For a site LAMMPS on a cluster
:func:`build_plugin` (CLI: ``lmpgran plugin build``) takes its include
directory and compiler instead; ``lmpgran/engines/lammps/plugin_src/CMakeLists.txt`` does the same.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

from lmpgran.engines.lammps import lammps_env
from lmpgran.errors import ParameterError, PluginBuildError
from lmpgran.io.directories import ensure_writable

#: environment variable naming lmpgran's cache directory (the built plugin, the measured e')
CACHE_VARIABLE = "LMPGRAN_CACHE"
#: file name ending in 'plugin.so' so that LAMMPS_PLUGIN_PATH auto-loads it
PLUGIN_FILE = "bottomresetplugin.so"
SOURCES = ("fix_bottom_reset.cpp", "compute_solid_atom.cpp", "bottom_reset_plugin.cpp")
HEADERS = ("fix_bottom_reset.h", "compute_solid_atom.h")


def source_dir() -> Path:
    """Directory of the plugin's C++ sources inside the installed package."""
    return Path(str(resources.files("lmpgran.engines.lammps.plugin_src")))


def source_hash() -> str:
    """SHA-256 (16 hex digits) of the plugin's sources and headers."""
    digest = hashlib.sha256()
    for name in HEADERS + SOURCES:
        digest.update(name.encode())
        digest.update((source_dir() / name).read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """``$LMPGRAN_CACHE`` or ``~/.cache/lmpgran``, absolute (decks run inside their run directory)."""
    return Path(os.environ.get(CACHE_VARIABLE, Path.home() / ".cache" / "lmpgran")).expanduser().absolute()


def writable_cache_dir(*parts: str) -> Path:
    """The directory ``parts`` under :func:`cache_dir`, made if missing; a ParameterError naming
    ``$LMPGRAN_CACHE`` when it cannot be made or a file cannot be written in it."""
    directory = cache_dir().joinpath(*parts)
    try:
        ensure_writable(directory)
    except OSError as exc:
        raise ParameterError(CACHE_VARIABLE, str(cache_dir()),
                             f"a directory lmpgran can make and write files in ({exc.filename}: {exc.strerror}); "
                             f"set {CACHE_VARIABLE} to one, or unset it for ~/.cache/lmpgran") from None
    return directory


def _compiler(requested: str | None) -> str:
    name = requested or os.environ.get("CXX") or "g++"
    path = shutil.which(name)
    if path is None:
        raise PluginBuildError(
            f"C++ compiler '{name}' not found: install g++ (Debian: apt-get install g++) "
            "or name one with --compiler / the CXX environment variable")
    return path


def build_plugin(output: str | Path, include_dirs: list[str | Path], lammps_version: str,
                 compiler: str | None = None) -> Path:
    """Compile the plugin to ``output`` (written atomically) and return its path.

    ``lammps_version`` is the text LAMMPS reports, e.g. '22 Jul 2025'.
    """
    cxx = _compiler(compiler)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=output.parent) as tmp:
        target = Path(tmp) / PLUGIN_FILE
        cmd = [cxx, "-O2", "-std=c++17", "-fPIC", "-shared", "-DLAMMPS_SMALLBIG",
               f'-DLMPGRAN_LAMMPS_VERSION="{lammps_version}"',
               *[f"-I{d}" for d in include_dirs],
               *[str(source_dir() / s) for s in SOURCES], "-o", str(target)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise PluginBuildError(f"compiling the bottom/reset plugin failed:\n{' '.join(cmd)}\n{proc.stderr}")
        os.replace(target, output)
    return output


def wheel_plugin_hash(compiler: str | None = None) -> str:
    """Cache key: plugin sources, LAMMPS version and compiler."""
    key = f"{source_hash()}|{lammps_env.lammps_version_date()}|{_compiler(compiler)}"
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def ensure_wheel_plugin(compiler: str | None = None) -> Path:
    """Path of the plugin built for the installed LAMMPS wheel, building it if needed."""
    key = wheel_plugin_hash(compiler)
    target = cache_dir() / "plugins" / key / PLUGIN_FILE
    if target.exists():
        return target
    target = writable_cache_dir("plugins", key) / PLUGIN_FILE
    includes = [lammps_env.lammps_include_dir()]
    mpi = lammps_env.mpi_include_dir()
    if mpi is None:
        raise PluginBuildError("mpi.h not found: install LAMMPS with its MPI extra, pip install 'lammps[mpi]'")
    includes.append(mpi)
    return build_plugin(target, includes, lammps_env.lammps_version_string(), compiler)
