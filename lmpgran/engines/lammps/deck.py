"""Rendering of LAMMPS input decks from the Jinja2 templates in ``templates/``.

Templates hold LAMMPS text only; every number they print is computed here from
validated parameters, and the only strings they receive are file names checked
against a conservative character set (LAMMPS has a ``shell`` command, so no
free text may reach a deck).
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import jinja2

from lmpgran import __version__
from lmpgran.errors import ParameterError
from lmpgran.model.bed import Bed, build_bed, write_data_file
from lmpgran.model.params import DEFAULT_STEPS_PER_CONTACT, SimulationParams
from lmpgran.model.solid import COHERENCE_THRESHOLD, CONTACT_TOLERANCE, MIN_ORDERED_CONTACTS

DECK_NAME = "in.lammps"
RESUME_DECK_NAME = "in.resume.lammps"
#: the closing command of every deck; the Python runner issues it in chunks
RUN_COMMAND = "run             ${n_steps} upto"
_SAFE_PATH = re.compile(r"[A-Za-z0-9_./+-]+")           # the whole path (fullmatch)
#: log lines per run
_THERMO_LINES = 100
#: the deck's Verlet-list skin (``neighbor 0.3 bin``) [d]
NEIGHBOR_SKIN = 0.3
#: most steps between two checks of the neighbour list, and the distance [d] a disk at twice the
#: bottom velocity may cover in them (1/30 of the skin; the list is rebuilt at skin/2)
NEIGHBOR_MAX_EVERY = 5
NEIGHBOR_CHECK_DRIFT = 0.01


def _environment() -> jinja2.Environment:
    loader = jinja2.FunctionLoader(
        lambda name: resources.files("lmpgran.templates").joinpath(name).read_text())
    return jinja2.Environment(loader=loader, undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True, autoescape=False)


def _number(value) -> str:
    """Shortest text that reads back as the same number."""
    return str(int(value)) if isinstance(value, int) else repr(float(value))


def safe_path(name: str, value: str | Path) -> str:
    text = str(value)
    if not _SAFE_PATH.fullmatch(text):
        raise ParameterError(name, text, "a path of letters, digits and _ . / + - only (no spaces, quotes or line breaks)")
    return text


def neighbor_check_every(params: SimulationParams) -> int:
    """Steps between LAMMPS's neighbour-list checks (``neigh_modify every``) [-].

    The most steps, at most NEIGHBOR_MAX_EVERY, in which a disk at 2 V moves no more than
    NEIGHBOR_CHECK_DRIFT; 1 when dt or V is large (k = 62 at dt = t_c/50, say).  Checking every
    step cost 2-7 % of a step (bench/bench_lammps_settings.py).
    """
    steps = int(NEIGHBOR_CHECK_DRIFT / (2.0 * params.bottom_velocity * params.time_step))
    return max(1, min(NEIGHBOR_MAX_EVERY, steps))


def deck_values(params: SimulationParams, plugin_file: str | Path) -> dict[str, str]:
    """Every value a deck prints, as text, computed from ``params``."""
    n_steps = params.n_steps
    values = {
        "width": params.width, "k": params.k, "eta": params.eta,
        "bottom_velocity": params.bottom_velocity, "gravity": params.gravity, "seed": params.seed,
        "gran_gamma": params.gran_gamma, "wall_centre_x": params.wall_centre_x,
        "time_step": params.time_step, "n_steps": n_steps,
        "neighbor_skin": NEIGHBOR_SKIN, "neighbor_every": neighbor_check_every(params),
        "neighbor_drift": NEIGHBOR_CHECK_DRIFT,
        "sample_every": params.sample_every,
        "thermo_every": max(1, n_steps // _THERMO_LINES),
        "restart_every": params.restart_every, "dump_every": params.dump_every,
        "profile_every": params.profile_every, "profile_top": params.profile_top, "diameter": params.diameter,
        "steps_per_contact": DEFAULT_STEPS_PER_CONTACT,
        "structure_every": params.structure_every, "contact_distance": (1.0 + CONTACT_TOLERANCE) * params.diameter,
        "coherence_threshold": COHERENCE_THRESHOLD, "min_ordered_contacts": MIN_ORDERED_CONTACTS,
        "wall_surface_x": 0.5 * params.width,
    }
    text = {key: _number(value) for key, value in values.items()}
    for optional in ("dump_every", "profile_every", "structure_every"):      # 0: the block is left out of the deck
        text[optional] = text[optional] if values[optional] else ""
    text.update(run_id=params.run_id, version=__version__,
                plugin_file=safe_path("plugin_file", plugin_file))
    return text


def render_deck(params: SimulationParams, plugin_file: str | Path) -> str:
    """The deck that builds the bed from ``bed.data`` and runs to ``n_steps``."""
    return _environment().get_template("in.lammps.j2").render(
        deck_name=DECK_NAME, **deck_values(params, plugin_file))


def render_resume_deck(params: SimulationParams, plugin_file: str | Path, restart_file: str | Path) -> str:
    """The deck that continues the same run from ``restart_file`` up to ``n_steps``."""
    return _environment().get_template("in.resume.lammps.j2").render(
        deck_name=RESUME_DECK_NAME, restart_file=safe_path("restart_file", restart_file),
        **deck_values(params, plugin_file))


def split_run_command(deck: str) -> str:
    """The deck without its closing run command (the runner issues that in chunks)."""
    head, sep, tail = deck.rpartition(RUN_COMMAND)
    if not sep or tail.strip():
        raise ValueError(f"deck does not end with '{RUN_COMMAND}'")
    return head


def write_deck_files(directory: str | Path, params: SimulationParams, plugin_file: str | Path,
                     bed: Bed | None = None) -> Path:
    """Write ``bed.data`` (``bed``, default the lattice bed of ``params``) and ``in.lammps`` into ``directory``.

    The deck is rendered first, so a refused plugin path writes nothing.  Returns the deck's path.
    """
    text = render_deck(params, plugin_file)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    write_data_file(bed if bed is not None else build_bed(params), params, directory / "bed.data")
    deck_file = directory / DECK_NAME
    deck_file.write_text(text)
    return deck_file
