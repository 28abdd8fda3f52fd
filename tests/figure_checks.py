"""Checks shared by the figure tests: every axis that shows data is labelled, with a unit in brackets
where its quantity has one, and each figure is written as a 200 dpi PNG with an SVG beside it."""

from __future__ import annotations

import re
from pathlib import Path

from PIL import Image

#: quantities without a unit: the paper's primed (rescaled) lengths and rates, order parameters,
#: counts per cell (a label naming one of these needs no [unit])
DIMENSIONLESS = ("h'/b'", r"\sigma'/b'", "a'/b'", "e'b'", r"\psi_6", "solid row fraction", "centres per")
UNIT = re.compile(r"\[[^\]]+\]")


def _needs_label(axis) -> bool:
    """An axis needs a label where it shows tick labels (an inner axis of a shared column shows none)."""
    return any(label.get_visible() for label in axis.get_ticklabels())


def label_problems(fig) -> list[str]:
    """What is wrong with the axis labels of ``fig`` (drawn: call after saving it); [] when nothing is.

    Axes without data (a panel that only says why it is empty) are skipped; a colour bar is checked
    along its long axis only."""
    problems = []
    for ax in fig.axes:
        colorbar = getattr(ax, "_colorbar", None)
        if colorbar is not None:
            axes = [ax.yaxis if colorbar.orientation == "vertical" else ax.xaxis]
        elif ax.has_data():
            axes = [axis for axis in (ax.xaxis, ax.yaxis) if _needs_label(axis)]
        else:
            continue
        for axis in axes:
            label = axis.get_label_text()
            if not label:
                problems.append(f"{ax.get_title()!r}: its {axis.axis_name} axis has no label")
            elif not UNIT.search(label) and not any(name in label for name in DIMENSIONLESS):
                problems.append(f"{ax.get_title()!r}: {label!r} has no [unit] and is no dimensionless quantity")
    return problems


def check_written(paths) -> None:
    """``paths`` are a PNG at 200 dpi (as its pHYs chunk says) and an SVG of the same name."""
    png, svg = (Path(p) for p in paths)
    assert png.suffix == ".png" and svg == png.with_suffix(".svg"), paths
    with Image.open(png) as image:
        assert image.format == "PNG" and [round(v) for v in image.info["dpi"]] == [200, 200], (png, image.info)
    assert b"<svg" in svg.read_bytes()[:2000], svg


def keep_figures(monkeypatch, *modules) -> list:
    """Record every Figure the modules' ``subplots`` makes: [(figure, axes), ...] in drawing order."""
    drawn = []
    for module in modules:
        real = module.subplots

        def keep(*args, _real=real, **kwargs):
            drawn.append(_real(*args, **kwargs))
            return drawn[-1]

        monkeypatch.setattr(module, "subplots", keep)
    return drawn
