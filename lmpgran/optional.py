"""Optional dependencies, imported where they are needed, with the extra that installs them.

A run needs none of them; figures need ``lmpgran[plot]``, the analyses ``lmpgran[analysis]``,
the MDAnalysis dump reader ``lmpgran[mdanalysis]`` (see pyproject.toml).
"""

import importlib
from types import ModuleType

from lmpgran.errors import MissingDependencyError

#: the modules each extra of pyproject.toml installs (tests/test_optional.py checks that they agree)
EXTRAS = {"plot": ("matplotlib",), "analysis": ("hmmlearn", "statsmodels", "matplotlib", "freud"), "mdanalysis": ("MDAnalysis",)}
#: the PyPI distribution of a module, where its name differs
DISTRIBUTIONS = {"freud": "freud-analysis"}


def require(module: str, extra: str) -> ModuleType:
    """Import ``module``, or raise MissingDependencyError naming ``pip install 'lmpgran[extra]'``."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        package = module.partition(".")[0]
        if exc.name is None or exc.name.partition(".")[0] != package:
            raise                                   # something the package itself needs is missing
        raise MissingDependencyError(f"{DISTRIBUTIONS.get(package, package)} is not installed; it comes with the optional extra "
                                     f"'{extra}': pip install 'lmpgran[{extra}]'") from exc


def require_extra(extra: str) -> None:
    """Raise MissingDependencyError naming ``extra`` unless every module it installs can be imported."""
    for module in EXTRAS[extra]:
        require(module, extra)
