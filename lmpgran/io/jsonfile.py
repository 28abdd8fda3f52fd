"""JSON records written whole or not at all (a crash or a kill while one is written leaves the
previous file in place, never half of the new one), and read back checked against a schema: a
record that cannot be read or does not fit is refused in one line naming the file."""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from lmpgran.errors import InputFileError, one_line


def write_json(path: str | Path, data, *, sort_keys: bool = False, default=None) -> Path:
    """Write ``data`` to ``path`` as indented JSON with a final newline, atomically; returns the path.

    The text goes to a temporary file beside ``path`` (named by process and thread, so concurrent
    writers never share one), which then replaces ``path`` in one rename.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=sort_keys, default=default) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@dataclass(frozen=True)
class Kind:
    """A leaf of a JSON schema: what a value must be, said in a refusal (``accepted``), and the test."""

    accepted: str
    test: Callable[[object], bool]


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


#: leaves of the schemas of the records lmpgran reads back
NUMBER = Kind("a number", _is_number)
WHOLE = Kind("a whole number >= 0", lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0)
TEXT = Kind("a string", lambda v: isinstance(v, str))
BOOL = Kind("true or false", lambda v: isinstance(v, bool))
OBJECT = Kind("a JSON object", lambda v: isinstance(v, dict))
PAIR = Kind("a list of two numbers", lambda v: isinstance(v, list) and len(v) == 2 and all(map(_is_number, v)))


def one_of(*values: str) -> Kind:
    """A leaf that is one of the strings ``values``."""
    return Kind("one of " + ", ".join(map(repr, values)), lambda v: v in values)


def optional(kind: Kind) -> Kind:
    """``kind`` or null."""
    return Kind(f"{kind.accepted} or null", lambda v: v is None or kind.test(v))


@dataclass(frozen=True)
class Each:
    """A schema of a JSON object of any keys, each value of schema ``item``."""

    item: object


def _type_name(value) -> str:
    return "null" if value is None else {dict: "an object", list: "a list", str: "a string", bool: "a boolean"}.get(
        type(value), f"the {type(value).__name__} {value!r}"[:60])


def _accepted(schema) -> str:
    """What a value of ``schema`` is, in words."""
    return schema.accepted if isinstance(schema, Kind) else "a list" if isinstance(schema, list) else "an object"


def _mismatch(value, schema, where: str) -> tuple[str, str, str] | None:
    """(where, what is found, what is expected) of the first place ``value`` breaks ``schema``, else None.

    A schema is a :class:`Kind`, a dict of key -> schema (a key ending in ``?`` may be absent; other
    keys are not checked), a one-item list (a list whose items have that schema) or :class:`Each`.
    """
    if isinstance(schema, Kind):
        return None if schema.test(value) else (where, _type_name(value), schema.accepted)
    if isinstance(schema, list):
        if not isinstance(value, list):
            return where, _type_name(value), "a list"
        return next(filter(None, (_mismatch(v, schema[0], f"{where}[{i}]") for i, v in enumerate(value))), None)
    if not isinstance(value, dict):
        return where, _type_name(value), "an object"
    if isinstance(schema, Each):
        return next(filter(None, (_mismatch(v, schema.item, f"{where}.{k}") for k, v in value.items())), None)
    for key, item in schema.items():
        name = key.removesuffix("?")
        if name not in value:
            if not key.endswith("?"):
                return f"{where}.{name}", "missing", _accepted(item)
            continue
        found = _mismatch(value[name], item, f"{where}.{name}")
        if found:
            return found
    return None


def read_json(path: str | Path, fix: str, schema=OBJECT, error: type[Exception] = InputFileError):
    """The JSON record in ``path``, checked against ``schema`` (see :func:`_mismatch`); ``error``
    (:class:`~lmpgran.errors.InputFileError` unless given) naming the file, what is wrong and
    ``fix``, what to do, when it cannot be read, is no JSON or does not fit."""
    path = Path(path)
    try:
        text = path.read_bytes()
        data = json.loads(text) if text.strip() else None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not a JSON file; {fix}") from None
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else one_line(exc)
        raise error(f"{path}: not readable as JSON ({reason}); {fix}") from None
    if data is None and not text.strip():
        raise error(f"{path}: is empty, not a JSON record; {fix}")
    return checked(data, path, fix, schema, error)


def checked(data, path: str | Path, fix: str, schema, error: type[Exception] = InputFileError):
    """``data``, a record read from ``path``, if it fits ``schema``; else ``error`` naming the file,
    the first place it breaks the schema and ``fix``."""
    found = _mismatch(data, schema, "")
    if found:
        where, what, accepted = found
        place = f"'{where.lstrip('.')}' is" if where else "holds"
        raise error(f"{path}: {place} {what}, expected {accepted}; {fix}")
    return data
