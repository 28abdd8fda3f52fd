"""Shared fixtures: the plugin built once per session, and small LAMMPS set-ups."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from lmpgran.engines.lammps import deck, lammps_env, plugin
from lmpgran.model.bed import Bed
from lmpgran.model.params import SimulationParams

#: CI runs the slow physics validation at this fraction of its full length
SLOW_SCALE = float(os.environ.get("LMPGRAN_SLOW_SCALE", "1.0"))


@pytest.fixture(scope="session")
def plugin_file() -> Path:
    return plugin.ensure_wheel_plugin()


@pytest.fixture(scope="session")
def smoke_preset(tmp_path_factory) -> Path:
    """The smoke preset reproduced once through the command line: its preset directory.  Tests that
    change it work on a copy."""
    from lmpgran import cli

    root = tmp_path_factory.mktemp("reproduce")
    assert cli.main(["reproduce", "--smoke", "--root", str(root), "--no-progress"]) == 0
    return root / "smoke"


def hand_bed(positions, velocities) -> Bed:
    return Bed(positions=np.asarray(positions, float), velocities=np.asarray(velocities, float))


def head_on_pair(dt: float):
    """Two disks at y = 10 closing at relative speed 1 along x; first contact half-way through a step.

    If a step lands on r = d to rounding, the dashpot acts for one extra step at zero overlap and
    e' comes out ~2 eta dt / e' too large (4 % at k = 16000, eta = 1): a real feature of the
    discrete model, but not the closed form's e.
    """
    half_gap = 0.5 + 0.25 * dt          # gap 1 + dt/2 at closing speed 1
    return [[-0.5 - half_gap, 10.0], [0.5 + half_gap, 10.0]], [[0.5, 0.0], [-0.5, 0.0]]


def run_in_process(directory: Path, params: SimulationParams, bed: Bed, plugin_file: Path, steps: str = "${n_steps}"):
    """Run the rendered deck of ``bed`` with the LAMMPS module in ``directory``; return the open instance."""
    deck_file = deck.write_deck_files(directory, params, plugin_file, bed)
    setup = deck.split_run_command(deck_file.read_text())
    with lammps_env.working_directory(directory):
        lmp = lammps_env.open_lammps()
        lammps_env.command(lmp, setup)
        lammps_env.command(lmp, f"run {steps}")
    return lmp


def file_tree(root) -> dict:
    """Every file and directory under ``root``: relative path -> (size, None for a directory; mtime [ns])."""
    found = {}
    for directory, subdirectories, files in os.walk(root):
        for name in subdirectories + files:
            path = os.path.join(directory, name)
            info = os.stat(path)
            found[os.path.relpath(path, root)] = (info.st_size if name in files else None, info.st_mtime_ns)
    return found


def read_text_dump(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Minimal reader for tests: (steps, frames) with frames[f, atom, (id x y z vx vy vz)], ids sorted.

    The deck writes ``id type mass x y z vx vy vz`` (older dumps: ``id x y z vx vy vz``); type and
    mass are left out.
    """
    wanted = ["id", "x", "y", "z", "vx", "vy", "vz"]
    steps, frames = [], []
    lines = Path(path).read_text().splitlines()
    i = 0
    while i < len(lines):
        assert lines[i].startswith("ITEM: TIMESTEP")
        steps.append(int(lines[i + 1]))
        n = int(lines[i + 3])
        columns = lines[i + 8].split()[2:]
        assert lines[i + 8].startswith("ITEM: ATOMS ") and set(wanted) <= set(columns), lines[i + 8]
        table = np.loadtxt(lines[i + 9:i + 9 + n], ndmin=2)
        frames.append(table[:, [columns.index(name) for name in wanted]])
        i += 9 + n
    return np.array(steps), np.array(frames)


def pytest_collection_modifyitems(config, items):
    """The tier that needs no LAMMPS runs first (pytest -m "not lammps" runs it alone), then the rest."""
    items.sort(key=lambda item: item.get_closest_marker("lammps") is not None)       # a stable sort
