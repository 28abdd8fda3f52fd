"""JSON records are replaced whole: a write that fails leaves the previous file and no temporary one."""

import json

import pytest

from lmpgran.io.jsonfile import write_json


def test_a_record_round_trips_with_its_options(tmp_path):
    path = write_json(tmp_path / "a.json", {"b": 1, "a": float("nan")}, sort_keys=True)
    assert path.read_text() == '{\n  "a": NaN,\n  "b": 1\n}\n'
    assert json.loads(write_json(path, {"x": {1, 2}}, default=sorted).read_text()) == {"x": [1, 2]}


def test_a_failed_write_leaves_the_previous_record(tmp_path):
    path = write_json(tmp_path / "status.json", {"state": "running"})
    with pytest.raises(TypeError):
        write_json(path, {"state": object()})           # not serialisable: fails half-way through
    assert json.loads(path.read_text()) == {"state": "running"}
    assert [p.name for p in tmp_path.iterdir()] == ["status.json"]
