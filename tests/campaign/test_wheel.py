"""The wheel an export ships installs the lmpgran that wrote it, however that one was installed."""

import os
import subprocess
import sys
import zipfile

from test_slurm import _export

from lmpgran import __version__
from lmpgran.campaign import wheel


def _install(wheel_file, target):
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--target", str(target),
                    str(wheel_file)], check=True, capture_output=True)


def _package_files(wheel_file) -> set[str]:
    return {name for name in zipfile.ZipFile(wheel_file).namelist() if name.startswith("lmpgran/")}


def test_the_export_ships_a_wheel_that_installs_and_packs_again_from_its_installation(tmp_path):
    directory = _export(tmp_path / "export", "seed = [1]")
    shipped = directory / wheel.wheel_name()
    readme = (directory / "README.txt").read_text()
    assert f"pip install ./{shipped.name}" in readme and f"lmpgran {__version__}" in readme
    assert "pip install lmpgran;" not in readme                 # lmpgran is not on the package index
    files = _package_files(shipped)
    assert {"lmpgran/cli.py", "lmpgran/templates/in.lammps.j2",
            "lmpgran/engines/lammps/plugin_src/fix_bottom_reset.cpp"} <= files
    # installed from that wheel (outside any checkout), lmpgran packs its installed files again
    _install(shipped, tmp_path / "site")
    code = ("import sys; from lmpgran.campaign import wheel; from lmpgran.lifecycle import manifest;"
            "assert manifest.source_commit() is None, 'ran from the checkout'; print(wheel.ship_wheel(sys.argv[1]))")
    environment = {**os.environ, "PYTHONPATH": str(tmp_path / "site")}
    repacked = subprocess.run([sys.executable, "-c", code, str(tmp_path / "again")], env=environment, cwd=tmp_path,
                              capture_output=True, text=True, check=True).stdout.strip()
    assert _package_files(repacked) == files
    _install(repacked, tmp_path / "site2")                       # pip checks the RECORD's hashes
    assert (tmp_path / "site2" / "lmpgran" / "templates" / "in.lammps.j2").is_file()
