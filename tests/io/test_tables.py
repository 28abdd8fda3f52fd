"""Units in the Parquet schemas lmpgran writes (lmpgran.io.tables); no LAMMPS needed.

Expected units are the package's own: insitu.series_columns's docstring (time [tau], L and
L_net [d^2/tau], cm_y [d], ke [m d^2/tau^2]), SimulationParams' field units and the summary's
FIELDS.
"""

import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lmpgran.analysis.summary import FIELD, TABLE_COLUMNS, table_row
from lmpgran.errors import InputFileError
from lmpgran.campaign import sweep
from lmpgran.io import insitu, tables
from lmpgran.lifecycle.rundir import RunDirectory
from lmpgran.model.params import SimulationParams

PARAMS = SimulationParams(width=6.0, bed_height=6.0, gravity=0.05, run_time=1.0, sample_interval=0.25)
SERIES_UNITS = {"step": "-", "time": "tau", "L": "d^2/tau", "L_net": "d^2/tau", "cm_y": "d",
                "ke": "m d^2/tau^2", "resets": "-"}


def test_numpy_columns_and_frames_keep_values_and_carry_units(tmp_path):
    columns = {"step": np.array([0, 10], dtype=np.int64), "L": np.array([0.5, 1.25])}
    tables.write_parquet(columns, tmp_path / "a.parquet", {"step": "-", "L": "d^2/tau", "unused": "d"})
    assert tables.read_units(tmp_path / "a.parquet") == {"step": "-", "L": "d^2/tau"}
    assert pq.read_schema(tmp_path / "a.parquet").field("L").metadata == {b"unit": b"d^2/tau"}
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a.parquet"), pd.DataFrame(columns))
    frame = pd.DataFrame({"run_id": ["x", None], "eta": [1.0, 2.0]})
    tables.write_parquet(frame, tmp_path / "b.parquet", {"eta": "1/tau"})
    assert tables.read_units(tmp_path / "b.parquet") == {"eta": "1/tau"}       # a text column has none
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "b.parquet"), frame)
    with pytest.raises(TypeError, match="'n' is int32"):
        tables.write_parquet({"n": np.zeros(2, dtype=np.int32)}, tmp_path / "c.parquet", {})


def _finished_run(tmp_path) -> RunDirectory:
    """A complete run of four series samples and one profile sample, written as the deck writes them."""
    run_dir = RunDirectory.for_params(PARAMS, tmp_path)
    run_dir.write_params(PARAMS)
    every = PARAMS.sample_every
    (run_dir / "series.dat").write_text(insitu.SERIES_HEADER + "".join(
        insitu.format_series_row(i * every, 0.1 * i, 0.05 * i, 3.0 + i, 2.0, i) for i in range(4)))
    positions, velocities = np.array([[0.0, 0.5], [1.0, 1.5]]), np.array([[0.0, 1.0], [0.0, -1.0]])
    (run_dir / "profile.dat").write_text(insitu.PROFILE_HEADER + insitu.format_profile_sample(
        0, positions, velocities, PARAMS.diameter))
    run_dir.set_status("complete", step=3 * every)
    return run_dir


def test_the_series_and_profile_caches_carry_the_units_of_their_columns(tmp_path):
    run_dir = _finished_run(tmp_path)
    series, profile = run_dir.series(), run_dir.profile()
    assert tables.read_units(run_dir / "series.parquet") == SERIES_UNITS
    assert list(series.columns) == list(SERIES_UNITS)
    assert tables.read_units(run_dir / "profile.parquet") == {"step": "-", "y": "d", "count": "-", "vy": "d/tau"}
    assert len(profile) == 2


def test_a_cache_written_without_units_is_written_again(tmp_path):
    run_dir = _finished_run(tmp_path)
    expected = run_dir.series()
    old = pa.Table.from_pandas(expected, preserve_index=False).replace_schema_metadata(None)
    pq.write_table(old, run_dir / "series.parquet")                  # as lmpgran wrote it before units
    later = (run_dir / "series.dat").stat().st_mtime_ns + 10**9
    os.utime(run_dir / "series.parquet", ns=(later, later))        # newer than series.dat: a fresh cache
    assert tables.read_units(run_dir / "series.parquet") == {}
    pd.testing.assert_frame_equal(run_dir.series(), expected)
    assert tables.read_units(run_dir / "series.parquet") == SERIES_UNITS


def test_the_sweep_summary_has_parameter_and_summary_units(tmp_path):
    row = {"point": 0, "eta": 1.0, "width": 9.0, "run_id": "abc", "status": "complete", "error": None,
           "cm_y_mean": 60.0, "cm_y_std": 1.0, "L_net_mean": 0.5, "L_net_std": 0.1, **table_row(None)}
    sweep.write_summary(pd.DataFrame([row]), tmp_path)
    units = tables.read_units(tmp_path / sweep.SUMMARY_FILE)
    assert units["eta"] == "1/tau" and units["width"] == "d"                 # SimulationParams' units
    assert units["L_net_mean"] == units["mean_L"] == FIELD["mean_L"].unit == "d^2/tau"
    assert units["sigma"] == "d" and units["gamma0"] == "tau^2/d^4" and units["alpha_low"] == "-"
    assert "run_id" not in units and "state" not in units                    # texts have no unit
    assert set(units) >= {c for c in TABLE_COLUMNS if c not in ("analysis_dir", "state", "state_reason", "structure_source",
                                                                "peaks_of_P")}


@pytest.mark.parametrize("name,data,expected", [
    ("t.csv", b"", "cannot be read as a table (No columns to parse from file); fix it"),
    ("t.csv", b"a,b\n1,2\n", "has no column 'run_id'; fix it"),
    ("t.csv", b"run_id,eta\nx,abc\n", "values, expected numbers; fix it"),
    ("t.csv", b"run_id,eta\n1,2.0\n", "column 'run_id' holds int64 values, expected texts; fix it"),
    ("t.parquet", b"PAR1garbage", "cannot be read as a table ("),
])
def test_a_table_that_cannot_be_used_is_refused_in_one_line(tmp_path, name, data, expected):
    (tmp_path / name).write_bytes(data)
    with pytest.raises(InputFileError) as refused:
        tables.read_table(tmp_path / name, {"run_id": "text", "eta": "number"}, "fix it")
    assert str(refused.value).startswith(f"{tmp_path / name}: ") and expected in str(refused.value)
    assert "\n" not in str(refused.value)


def test_a_table_that_fits_is_read_by_its_suffix(tmp_path):
    frame = pd.DataFrame({"run_id": ["x", "y"], "eta": [1.0, 2.0], "done": [True, False]})
    tables.write_parquet(frame, tmp_path / "t.parquet", {"eta": "1/tau"})
    frame.to_csv(tmp_path / "t.csv", index=False)
    for path in (tmp_path / "t.parquet", tmp_path / "t.csv"):
        read = tables.read_table(path, {"run_id": "text", "eta": "number", "done": "bool"}, "fix it")
        pd.testing.assert_frame_equal(read, frame)
