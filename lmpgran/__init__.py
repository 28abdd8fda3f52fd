"""lmpgran: Awazu's driven 2D granular pipe in LAMMPS, with analyses and a NumPy reference.

The public names below are imported on first use (``import lmpgran`` alone loads nothing else)::

    import lmpgran
    params = lmpgran.SimulationParams(width=9, bed_height=30, eta=1.0, gravity=0.004, run_time=100)
    result = lmpgran.run(params)                  # runs/<run id>/, resumed if interrupted
    series = result.run_dir.series()              # pandas: step, time, L, L_net, cm_y, ke, resets
    summary = lmpgran.analyze_run(result.run_dir.path,              # needs the 'analysis' extra
                                  inelasticity=lmpgran.cached_inelasticity(params))

The model and its LAMMPS mapping: docs/model.md.  The sub-packages follow the flow of the work,
each importing only from those before it (tests/test_layers.py): model (parameters, contact law,
bed, what a solid disk is), io (file formats), engines (LAMMPS, the NumPy reference), lifecycle (a
run and its directory), analysis (of a run), campaign (studies: planners, executors, Slurm),
validation (LAMMPS against the reference), paper (the reproduction and its report), cli.
"""

import importlib

__version__ = "0.1.0"

#: public name -> module defining it
_EXPORTS = {
    "SimulationParams": "lmpgran.model.params",
    "run": "lmpgran.lifecycle.runner",
    "run_directory": "lmpgran.lifecycle.runner",
    "RunResult": "lmpgran.lifecycle.runner",
    "make_engine": "lmpgran.lifecycle.engine",
    "RunDirectory": "lmpgran.lifecycle.rundir",
    "runs_table": "lmpgran.lifecycle.catalog",
    "analyze_run": "lmpgran.analysis.run_analysis",
    "cached_inelasticity": "lmpgran.engines.lammps.restitution",
    "Sweep": "lmpgran.campaign.sweep",
    "run_sweep": "lmpgran.campaign.sweep",
    "calibrate": "lmpgran.campaign.calibrate",
    "Calibration": "lmpgran.campaign.calibrate",
    **{name: "lmpgran.errors" for name in (
        "LmpgranError", "ParameterError", "LammpsError", "PluginBuildError", "RunDirectoryError", "SweepError",
        "SlurmError", "DumpFormatError", "CalibrationError", "MissingDependencyError", "RunInterrupted",
        "InputFileError", "DirectoryBusyError")},
}

__all__ = ["__version__", *_EXPORTS]


def _lazy_exports(namespace: dict, exports: dict[str, str]):
    """``(__getattr__, __dir__)`` of a package whose public names (name -> defining module) are imported
    on first access and then kept in ``namespace``, the package's globals()."""
    def getattr_(name: str):
        if name not in exports:
            raise AttributeError(f"module {namespace['__name__']!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(exports[name]), name)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted(set(namespace) | set(exports))

    return getattr_, dir_


__getattr__, __dir__ = _lazy_exports(globals(), _EXPORTS)
