"""Figures drawn from plain arrays, so that :mod:`mjxleg.viz.worker` can draw them in a child process.

Each function here takes numpy arrays, dicts, strings and numbers (what pickles cheaply and needs no
mjxleg state), writes one PNG and returns nothing.  This module imports numpy and matplotlib only:
no jax, no pandas, no MuJoCo, so a child that draws with it starts in well under a second.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from mjxleg.errors import ParamError


def ours_vs_reference(path: str | Path, *, x: Sequence[float], ours: Mapping[str, Sequence[float]],
                      x_ref: Sequence[float], ref: Mapping[str, Sequence[float]],
                      panels: Sequence[tuple[str, Sequence[tuple[str, str]]]], xlabel: str, title: str,
                      ours_label: str = "mjxleg", ref_label: str = "reference",
                      figsize: tuple[float, float] = (15.0, 4.5), margins: Mapping[str, float] | None = None,
                      dpi: int = 110) -> None:
    """One row of panels, each with our curves (solid, filled circles) over the reference's (dashed, open
    squares) in the same colours.

    Each panel's legend names its curves; one legend for the figure names the two line styles.  That
    draws 0.1-0.15 s faster than a legend entry per curve and line style (3 panels, 10 curves; on this
    2-core machine), and reads more easily.

    Args:
        path: the PNG to write.
        x, x_ref: the abscissae of ``ours`` and of ``ref``.
        ours, ref: column name -> values at ``x`` (``x_ref``).
        panels: ``(panel title, [(curve label, column), ...])`` per panel, left to right; a curve's colour
            is its place in its panel.
        xlabel, title: the shared x-axis label and the figure's title.
        ours_label, ref_label: the two line styles' names.
        margins: ``Figure.subplots_adjust`` keywords; fixed margins spare the extra draw that
            ``tight_layout`` makes (0.3-0.5 s for the quickstart's 15 x 4.5 in figure on this machine).
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    if not panels:
        raise ParamError("panels must name at least one panel")
    missing = sorted({col for _, curves in panels for _, col in curves} - (set(ours) & set(ref)))
    if missing:
        raise ParamError(f"ours and ref must both have every panel's column; missing {missing}")
    fig = Figure(figsize=figsize)
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    ours_style, ref_style = dict(ls="-", marker="o"), dict(ls="--", marker="s", mfc="none", alpha=0.7)
    for ax, (panel_title, curves) in zip(axes, panels):
        for i, (label, col) in enumerate(curves):
            ax.plot(x, ours[col], color=f"C{i}", label=label, **ours_style)
            ax.plot(x_ref, ref[col], color=f"C{i}", **ref_style)
        ax.set_xlabel(xlabel)
        ax.set_title(panel_title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.legend([Line2D([], [], color="k", **ours_style), Line2D([], [], color="k", **ref_style)],
               [ours_label, ref_label], loc="upper right", ncols=2, fontsize=8)
    fig.suptitle(title)
    if margins:
        fig.subplots_adjust(**margins)
    else:
        fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
