"""What every figure shares: lines thinned to a min/max envelope, subplots without
pyplot, the legend above the axes, the title, and saving without dates or versions."""

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from mtbsim.model.units import metric_unit

UM = 1e6
"""Micrometres per metre (the figures' lengths are in µm)."""
MAX_POINTS = 4000
"""Points per plotted line: longer series are reduced to their min/max envelope."""


def _thin(t, y):
    """Min/max envelope of ``y(t)`` in ``MAX_POINTS // 2`` bins (keeps oscillations
    visible and bounds the figure's memory for long runs)."""
    n = len(t)
    if n <= MAX_POINTS:
        return t, y
    bins = MAX_POINTS // 2
    edges = np.linspace(0, n, bins + 1).astype(int)
    lo = np.minimum.reduceat(y, edges[:-1])
    hi = np.maximum.reduceat(y, edges[:-1])
    tt = np.repeat(t[edges[:-1]], 2)
    yy = np.empty(2 * bins)
    yy[0::2], yy[1::2] = lo, hi
    return tt, yy


def _subplots(*grid, figsize, name: str, **kw):
    """A figure and its axes, without pyplot (no global figure registry, no GUI); the
    scenario's name stands in the top-left corner."""
    fig = Figure(figsize=figsize)
    if name:
        fig.text(0.005, 0.995, f"scenario: {name}", ha="left", va="top", fontsize=9,
                 color="0.3")
    return fig, fig.subplots(*grid, **kw)


def _line(ax, t, y, *args, **kw):
    ax.plot(*_thin(t, y), *args, **kw)


def _legend(ax, ncol: int = 3) -> None:
    """Legend in the band above the axes, right-aligned (the title is left-aligned)."""
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=ncol, frameon=False,
              fontsize=8, borderaxespad=0.2, handlelength=1.8, columnspacing=1.0)


def _title(ax, text: str) -> None:
    ax.set_title(text, loc="left", fontsize=10)


def _save(fig, path: Path, dpi: float, margins: dict) -> Path:
    # fixed margins: an automatic layout engine costs more than drawing the figure; a
    # test checks that no text leaves the figure
    fig.subplots_adjust(**margins)
    kw = {"pil_kwargs": {"compress_level": 1}} if path.suffix == ".png" else {}
    fig.savefig(path, dpi=dpi, metadata=_METADATA[path.suffix], **kw)
    return path


_METADATA = {".png": {"Software": None}, ".pdf": {"Creator": None, "Producer": None,
                                                  "CreationDate": None},
             ".svg": {"Date": None, "Creator": None}}
"""No dates or versions in the files: the same result redraws to the same bytes."""


def metric_words(key: str) -> str:
    """A metric's key in words, without its unit: ``position_error_max_m.x`` ->
    ``position error max, x``."""
    base, _, part = key.partition(".")
    unit = metric_unit(key)
    suffix = {"m s-1": "_m_s", "rad s-1": "_rad_s", "1": ""}.get(unit, f"_{unit}")
    words = (base.removesuffix(suffix) if suffix else base).replace("_", " ")
    return words + (f", {part}" if part else "")


def metric_label(key: str, unit: str | None = None) -> str:
    """A metric's key in words with its unit: ``position_error_max_m.x`` ->
    ``position error max, x (m)`` (the unit from the key, as the study tables read
    it, or ``unit`` where a figure shows another, :func:`display_unit`)."""
    unit = metric_unit(key) if unit is None else unit
    return metric_words(key) if unit == "1" else f"{metric_words(key)} ({unit})"


DISPLAY_UNITS = {"m": ("µm", UM), "m s-1": ("µm/s", UM), "rad": ("deg", 180 / math.pi),
                 "rad s-1": ("deg/s", 180 / math.pi)}
"""SI unit of a metric -> (unit of its figures, factor): cells are measured in µm and
angles read in degrees."""


def display_unit(key: str) -> tuple[str, float]:
    """The unit a figure shows a metric in and the factor from SI."""
    unit = metric_unit(key)
    return DISPLAY_UNITS.get(unit, (unit, 1.0))
