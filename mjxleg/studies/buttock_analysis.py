"""Buttock-mass study, analysis side: relative errors, optimal masses, a mass-vs-BLEH law, plots.

Seed 004 (Ma et al. 2020, Acta Bioeng Biomech 22(3)) compares peak injury metrics of an isolated
lower limb carrying a buttock mass of 0-7 kg with those of a full-body pedestrian, by the absolute
relative error of Eq. (1)::

    e = |Peak_isolated - Peak_full| / |Peak_full|          (x 100 % in the seed)

and calls a mass optimal for a front-end when the errors of the injury parameters are "within 20%"
(Sec. 4.2, Fig. 14).  This module holds only that arithmetic (numpy / pandas / matplotlib; no jax),
so it applies equally to our sweeps and to the seed's own Tables A1/A2.

Conventions: relative errors are *fractions* (0.2 = 20 %) in ``relerr_<metric>`` columns; masses
are kg and BLE heights mm at the edges (column and argument names say so); the fitted law is SI
inside (BLEH in m).  Percent appears only on plot axes.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from mjxleg import constants
from mjxleg.model import published as _published
from mjxleg.model.published import MEAN_COLUMN, RELERR_PREFIX

# columns of an "optimal" table (plot_optimal_mass): column -> legend label
OPTIMAL_COLUMNS = {
    "grid_optimal_kg": "grid: min mean error",
    "within_tol_kg": "grid: smallest mass, all errors within tolerance",
    "gradient_optimal_kg": "gradient optimum",
}


# --------------------------------------------------------------------------
# Relative errors (seed 004 Eq. (1))
# --------------------------------------------------------------------------
def relative_errors(iso: pd.DataFrame, full: Mapping | pd.Series,
                    metrics: Sequence[str] = _published.SEED004_METRICS) -> pd.DataFrame:
    """``iso`` with seed 004 Eq. (1) relative errors against the full-body reference ``full``.

    Adds ``relerr_<metric> = |iso - full| / |full|`` as a fraction (not %) for every metric of
    ``metrics`` present in both ``iso`` (a column) and ``full`` (a key), and ``mean_relerr``, the
    mean over those columns that are not NaN in the row (NaN where all are NaN).  A NaN metric in
    ``iso`` (a failed variant) gives a NaN relative error and drops out of that row's mean.

    A metric whose full-body reference is 0, NaN or infinite has no defined relative error: it gets
    no column and is excluded from the mean, with a warning.  Every excluded metric is reported in
    ``out.attrs["relerr_excluded"]`` ({metric: reason}); the metrics used are in
    ``out.attrs["relerr_metrics"]``.  ``iso`` holds one front-end (one reference); group by shape
    for several.  Rows are not filtered on ``status``.
    """
    if isinstance(full, pd.DataFrame):
        if len(full) != 1:
            raise ValueError(f"full must be one reference row, got a DataFrame of {len(full)} rows")
        full = full.iloc[0]
    out = iso.copy()
    used, excluded = [], {}
    for m in metrics:
        if m not in iso.columns:
            excluded[m] = "absent from iso"
            continue
        if m not in full:
            excluded[m] = "absent from full"
            continue
        ref = float(full[m])
        if not math.isfinite(ref) or ref == 0.0:
            excluded[m] = f"full-body reference is {ref!r}"
            warnings.warn(f"relative_errors: {m} excluded, its full-body reference is {ref!r}", stacklevel=2)
            continue
        out[RELERR_PREFIX + m] = (iso[m].astype(float) - ref).abs() / abs(ref)
        used.append(m)
    cols = [RELERR_PREFIX + m for m in used]
    err = out[cols].to_numpy(dtype=float) if cols else np.full((len(out), 0), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows -> NaN
        out[MEAN_COLUMN] = np.nanmean(err, axis=1) if cols else np.nan
    out.attrs["relerr_metrics"] = tuple(used)
    out.attrs["relerr_excluded"] = excluded
    return out


def relerr_columns(df: pd.DataFrame) -> list[str]:
    """The ``relerr_<metric>`` columns of ``df`` (not ``mean_relerr``)."""
    return [c for c in df.columns if c.startswith(RELERR_PREFIX)]


def seed004_relative_errors() -> pd.DataFrame:
    """Seed 004's own Eq. (1) errors from Tables A1/A2 (the data of its Figs. 9 and 10).

    One row per shape and buttock mass of the isolated limb: shape, butt_mass_kg, the 10 metrics,
    their ``relerr_*`` columns and ``mean_relerr``.
    """
    t = _published.seed004_tables()
    parts = []
    for _, sub in t.groupby("shape", sort=True):
        full = sub[sub["model"] == "full"]
        iso = sub[sub["model"] == "isolated"].drop(columns="model")
        parts.append(relative_errors(iso, full))
    return pd.concat(parts, ignore_index=True)


# --------------------------------------------------------------------------
# Optimal masses on a grid
# --------------------------------------------------------------------------
def _sorted_by_mass(df: pd.DataFrame, mass_col: str) -> pd.DataFrame:
    if mass_col not in df.columns:
        raise ValueError(f"no column {mass_col!r}")
    if df[mass_col].duplicated().any():
        raise ValueError(f"{mass_col} has repeated values: pass one front-end (shape) at a time")
    return df.sort_values(mass_col, kind="stable")


def grid_optimal(df: pd.DataFrame, mass_col: str = "butt_mass_kg") -> float:
    """The grid mass with the smallest ``mean_relerr`` (output of :func:`relative_errors`).

    Rows with a NaN mean are ignored; NaN when every row is NaN.  On an exact tie the smallest
    mass wins (the lighter impactor is the simpler one); near-ties are not merged.
    """
    if MEAN_COLUMN not in df.columns:
        raise ValueError(f"no {MEAN_COLUMN!r} column: call relative_errors() first")
    d = _sorted_by_mass(df, mass_col)
    mean = d[MEAN_COLUMN].to_numpy(dtype=float)
    if not np.isfinite(mean).any():
        return float("nan")
    return float(d[mass_col].to_numpy(dtype=float)[np.nanargmin(mean)])  # first minimum = smallest mass


def mass_all_within(df: pd.DataFrame, tol: float = _published.SEED004_TOLERANCE,
                    mass_col: str = "butt_mass_kg") -> float:
    """Smallest mass whose every ``relerr_*`` is <= ``tol`` (fraction), NaN if none.

    Seed 004's own criterion (Sec. 4.2: "predicted relative errors of injury parameters within
    20%").  A row with any NaN relative error does not qualify (its error is unknown).
    """
    cols = relerr_columns(df)
    if not cols:
        raise ValueError("no relerr_* columns: call relative_errors() first")
    d = _sorted_by_mass(df, mass_col)
    err = d[cols].to_numpy(dtype=float)
    ok = np.all(np.isfinite(err) & (err <= tol), axis=1)
    return float(d[mass_col].to_numpy(dtype=float)[ok][0]) if ok.any() else float("nan")


def optimal_by_shape(summary: pd.DataFrame, tol: float = _published.SEED004_TOLERANCE,
                     shape_col: str = "shape", mass_col: str = "butt_mass_kg") -> pd.DataFrame:
    """Per shape of ``summary`` (output of :func:`relative_errors`, several shapes stacked):

    shape, bleh_mm (the ``ble_height_mm`` column when present, else ``constants.FRONTENDS``),
    grid_optimal_kg, min_mean_relerr and within_tol_kg (:func:`mass_all_within` at ``tol``).
    """
    rows = []
    for shape, sub in summary.groupby(shape_col, sort=True):
        if "ble_height_mm" in sub.columns:
            bleh = float(sub["ble_height_mm"].iloc[0])
        else:
            bleh = float(constants.FRONTENDS[shape].ble_height) * 1e3
        rows.append({shape_col: shape, "bleh_mm": bleh, "grid_optimal_kg": grid_optimal(sub, mass_col),
                     "min_mean_relerr": float(np.nanmin(sub[MEAN_COLUMN])) if sub[MEAN_COLUMN].notna().any()
                     else float("nan"),
                     "within_tol_kg": mass_all_within(sub, tol, mass_col)})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------
# Law of optimal mass vs BLE height
# --------------------------------------------------------------------------
_N_PARAMS = {"linear": 2, "quadratic": 3, "exponential": 2}


@dataclasses.dataclass(frozen=True)
class MassLaw:
    """Optimal buttock mass [kg] as a function of BLE height h [m] (SI inside).

    ``kind`` and ``coefficients``:

    * linear:      m = c0 + c1 h
    * quadratic:   m = c0 + c1 h + c2 h^2
    * exponential: m = c0 exp(c1 h)

    Call it with BLEH in mm: ``law(bleh_mm) -> mass_kg``.
    """

    kind: str
    coefficients: tuple[float, ...]
    n_points: int
    rms_residual_kg: float

    def mass_kg_at(self, h_m):
        """Mass [kg] at BLE height ``h_m`` [m]."""
        h = np.asarray(h_m, dtype=float)
        c = self.coefficients
        if self.kind == "exponential":
            return c[0] * np.exp(c[1] * h)
        return np.polynomial.polynomial.polyval(h, c)

    def __call__(self, bleh_mm):
        m = self.mass_kg_at(np.asarray(bleh_mm, dtype=float) * 1e-3)
        return float(m) if np.ndim(m) == 0 else m

    @property
    def formula(self) -> str:
        c = self.coefficients
        if self.kind == "linear":
            body = f"{c[0]:.4g} + {c[1]:.4g} h"
        elif self.kind == "quadratic":
            body = f"{c[0]:.4g} + {c[1]:.4g} h + {c[2]:.4g} h^2"
        else:
            body = f"{c[0]:.4g} exp({c[1]:.4g} h)"
        return f"m [kg] = {body}, h = BLEH [m]".replace("+ -", "- ")


def fit_mass_law(bleh_mm, mass_kg, kind: str = "linear") -> MassLaw:
    """Least-squares law of optimal mass [kg] vs BLE height [mm] (:class:`MassLaw`, SI inside).

    ``linear`` and ``quadratic`` are ordinary least squares of a polynomial in h [m];
    ``exponential`` fits ``log m = log c0 + c1 h`` (least squares in log space, which weighs
    relative errors; needs every mass > 0).  Pairs with a NaN on either side (e.g. a shape where no
    mass met the tolerance) are dropped first.  Raises ValueError with fewer distinct BLE heights
    than the law has coefficients (2, 3, 2).  With exactly that many the law interpolates.
    """
    if kind not in _N_PARAMS:
        raise ValueError(f"kind must be one of {sorted(_N_PARAMS)}, got {kind!r}")
    x = np.atleast_1d(np.asarray(bleh_mm, dtype=float))
    y = np.atleast_1d(np.asarray(mass_kg, dtype=float))
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"bleh_mm and mass_kg must be 1-D and of equal length, got {x.shape} and {y.shape}")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep] * 1e-3, y[keep]
    need = _N_PARAMS[kind]
    if np.unique(x).size < need:
        raise ValueError(f"a {kind} law needs at least {need} points at distinct BLE heights, "
                         f"got {np.unique(x).size} (after dropping {int((~keep).sum())} NaN pairs)")
    if kind == "exponential":
        if np.any(y <= 0):
            raise ValueError("an exponential law needs every mass > 0")
        a = np.vander(x, 2, increasing=True)
        (lc0, c1), *_ = np.linalg.lstsq(a, np.log(y), rcond=None)
        coef = (float(np.exp(lc0)), float(c1))
    else:
        a = np.vander(x, need, increasing=True)
        sol, *_ = np.linalg.lstsq(a, y, rcond=None)
        coef = tuple(float(v) for v in sol)
    law = MassLaw(kind=kind, coefficients=coef, n_points=int(x.size), rms_residual_kg=float("nan"))
    rms = float(np.sqrt(np.mean((law.mass_kg_at(x) - y) ** 2)))
    return dataclasses.replace(law, rms_residual_kg=rms)


# --------------------------------------------------------------------------
# Plots
# --------------------------------------------------------------------------
def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(col: str) -> str:
    name = col[len(RELERR_PREFIX):] if col.startswith(RELERR_PREFIX) else col
    return name.rsplit("_", 1)[0].replace("_moment", "").replace("_elongation", "")


def plot_error_vs_mass(summary: pd.DataFrame, path, tol: float = _published.SEED004_TOLERANCE,
                       shape_col: str = "shape", mass_col: str = "butt_mass_kg") -> Path:
    """One panel per shape: per-metric and mean Eq. (1) errors [%] vs buttock mass.

    ``summary``: output of :func:`relative_errors` (shapes stacked; no ``shape`` column = one
    panel).  Draws the ``tol`` line (20 %), marks the grid optimum (star, min mean error) and the
    smallest mass with all errors within ``tol`` (dotted vertical line).  Writes a PNG to ``path``.
    """
    plt = _pyplot()
    path = Path(path)
    groups = list(summary.groupby(shape_col, sort=True)) if shape_col in summary.columns else [("", summary)]
    cols = relerr_columns(summary)
    fig, axes = plt.subplots(1, len(groups), figsize=(5.0 * len(groups), 4.2), squeeze=False, sharey=True)
    for ax, (shape, sub) in zip(axes[0], groups):
        d = sub.sort_values(mass_col)
        mass = d[mass_col].to_numpy(dtype=float)
        for i, c in enumerate(cols):
            ax.plot(mass, 100 * d[c].to_numpy(dtype=float), "-", lw=0.9, alpha=0.75, color=f"C{i % 10}",
                    label=_label(c))
        ax.plot(mass, 100 * d[MEAN_COLUMN].to_numpy(dtype=float), "-o", color="k", lw=2.2, label="mean")
        ax.axhline(100 * tol, color="r", ls="--", lw=1.0, label=f"{100 * tol:g} %")
        best = grid_optimal(d, mass_col)
        if math.isfinite(best):
            y = float(d.loc[d[mass_col] == best, MEAN_COLUMN].iloc[0])
            ax.plot([best], [100 * y], "*", ms=16, color="gold", mec="k", zorder=5,
                    label=f"grid optimum {best:g} kg")
        within = mass_all_within(d, tol, mass_col) if cols else float("nan")
        if math.isfinite(within):
            ax.axvline(within, color="g", ls=":", lw=1.5, label=f"all within {100 * tol:g} %: {within:g} kg")
        ax.set_title(str(shape) or "relative errors")
        ax.set_xlabel("buttock mass [kg]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("|relative error| vs full body [%] (seed 004 Eq. 1)")
    axes[0][-1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_optimal_mass(optimal: pd.DataFrame | None, published: pd.DataFrame | None,
                      law: MassLaw | Sequence[MassLaw] | None, path) -> Path:
    """Optimal buttock mass [kg] vs BLE height [mm]: our points, seed 004 Fig. 14 and the law.

    ``optimal``: a table with ``bleh_mm`` and any of the :data:`OPTIMAL_COLUMNS` (grid optimum,
    smallest mass within tolerance, gradient optimum), e.g. :func:`optimal_by_shape` plus a
    ``gradient_optimal_kg`` column; ``published``: :func:`mjxleg.model.published.seed004_optimal_mass`;
    ``law``: one :class:`MassLaw` or several, drawn over the BLEH range.  Any may be None.
    """
    plt = _pyplot()
    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    xs = []
    markers = {"grid_optimal_kg": "o", "within_tol_kg": "D", "gradient_optimal_kg": "^"}
    if optimal is not None:
        for col, label in OPTIMAL_COLUMNS.items():
            if col in optimal.columns:
                ax.plot(optimal["bleh_mm"], optimal[col], markers[col], ms=8, mfc="none", mew=1.6, label=label)
                xs.append(optimal["bleh_mm"].to_numpy(dtype=float))
    if published is not None:
        ax.plot(published["bleh_mm"], published["optimal_mass_kg"], "ks", ms=8,
                label="seed 004 Fig. 14 (FE)")
        xs.append(published["bleh_mm"].to_numpy(dtype=float))
    laws = [] if law is None else [law] if isinstance(law, MassLaw) else list(law)
    if laws:
        x = np.concatenate(xs) if xs else np.array([600.0, 900.0])
        lo, hi = np.nanmin(x), np.nanmax(x)
        h = np.linspace(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo), 200)
        for fit in laws:
            ax.plot(h, fit(h), "-", lw=1.4, label=f"{fit.kind} fit: {fit.formula}")
    ax.set_xlabel("BLE height [mm]")
    ax.set_ylabel("optimal buttock mass [kg]")
    ax.set_title("Optimal buttock mass vs BLE height")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
