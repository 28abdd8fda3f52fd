"""JSON records are replaced whole (a write that fails leaves the previous file and no temporary one),
and read back checked against a schema, a misfit refused in one line naming the file and the place."""

import json

import pytest

from lmpgran.errors import InputFileError, RunDirectoryError
from lmpgran.io.jsonfile import NUMBER, TEXT, WHOLE, Each, one_of, read_json, write_json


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


SCHEMA = {"lines": Each({"g_start": NUMBER}), "mode": one_of("a", "b"), "note?": TEXT, "runs": [{"steps": WHOLE}]}
GOOD = {"lines": {"b1": {"g_start": 0.5}}, "mode": "a", "runs": [{"steps": 3}]}


@pytest.mark.parametrize("text,expected", [
    (b"", "x.json: is empty, not a JSON record; fix it"),
    (b"{garbage", "x.json: not readable as JSON (Expecting property name"),
    (b"\xff\xfe", "x.json: not readable as JSON ("),
    (b"[]", "x.json: holds a list, expected an object; fix it"),
    (b"{}", "x.json: 'lines' is missing, expected an object; fix it"),
    (json.dumps({**GOOD, "lines": {"b1": {"g_start": "0.5"}}}).encode(),
     "x.json: 'lines.b1.g_start' is a string, expected a number; fix it"),
    (json.dumps({**GOOD, "lines": {"b1": {"g_start": True}}}).encode(), "'lines.b1.g_start' is a boolean"),
    (json.dumps({**GOOD, "mode": "c"}).encode(), "'mode' is a string, expected one of 'a', 'b'"),
    (json.dumps({**GOOD, "note": 3}).encode(), "'note' is the int 3, expected a string"),
    (json.dumps({**GOOD, "runs": [{"steps": 3}, {"steps": -1}]}).encode(),
     "'runs[1].steps' is the int -1, expected a whole number >= 0"),
])
def test_a_record_that_does_not_fit_its_schema_is_refused_in_one_line(tmp_path, text, expected):
    (tmp_path / "x.json").write_bytes(text)
    with pytest.raises(InputFileError) as refused:
        read_json(tmp_path / "x.json", "fix it", SCHEMA)
    assert expected in str(refused.value) and str(refused.value).startswith(str(tmp_path / "x.json"))
    assert "\n" not in str(refused.value)


def test_a_record_that_fits_is_read_and_a_directory_is_refused(tmp_path):
    (tmp_path / "x.json").write_text(json.dumps({**GOOD, "extra": [1]}))
    assert read_json(tmp_path / "x.json", "fix it", SCHEMA)["extra"] == [1]       # keys not in the schema pass
    with pytest.raises(RunDirectoryError, match="is a directory, not a JSON file; fix it"):
        read_json(tmp_path, "fix it", error=RunDirectoryError)
