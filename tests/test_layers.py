"""The package's layers: every import of an lmpgran module (at module level or inside a function)
goes to the same or a lower layer, so no import runs back up and none closes a circle between
layers.  The order is the flow of the work (lmpgran/__init__.py's docstring)."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "lmpgran"
#: lowest first: a module may import from its own layer and those before it
LAYERS = ("errors", "optional", "notes", "model", "io", "engines", "lifecycle", "analysis", "campaign",
          "validation", "paper", "cli")


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> int:
    return LAYERS.index(module.split(".")[1])


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("lmpgran."):
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("lmpgran."))
    return found


def test_every_module_is_in_a_layer():
    modules = [_module(p) for p in PACKAGE.rglob("*.py") if _module(p) != "lmpgran"]
    assert modules and all(m.split(".")[1] in LAYERS for m in modules), sorted(
        m for m in modules if m.split(".")[1] not in LAYERS)


def test_no_import_runs_up_a_layer():
    upward = sorted((_module(p), target) for p in PACKAGE.rglob("*.py") if _module(p) != "lmpgran"
                    for target in _imports(p) if _layer(target) > _layer(_module(p)))
    assert upward == []


def test_the_check_sees_an_upward_import(tmp_path):
    """The checker itself: an engine module importing the analysis is found."""
    module = tmp_path / "lmpgran" / "engines" / "x.py"
    module.parent.mkdir(parents=True)
    module.write_text("def f():\n    from lmpgran.analysis.structure import frame_structure\n")
    assert _imports(module) == {"lmpgran.analysis.structure"}
    assert _layer("lmpgran.analysis.structure") > _layer("lmpgran.engines.x")
