"""Resource bounds of SimulationParams: disk count, finite contact values, 32-bit step counts."""

import time

import pytest

from lmpgran.errors import ParameterError
from lmpgran.model.bed import build_bed
from lmpgran.model.params import (
    DEFAULT_MAX_DISKS,
    MAX_DISKS_VARIABLE,
    MAX_INPUT_BYTES,
    MAX_STEPS,
    SimulationParams,
    read_input_text,
)


@pytest.mark.parametrize("values,field,accepted", [
    ({"bed_height": 1e9}, "bed_height", "<= 1000000 diameters"),
    ({"width": 1e5, "bed_height": 1e4}, "bed_height", "make 1000000000 disks"),
    ({"width": 1e300}, "width", "<= 1000000 diameters"),
    ({"diameter": 1e-300}, "width", "diameter = 1e-300 d"),
    ({"width": 1e300, "diameter": 1e-300}, "width", "<= 1000000 diameters"),
    ({"k": 1e308}, "k", "2k must be a finite number"),
    ({"run_time": 1e300}, "run_time", f"<= {MAX_STEPS} time steps"),
    ({"dt": 1e-300}, "run_time", f"<= {MAX_STEPS} time steps"),
    ({"restart_interval": 1e300}, "restart_interval", f"<= {MAX_STEPS} time steps"),
    ({"dump_interval": 1e300}, "dump_interval", f"<= {MAX_STEPS} time steps"),
    ({"profile_interval": 1e300}, "profile_interval", f"<= {MAX_STEPS} time steps"),
    ({"width": 10**400}, "width", "a finite number"),
    ({"seed": 10**400}, "seed", "<= 2147483647"),
])
def test_unrunnable_parameters_are_refused_at_once(values, field, accepted):
    started = time.perf_counter()
    with pytest.raises(ParameterError) as refused:
        SimulationParams(**values)
    assert time.perf_counter() - started < 0.1
    assert refused.value.field == field and accepted in refused.value.accepted


def test_step_counts_up_to_the_32_bit_limit_are_accepted():
    """run_time = MAX_STEPS dt runs in one 'run N upto'; one step more is refused."""
    dt = 1e-3
    assert SimulationParams(dt=dt, run_time=MAX_STEPS * dt).n_steps == MAX_STEPS
    with pytest.raises(ParameterError, match="run_time"):
        SimulationParams(dt=dt, run_time=(MAX_STEPS + 1) * dt)


def test_the_largest_finite_k_passes_on_to_the_step_bound():
    """k = 8.98e307 (2k finite) is accepted; its dt ~ 5e-156 tau then makes 100 tau too many steps."""
    with pytest.raises(ParameterError) as refused:
        SimulationParams(k=8.98e307, eta=0.0)
    assert refused.value.field == "run_time"


@pytest.mark.parametrize("layout", ["square", "triangular"])
@pytest.mark.parametrize("width,bed_height", [(1.0, 1.0), (1.0, 7.0), (2.5, 3.0), (9.0, 30.0), (12.3, 5.4)])
def test_disk_count_is_that_of_the_bed(layout, width, bed_height):
    params = SimulationParams(width=width, bed_height=bed_height, bed_layout=layout)
    assert params.n_disks == build_bed(params).n_atoms


def test_the_disk_limit_is_the_environment_variable(monkeypatch):
    assert SimulationParams(width=1000.0, bed_height=DEFAULT_MAX_DISKS / 1000).n_disks == DEFAULT_MAX_DISKS
    monkeypatch.setenv(MAX_DISKS_VARIABLE, "269")
    with pytest.raises(ParameterError, match="at most 269 disks .*make 270 disks"):
        SimulationParams()
    monkeypatch.setenv(MAX_DISKS_VARIABLE, "270")
    assert SimulationParams().n_disks == 270
    monkeypatch.setenv(MAX_DISKS_VARIABLE, "2e6")
    with pytest.raises(ParameterError, match=MAX_DISKS_VARIABLE):
        SimulationParams()


def test_input_files_are_read_bounded(tmp_path):
    """/dev/zero and a file one byte too long are refused without reading on; UTF-8 with a BOM is read."""
    started = time.perf_counter()
    with pytest.raises(ParameterError, match="at most 1048576 bytes"):
        read_input_text("/dev/zero")
    assert time.perf_counter() - started < 1.0
    long = tmp_path / "long.toml"
    long.write_text("#" * MAX_INPUT_BYTES + "\n")
    with pytest.raises(ParameterError, match="at most"):
        read_input_text(long)
    bom = tmp_path / "bom.toml"
    bom.write_bytes("\ufeffwidth = 12.0\n".encode())
    assert SimulationParams.from_toml(bom).width == 12.0


@pytest.mark.parametrize("data,accepted", [
    ("width = 12.0\n".encode("utf-16"), "UTF-8 text (byte 0xff at offset 0"),
    (b"width = \x80\x81\n", "UTF-8 text (byte 0x80 at offset 8"),
    (b"width = 9\x00\n", "valid TOML"),
    (b"x = " + b"[" * 100_000, "valid TOML"),
    (b"width = " + b"1" * 5000, "valid TOML (Exceeds the limit"),
])
def test_undecodable_files_are_refused_by_name(tmp_path, data, accepted):
    path = tmp_path / "p.toml"
    path.write_bytes(data)
    with pytest.raises(ParameterError) as refused:
        SimulationParams.from_toml(path)
    assert refused.value.field == "<file>" and refused.value.value == str(path)
    assert refused.value.accepted.startswith(accepted)


def test_long_values_are_cut_in_messages():
    with pytest.raises(ParameterError) as refused:
        SimulationParams(width=10**400)
    message = str(refused.value)
    assert "...<401 characters>" in message and len(message) < 200


def test_run_ids_of_earlier_parameter_sets_are_kept():
    """Ids taken from the code before structure_interval existed (commit fb5faa2): a field added later
    is left out of the canonical JSON at its default."""
    assert SimulationParams().run_id == "9cfea0b24c3fed00"
    assert SimulationParams(width=12.0, eta=0.38, gravity=0.003, run_time=2000.0).run_id == "fa0a33ac95f02545"
    assert "structure_interval" not in SimulationParams().canonical_json()
    assert "start_from" not in SimulationParams().canonical_json()
    assert SimulationParams(structure_interval=1.0).run_id != SimulationParams().run_id
    assert SimulationParams(start_from="9cfea0b24c3fed00").run_id != SimulationParams().run_id


@pytest.mark.parametrize("bad", ["9cfea0b24c3fed0", "9CFEA0B24C3FED00", "runs/9cfea0b24c3fed00", 12, None])
def test_start_from_is_a_run_id_or_empty(bad):
    assert SimulationParams(start_from="").start_from == ""
    with pytest.raises(ParameterError, match="start_from.*16 hex digits"):
        SimulationParams(start_from=bad)


def test_structure_interval_is_a_whole_number_of_samples():
    params = SimulationParams(sample_interval=0.5, structure_interval=1.2)
    assert params.structure_every == 2 * params.sample_every
    assert SimulationParams().structure_every == 0
    with pytest.raises(ParameterError, match="structure_interval"):
        SimulationParams(structure_interval=-1.0)
    with pytest.raises(ParameterError, match="structure_interval"):
        SimulationParams(structure_interval=1e-9)
