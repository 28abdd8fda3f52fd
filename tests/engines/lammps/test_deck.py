"""Rendered decks, and parameters that must never reach a deck."""

import os
from pathlib import Path

import pytest

from lmpgran import cli
from lmpgran.engines.lammps import deck
from lmpgran.errors import ParameterError
from lmpgran.model.params import SimulationParams

GOLDEN = Path(__file__).parent / "golden"
#: a plugin path that does not depend on the machine
PLUGIN = "/opt/lmpgran/bottomresetplugin.so"
GOLDEN_PARAMS = SimulationParams(width=9.0, bed_height=30.0, eta=0.38, gravity=0.003, run_time=200.0,
                                 dump_interval=1.0)


def _check_golden(name: str, text: str) -> None:
    """Compare with tests/golden/<name>; LMPGRAN_UPDATE_GOLDEN=1 rewrites it (review the diff!)."""
    path = GOLDEN / name
    if os.environ.get("LMPGRAN_UPDATE_GOLDEN"):
        path.write_text(text)
    assert text == path.read_text()


def test_deck_matches_golden(monkeypatch):
    monkeypatch.setattr(deck, "__version__", "GOLDEN")
    _check_golden("in.lammps", deck.render_deck(GOLDEN_PARAMS, PLUGIN))


def test_resume_deck_matches_golden(monkeypatch):
    monkeypatch.setattr(deck, "__version__", "GOLDEN")
    _check_golden("in.resume.lammps", deck.render_resume_deck(GOLDEN_PARAMS, PLUGIN, "restart.100000.bin"))


def test_deck_prints_the_derived_values():
    """gamma = 2 eta (gran/hooke multiplies by m_eff = 1/2), walls at a/2 - d/2, dt = t_c/50."""
    text = deck.render_deck(GOLDEN_PARAMS, PLUGIN)
    assert "variable gamma         index 0.76 " in text
    assert "variable x_wall        index 4.0 " in text
    t_c = 3.141592653589793 / (2 * 8000.0 - 0.38 ** 2) ** 0.5
    assert f"variable dt            index {t_c / 50!r} " in text
    assert "fix bottom      all bottom/reset ylo 0.0 vy ${V}" in text
    assert "fix integrate   all nve " in text and "nve/sphere" not in text.replace("no nve/sphere", "")


@pytest.mark.parametrize("overrides, every", [({}, 5), ({"k": 16000.0}, 5), ({"bottom_velocity": 4.0}, 2),
                                              ({"k": 62.0}, 1), ({"dt": 1e-5}, 5)])
def test_neighbour_list_is_checked_while_disks_move_little(overrides, every):
    """neigh_every: the most steps (<= 5) in which a disk at 2 V moves <= 0.01 d; 1 at k = 62 (dt ~ 5.7e-3)."""
    params = SimulationParams(**overrides)
    assert deck.neighbor_check_every(params) == every
    assert every == 1 or every * 2.0 * params.bottom_velocity * params.time_step <= deck.NEIGHBOR_CHECK_DRIFT
    text = deck.render_deck(params, PLUGIN)
    assert f"variable neigh_every   index {every} " in text
    assert "neigh_modify    delay 0 every ${neigh_every} check yes" in text


@pytest.mark.parametrize("path", ["/tmp/a b.so", "/tmp/x.so\nshell rm -rf /", "$(evil).so", "a;b"])
def test_unsafe_paths_never_reach_a_deck(path):
    with pytest.raises(ParameterError, match="plugin_file"):
        deck.render_deck(GOLDEN_PARAMS, path)


@pytest.mark.parametrize("flags,field", [
    (["--width", "0"], "width"), (["--width", "0.5"], "width"), (["--bed-height", "-3"], "bed_height"),
    (["--eta", "nan"], "eta"), (["--dt", "0.01"], "dt"), (["--k", "inf"], "k"),
    (["--bed-layout", "hex"], "bed_layout"), (["--sample-interval", "1e-9"], "sample_interval"),
])
def test_refused_parameter_writes_nothing(tmp_path, capsys, flags, field):
    out = tmp_path / "deck"
    code = cli.main(["render", "-o", str(out), "--plugin-file", PLUGIN, *flags])
    assert code == 2
    assert f"parameter '{field}'" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("toml,field", [
    ('width = "9"\n', "width"), ('colour = 3\n', "colour"), ('bed_layout = "square\\nshell ls"\n', "bed_layout"),
    ('seed = 1.5\n', "seed"), ('eta = true\n', "eta"),
])
def test_refused_toml_writes_nothing(tmp_path, capsys, toml, field):
    params_file = tmp_path / "p.toml"
    params_file.write_text(toml)
    out = tmp_path / "deck"
    assert cli.main(["render", str(params_file), "-o", str(out), "--plugin-file", PLUGIN]) == 2
    assert f"parameter '{field}'" in capsys.readouterr().err
    assert not out.exists()


def test_cli_flags_override_toml(tmp_path):
    params_file = tmp_path / "p.toml"
    params_file.write_text("width = 12.0\neta = 0.5\n")
    out = tmp_path / "deck"
    assert cli.main(["render", str(params_file), "-o", str(out), "--plugin-file", PLUGIN, "--eta", "0.25"]) == 0
    params = SimulationParams.from_json(out / "params.json")
    assert (params.width, params.eta) == (12.0, 0.25)
    assert (out / "in.lammps").exists() and (out / "bed.data").exists()
