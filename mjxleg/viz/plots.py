"""Reusable matplotlib helpers for exploring results: time histories, peak-vs-parameter curves,
relative-error heat maps and 2-D risk maps.

Conventions: values are SI inside; units appear only at the edges, i.e. in the column names of the
DataFrames these helpers read (``femur_mid_moment_Nm``, ``butt_mass_kg``) and in the axis labels
they write (:func:`label_of`).  Relative errors (``mean_relerr``, ``relerr_<metric>``) are
*fractions* in the tables and are shown in percent.

Every plotting function takes an optional ``ax``; without one it opens a new figure.  Each returns
the :class:`matplotlib.axes.Axes` it drew on and writes nothing to disk: call :func:`save` for a
PNG.  Bad input raises :class:`mjxleg.errors.ParamError` naming the argument or column.

This module uses numpy, pandas and matplotlib only (no jax).
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from mjxleg.errors import ParamError, check_range
from mjxleg.model.published import MEAN_COLUMN, RELERR_PREFIX  # the columns of a table of relative errors

CORRIDOR_COLUMNS = ("time_s", "lower", "upper")
TIME_UNITS = {"ms": 1e3, "s": 1.0}
# column-name suffix (after the last "_") -> unit shown on axes
UNITS = {
    "kg": "kg",
    "Nm": "N m",
    "mm": "mm",
    "deg": "deg",
    "g": "g",
    "kN": "kN",
    "N": "N",
    "ms": "ms",
    "s": "s",
    "m": "m",
    "pct": "%",
    "kmh": "km/h",
}
FAILED_COLOR = "0.75"  # masked (NaN) cells: failed variants


def pyplot():
    """``matplotlib.pyplot``, with the Agg backend selected when no display exists.

    The backend is left alone when pyplot is already imported (a notebook's inline backend, a
    backend chosen by the caller) or ``MPLBACKEND`` is set; otherwise Agg is used on a Linux
    machine without ``DISPLAY``/``WAYLAND_DISPLAY`` (headless runs, CI).

    Returns:
        The ``matplotlib.pyplot`` module.
    """
    import matplotlib

    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if headless and "matplotlib.pyplot" not in sys.modules and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig_or_ax, path, dpi: int = 110) -> Path:
    """Write a figure to a PNG file and close it.

    Args:
        fig_or_ax: a :class:`matplotlib.figure.Figure`, or an ``Axes`` (its figure is saved), e.g.
            the return value of any plotting function here.
        path: output file; missing parent folders are created.
        dpi: resolution of the PNG.

    Returns:
        ``path`` as a :class:`pathlib.Path`.
    """
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    if isinstance(fig_or_ax, Axes):
        fig = fig_or_ax.figure
    elif isinstance(fig_or_ax, Figure):
        fig = fig_or_ax
    else:
        raise ParamError(f"fig_or_ax must be a matplotlib Figure or Axes, got {type(fig_or_ax).__name__}")
    if not (isinstance(dpi, (int, float)) and dpi > 0):
        raise ParamError(f"dpi must be a positive number, got {dpi!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # tight_layout not applicable to some layouts
        fig.tight_layout()
    fig.savefig(path, dpi=dpi, format="png")
    pyplot().close(fig)
    return path


# --- labels -----------------------------------------------------------------------------------


def _is_relerr(column) -> bool:
    name = str(column)
    return name == MEAN_COLUMN or name.startswith(RELERR_PREFIX)


def _quantity(column) -> tuple[str, str | None]:
    """(readable name, unit or None) of a column name."""
    name = str(column)
    if name == MEAN_COLUMN:
        return "mean relative error", "%"
    if name.startswith(RELERR_PREFIX):
        metric, _ = _quantity(name[len(RELERR_PREFIX):])
        return f"{metric} relative error", "%"
    stem, sep, suffix = name.rpartition("_")
    if sep and stem and suffix in UNITS:
        return stem.replace("_", " "), UNITS[suffix]
    return name.replace("_", " "), None


def label_of(column) -> str:
    """Axis label of a column name: its unit suffix becomes a bracketed unit.

    ``butt_mass_kg`` -> ``"butt mass [kg]"``, ``femur_mid_moment_Nm`` -> ``"femur mid moment [N m]"``,
    ``mean_relerr`` -> ``"mean relative error [%]"``, ``relerr_femur_mid_moment_Nm`` ->
    ``"femur mid moment relative error [%]"``; a name without a known suffix (see :data:`UNITS`)
    only has its underscores replaced by spaces.

    Args:
        column: a column name (anything ``str()`` accepts).

    Returns:
        The label.
    """
    name, unit = _quantity(column)
    return f"{name} [{unit}]" if unit else name


def _display_factor(column) -> float:
    """Factor from a column's values to the displayed ones: relative errors (fractions) -> %."""
    return 100.0 if _is_relerr(column) else 1.0


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{float(v):g}"
    return str(v)


# --- validation -------------------------------------------------------------------------------


def _check_frame(df, arg: str = "df") -> pd.DataFrame:
    if not isinstance(df, pd.DataFrame):
        raise ParamError(f"{arg} must be a pandas DataFrame, got {type(df).__name__}")
    return df


def _check_columns(df: pd.DataFrame, arg: str = "df", **columns) -> None:
    """Each ``name=column`` must be a column of ``df``; the error names the argument."""
    for argname, col in columns.items():
        if col is None:
            continue
        if col not in df.columns:
            listed = ", ".join(map(str, df.columns))
            raise ParamError(f"{argname}: column {col!r} not in the DataFrame {arg}; columns: {listed}")


def _column(df: pd.DataFrame, col, argname: str, *, finite: bool) -> np.ndarray:
    """Column ``col`` of ``df`` as float64, checked by ``errors.check_range`` (finite only if ``finite``)."""
    return check_range(f"{argname}: column {col!r}", df[col].to_numpy(), finite=finite, dtype=float,
                       allow_empty=True)


def _check_no_duplicates(df: pd.DataFrame, keys: dict) -> None:
    """Raise when a combination of the key columns occurs more than once (no silent averaging)."""
    cols = list(keys.values())
    dup = df.duplicated(cols, keep=False)
    if dup.any():
        first = df.loc[dup, cols].iloc[0]
        n = int((df[cols] == first.to_numpy()).all(axis=1).sum())
        names = ", ".join(f"{a}={c!r}" for a, c in keys.items())
        cell = ", ".join(f"{c}={_fmt(first[c])}" for c in cols)
        raise ParamError(f"{names}: {int(dup.sum())} rows share a cell, e.g. ({cell}) occurs {n} times; "
                         "filter or aggregate df so that each cell has one row")


def _check_keys(df: pd.DataFrame, keys: dict) -> None:
    for argname, col in keys.items():
        if df[col].isna().any():
            raise ParamError(f"{argname}: column {col!r} has {int(df[col].isna().sum())} missing value(s)")


def _axes(ax, figsize=(6.0, 4.2)):
    if ax is not None:
        from matplotlib.axes import Axes

        if not isinstance(ax, Axes):
            raise ParamError(f"ax must be a matplotlib Axes or None, got {type(ax).__name__}")
        return ax
    _, ax = pyplot().subplots(figsize=figsize)
    return ax


def _cmap(cmap, *, reverse: bool = False):
    import matplotlib
    from matplotlib.colors import Colormap

    if isinstance(cmap, Colormap):
        out = cmap
    else:
        try:
            out = matplotlib.colormaps[cmap]
        except (KeyError, TypeError):
            raise ParamError(f"cmap must be a matplotlib colormap or its name, got {cmap!r}") from None
    if reverse:
        out = out.reversed()
    return out.with_extremes(bad=FAILED_COLOR)


# --- time histories ---------------------------------------------------------------------------


def _corridor(corridor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(corridor, pd.DataFrame):
        missing = [c for c in CORRIDOR_COLUMNS if c not in corridor.columns]
        if missing:
            raise ParamError(f"corridor DataFrame lacks column(s) {', '.join(missing)}; needs "
                             f"{', '.join(CORRIDOR_COLUMNS)}; columns: {', '.join(map(str, corridor.columns))}")
        parts = [corridor[c] for c in CORRIDOR_COLUMNS]
    elif isinstance(corridor, (tuple, list)) and len(corridor) == 3:
        parts = list(corridor)
    else:
        raise ParamError("corridor must be a tuple (t_c, lo, hi) or a DataFrame with columns "
                         f"{', '.join(CORRIDOR_COLUMNS)}, got {type(corridor).__name__}")
    try:
        tc, lo, hi = (np.asarray(p, dtype=float) for p in parts)
    except (TypeError, ValueError) as e:
        raise ParamError(f"corridor values must be numeric ({e})") from None
    if not (tc.ndim == lo.ndim == hi.ndim == 1):
        raise ParamError(f"corridor arrays must be 1-D, got shapes t_c {tc.shape}, lo {lo.shape}, hi {hi.shape}")
    if not (len(tc) == len(lo) == len(hi)) or len(tc) < 2:
        raise ParamError(f"corridor arrays must have equal lengths >= 2, got t_c {len(tc)}, lo {len(lo)}, "
                         f"hi {len(hi)}")
    if not (np.all(np.isfinite(tc)) and np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ParamError("corridor values must be finite (no NaN/inf in t_c, lo, hi)")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise ParamError(f"corridor lower bound exceeds upper bound at {bad.size} point(s), first at t={tc[i]:g} s: "
                         f"lo={lo[i]:g} > hi={hi[i]:g}; need lo <= hi everywhere")
    return tc, lo, hi


def time_history(t, y, *, corridor=None, ax=None, label=None, ylabel: str | None = None, scale: float = 1.0,
                 time_unit: str = "ms", **line_kw):
    """Plot one or several time histories, optionally over a corridor band.

    Args:
        t: times [s], 1-D array of length ``nt``.
        y: values, 1-D of length ``nt`` (one line) or 2-D ``(nt, k)`` (``k`` lines), SI or edge
            units as the caller holds them.
        corridor: optional band drawn behind the lines (grey, labelled "corridor"): a tuple
            ``(t_c, lo, hi)`` with ``t_c`` in s and ``lo``/``hi`` in the units of ``y`` (before
            ``scale``), or a DataFrame with columns ``time_s``, ``lower``, ``upper``.  Needs equal
            lengths and ``lo <= hi`` everywhere.
        ax: Axes to draw on; None opens a new figure.
        label: legend label: a string (each of ``k > 1`` lines gets ``"label [i]"``) or a sequence
            of ``k`` strings.
        ylabel: y-axis label; it states the displayed unit, e.g. ``"force [kN]"`` with
            ``scale=1e-3``.
        scale: factor applied to ``y`` (and the corridor) for display, e.g. ``1e-3`` for N -> kN.
        time_unit: ``"ms"`` or ``"s"``: unit of the time axis.
        **line_kw: passed to :meth:`matplotlib.axes.Axes.plot` (``color``, ``lw``, ...).

    Returns:
        The Axes drawn on.
    """
    if time_unit not in TIME_UNITS:
        raise ParamError(f"time_unit must be one of {', '.join(TIME_UNITS)}, got {time_unit!r}")
    if not (isinstance(scale, (int, float, np.number)) and math.isfinite(scale) and scale != 0):
        raise ParamError(f"scale must be a finite non-zero number, got {scale!r}")
    try:
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
    except (TypeError, ValueError) as e:
        raise ParamError(f"t and y must be numeric arrays ({e})") from None
    if t.ndim != 1:
        raise ParamError(f"t must be 1-D, got shape {t.shape}")
    if y.ndim not in (1, 2):
        raise ParamError(f"y must be 1-D or 2-D (nt, k), got shape {y.shape}")
    if y.shape[0] != t.shape[0]:
        raise ParamError(f"t and y lengths differ: len(t)={t.shape[0]}, len(y)={y.shape[0]} (y shape {y.shape})")
    y2 = y.reshape(len(t), -1)
    k = y2.shape[1]
    if label is None or isinstance(label, str):
        labels = [label] * k if (label is None or k == 1) else [f"{label} [{i}]" for i in range(k)]
    elif isinstance(label, Sequence) and len(label) == k:
        labels = [str(s) for s in label]
    else:
        raise ParamError(f"label must be a string or a sequence of {k} strings (one per column of y), got {label!r}")
    band = _corridor(corridor) if corridor is not None else None

    ax = _axes(ax)
    f = TIME_UNITS[time_unit]
    if band is not None:
        tc, lo, hi = band
        ax.fill_between(tc * f, lo * scale, hi * scale, color="0.5", alpha=0.3, lw=0, label="corridor", zorder=1)
    for i in range(k):
        ax.plot(t * f, y2[:, i] * scale, label=labels[i], zorder=2, **line_kw)
    ax.set_xlabel(f"time [{time_unit}]")
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if band is not None or label is not None:
        ax.legend(fontsize=8)
    return ax


# --- peak vs parameter ------------------------------------------------------------------------


def peak_vs_param(df: pd.DataFrame, x: str, y: str, *, group: str | None = None, ax=None,
                  reference: pd.DataFrame | None = None, marker: str = "o"):
    """One curve of column ``y`` against column ``x`` per value of ``group`` (or a single curve).

    Each curve is sorted by ``x``; relative-error columns are shown in %.  Axis labels come from
    the column names (:func:`label_of`).

    Args:
        df: a tidy table, one row per variant (e.g. ``mjxleg.sweep`` output).
        x: column on the x axis, e.g. ``"butt_mass_kg"``.
        y: column on the y axis, e.g. ``"femur_mid_moment_Nm"``.
        group: optional column; one line per value, legend ``"group=value"``.
        ax: Axes to draw on; None opens a new figure.
        reference: optional DataFrame with the same ``x`` and ``y`` columns (and optionally
            ``group``, then one curve per group in the matching colour), drawn dashed with open
            markers and labelled "reference".
        marker: matplotlib marker of the points.

    Returns:
        The Axes drawn on.
    """
    _check_frame(df)
    _check_columns(df, x=x, y=y, group=group)
    _column(df, x, "x", finite=False)
    _column(df, y, "y", finite=False)
    if reference is not None:
        _check_frame(reference, "reference")
        _check_columns(reference, "reference", x=x, y=y)
        _column(reference, x, "x", finite=False)
        _column(reference, y, "y", finite=False)
    if group is not None:
        _check_keys(df, {"group": group})

    ax = _axes(ax)
    fy = _display_factor(y)

    def curve(d: pd.DataFrame, **kw):
        d = d.sort_values(x, kind="mergesort")
        return ax.plot(d[x].to_numpy(dtype=float), fy * d[y].to_numpy(dtype=float), **kw)

    colors = {}
    if group is None:
        curve(df, marker=marker, ls="-", color="C0")
    else:
        for i, (value, sub) in enumerate(df.groupby(group, sort=True)):
            colors[value] = f"C{i % 10}"
            curve(sub, marker=marker, ls="-", color=colors[value], label=f"{group}={_fmt(value)}")
    if reference is not None:
        ref_kw = dict(marker=marker, ls="--", mfc="none", mew=1.4)
        if group is not None and group in reference.columns:
            for i, (value, sub) in enumerate(reference.groupby(group, sort=True)):
                curve(sub, color=colors.get(value, "k"), label="reference" if i == 0 else "_nolegend_", **ref_kw)
        else:
            curve(reference, color="k", label="reference", **ref_kw)
    ax.set_xlabel(label_of(x))
    ax.set_ylabel(label_of(y))
    ax.grid(alpha=0.3)
    if group is not None or reference is not None:
        ax.legend(fontsize=8)
    return ax


# --- heat map ---------------------------------------------------------------------------------


def relerr_heatmap(df: pd.DataFrame, row: str, col: str, value: str = MEAN_COLUMN, *, ax=None,
                   percent: bool = True, annotate: bool = True, cmap="viridis"):
    """Heat map of ``value`` on the (``row``, ``col``) grid, with a colour bar and cell labels.

    Typical use: ``relerr_heatmap(summary, "shape", "butt_mass_kg")`` on the output of
    :func:`mjxleg.studies.buttock_analysis.relative_errors`.  Rows and columns are sorted; cells absent from ``df``
    or with a NaN value are drawn grey and annotated "n/a".

    Args:
        df: one row per (``row``, ``col``) cell; a repeated cell raises (no silent averaging).
        row: column whose values label the heat map's rows (y axis), e.g. ``"shape"``.
        col: column whose values label its columns (x axis), e.g. ``"butt_mass_kg"``.
        value: column coloured, e.g. ``"mean_relerr"`` (a fraction).
        ax: Axes to draw on; None opens a new figure.
        percent: show ``value`` x 100 (fractions as %).
        annotate: write each cell's value in it (one decimal in %, else 3 significant digits).
        cmap: matplotlib colormap or its name.

    Returns:
        The Axes drawn on (the image is ``ax.images[0]``).
    """
    _check_frame(df)
    _check_columns(df, row=row, col=col, value=value)
    if row == col:
        raise ParamError(f"row and col must be different columns, got {row!r} for both")
    _check_keys(df, {"row": row, "col": col})
    _check_no_duplicates(df, {"row": row, "col": col})
    _column(df, value, "value", finite=False)
    cm = _cmap(cmap)

    table = df.pivot(index=row, columns=col, values=value).sort_index(axis=0).sort_index(axis=1)
    data = table.to_numpy(dtype=float) * (100.0 if percent else 1.0)
    masked = np.ma.masked_invalid(data)
    ax = _axes(ax, figsize=(max(4.0, 0.9 * data.shape[1] + 2.0), max(3.0, 0.6 * data.shape[0] + 1.5)))
    im = ax.imshow(masked, cmap=cm, aspect="auto", interpolation="nearest")
    ax.set_xticks(range(data.shape[1]), labels=[_fmt(v) for v in table.columns])
    ax.set_yticks(range(data.shape[0]), labels=[_fmt(v) for v in table.index])
    ax.set_xlabel(label_of(col))
    ax.set_ylabel(label_of(row))
    name, unit = _quantity(value)
    unit = "%" if percent else ("-" if _is_relerr(value) else unit)
    ax.figure.colorbar(im, ax=ax, label=f"{name} [{unit}]" if unit else name)
    if annotate:
        for i in range(data.shape[0]):
            for j in range(data.shape[1]):
                v = data[i, j]
                if not math.isfinite(v):
                    ax.text(j, i, "n/a", ha="center", va="center", fontsize=8, color="k")
                    continue
                r, g, b, _ = cm(im.norm(v))
                color = "k" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "w"
                ax.text(j, i, f"{v:.1f}" if percent else f"{v:.3g}", ha="center", va="center", fontsize=8,
                        color=color)
    return ax


# --- risk map ---------------------------------------------------------------------------------


def risk_map(df: pd.DataFrame, x: str, y: str, value: str, *, threshold: float | None = None, ax=None,
             cmap="RdYlGn_r", higher_is_worse: bool = True):
    """2-D map of a criterion over two design parameters, e.g. bumper × BLE height coloured by
    ``tibia_up_moment_Nm``.

    When the (``x``, ``y``) rows form a full grid the map is a ``pcolormesh`` of the pivot (one
    cell per row); otherwise the scattered points are triangulated and filled with
    ``tricontourf`` (needs at least 3 non-collinear points with a finite value).  Rows whose
    ``value`` is NaN (failed variants) are not dropped silently: grid cells are masked (grey,
    hatched), scattered points are marked with grey crosses, and their number appears in the
    title, e.g. ``"(2 failed)"``.  Relative-error columns are shown in %.

    Args:
        df: one row per variant; each (``x``, ``y``) pair at most once.
        x: column on the x axis, e.g. ``"bumper_height_mm"``.
        y: column on the y axis, e.g. ``"ble_height_mm"``.
        value: column coloured, e.g. ``"tibia_up_moment_Nm"``.
        threshold: optional limit, in the units of the ``value`` column (a fraction for relative
            errors): its contour is drawn black and labelled, and the threshold is written in the
            colour-bar label and the title.
        ax: Axes to draw on; None opens a new figure.
        cmap: matplotlib colormap or its name; the default runs green (low) to red (high).
        higher_is_worse: True when high values are bad; False reverses ``cmap`` so that the
            bad end keeps the same colour.

    Returns:
        The Axes drawn on.  The threshold contour, when drawn, is the ``ContourSet`` in
        ``ax.collections`` whose gid is ``"threshold"``.
    """
    _check_frame(df)
    _check_columns(df, x=x, y=y, value=value)
    if x == y:
        raise ParamError(f"x and y must be different columns, got {x!r} for both")
    xs = _column(df, x, "x", finite=True)
    ys = _column(df, y, "y", finite=True)
    f = _display_factor(value)
    zs = _column(df, value, "value", finite=False) * f
    _check_no_duplicates(df, {"x": x, "y": y})
    if threshold is not None and not (isinstance(threshold, (int, float, np.number)) and math.isfinite(threshold)):
        raise ParamError(f"threshold must be a finite number or None, got {threshold!r}")
    level = None if threshold is None else float(threshold) * f
    failed = ~np.isfinite(zs)
    n_failed = int(failed.sum())
    if n_failed == len(zs):
        raise ParamError(f"value: column {value!r} has no finite value ({len(zs)} rows, all failed); nothing to map")
    cm = _cmap(cmap, reverse=not higher_is_worse)

    ux, uy = np.unique(xs), np.unique(ys)
    grid = len(ux) >= 2 and len(uy) >= 2 and len(df) == len(ux) * len(uy)
    if not grid:
        ok = ~failed
        pts = np.column_stack([xs[ok], ys[ok]])
        sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False) if len(pts) >= 3 else np.zeros(2)
        if len(pts) < 3 or sv[1] <= 1e-9 * max(sv[0], np.finfo(float).tiny):
            raise ParamError(f"x={x!r}, y={y!r}: the rows are not a full grid and have {len(pts)} point(s) with a "
                             "finite value" + (", all collinear" if len(pts) >= 3 else "")
                             + "; scattered rows need at least 3 non-collinear points")

    ax = _axes(ax)
    finite = zs[~failed]
    vmin, vmax = float(finite.min()), float(finite.max())
    if vmin == vmax:
        vmin, vmax = vmin - 0.5 * max(abs(vmin), 1.0), vmax + 0.5 * max(abs(vmax), 1.0)
    contour = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "No contour levels were found" (threshold off range)
        if grid:
            table = pd.DataFrame({"x": xs, "y": ys, "z": zs}).pivot(index="y", columns="x", values="z")
            table = table.sort_index(axis=0).sort_index(axis=1)
            gx = table.columns.to_numpy(dtype=float)
            gy = table.index.to_numpy(dtype=float)
            Z = np.ma.masked_invalid(table.to_numpy(dtype=float))
            mappable = ax.pcolormesh(gx, gy, Z, cmap=cm, vmin=vmin, vmax=vmax, shading="nearest")
            if n_failed:
                ex, ey = _edges(gx), _edges(gy)
                from matplotlib.patches import Rectangle

                for i, j in zip(*np.nonzero(np.ma.getmaskarray(Z))):
                    ax.add_patch(Rectangle((ex[j], ey[i]), ex[j + 1] - ex[j], ey[i + 1] - ey[i], fill=False,
                                           hatch="///", edgecolor="0.35", lw=0.0))
            if level is not None:
                contour = ax.contour(gx, gy, Z, levels=[level], colors="k", linewidths=1.5)
        else:
            from matplotlib.ticker import MaxNLocator
            from matplotlib.tri import Triangulation

            ok = ~failed
            tri = Triangulation(xs[ok], ys[ok])
            levels = MaxNLocator(12).tick_values(vmin, vmax)
            mappable = ax.tricontourf(tri, zs[ok], levels=levels, cmap=cm, extend="neither")
            ax.plot(xs[ok], ys[ok], ".", color="k", ms=2, alpha=0.5, zorder=3)
            if n_failed:
                ax.plot(xs[failed], ys[failed], "x", color="0.35", ms=7, mew=1.5, ls="none",
                        zorder=4, clip_on=False, label=f"failed ({n_failed})")
                ax.legend(fontsize=8, loc="best")
            if level is not None:
                contour = ax.tricontour(tri, zs[ok], levels=[level], colors="k", linewidths=1.5)
    name, unit = _quantity(value)
    thr = "" if level is None else f"threshold {level:g}" + (f" {unit}" if unit else "")
    cbar = ax.figure.colorbar(mappable, ax=ax, label=label_of(value) + (f" ({thr})" if thr else ""))
    if contour is not None:
        contour.set_gid("threshold")
        if len(contour.get_paths()) and any(len(p.vertices) for p in contour.get_paths()):
            ax.clabel(contour, fmt=lambda v: f"{v:g}", fontsize=8)
        if vmin <= level <= vmax:
            cbar.ax.axhline(level, color="k", lw=1.5)
    ax.set_xlabel(label_of(x))
    ax.set_ylabel(label_of(y))
    title = name + (f", {thr}" if thr else "") + (f" ({n_failed} failed)" if n_failed else "")
    ax.set_title(title)
    return ax


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted cell centres (midpoints inside, half a step outside)."""
    mid = 0.5 * (centres[:-1] + centres[1:])
    return np.concatenate([[centres[0] - (mid[0] - centres[0])], mid, [centres[-1] + (centres[-1] - mid[-1])]])
