"""mjxleg.viz.plots on hand-made DataFrames (no simulation): what each helper draws, and its errors."""

import ast
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PolyCollection, QuadMesh  # noqa: E402
from matplotlib.contour import ContourSet  # noqa: E402

from mjxleg.errors import ParamError  # noqa: E402
from mjxleg.viz import plots  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _threshold_contour(ax):
    found = [c for c in ax.collections if isinstance(c, ContourSet) and c.get_gid() == "threshold"]
    assert len(found) == 1
    return found[0]


def _contour_vertices(cs):
    v = np.concatenate([p.vertices for p in cs.get_paths() if len(p.vertices)])
    assert len(v) >= 2
    return v


# --- labels ---------------------------------------------------------------------------------


@pytest.mark.parametrize("column, label", [
    ("butt_mass_kg", "butt mass [kg]"),
    ("femur_mid_moment_Nm", "femur mid moment [N m]"),
    ("bumper_height_mm", "bumper height [mm]"),
    ("knee_bending_deg", "knee bending [deg]"),
    ("tibia_acc_g", "tibia acc [g]"),
    ("bumper_force_kN", "bumper force [kN]"),
    ("peak_force_N", "peak force [N]"),
    ("mcl_rupture_ms", "mcl rupture [ms]"),
    ("calib_wall_s", "calib wall [s]"),
    ("offset_m", "offset [m]"),
    ("mcl_strain_pct", "mcl strain [%]"),
    ("speed_kmh", "speed [km/h]"),
    ("mean_relerr", "mean relative error [%]"),
    ("relerr_femur_mid_moment_Nm", "femur mid moment relative error [%]"),
    ("shape", "shape"),
    ("bumper_stiffness_scale", "bumper stiffness scale"),
])
def test_label_of_maps_unit_suffixes_to_bracketed_units(column, label):
    assert plots.label_of(column) == label


def test_module_imports_no_jax():
    tree = ast.parse(Path(plots.__file__).read_text())
    names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert "jax" not in names and "mujoco" not in names


# --- time_history ---------------------------------------------------------------------------


def test_time_history_scales_values_and_shows_time_in_ms():
    t = np.linspace(0.0, 0.02, 21)
    y = 1000.0 * np.sin(100 * t)
    ax = plots.time_history(t, y, scale=1e-3, ylabel="force [kN]", label="bumper", color="r")
    (line,) = ax.lines
    np.testing.assert_allclose(line.get_xdata(), t * 1e3)
    np.testing.assert_allclose(line.get_ydata(), y * 1e-3)
    assert ax.get_xlabel() == "time [ms]" and ax.get_ylabel() == "force [kN]"
    assert line.get_label() == "bumper" and line.get_color() == "r"


def test_time_history_seconds_axis_and_one_line_per_column_of_2d_y():
    t = np.linspace(0.0, 0.01, 11)
    y = np.column_stack([t, 2 * t, 3 * t])
    ax = plots.time_history(t, y, time_unit="s", label=["a", "b", "c"])
    assert [ln.get_label() for ln in ax.lines] == ["a", "b", "c"]
    np.testing.assert_allclose(ax.lines[2].get_ydata(), 3 * t)
    np.testing.assert_allclose(ax.lines[0].get_xdata(), t)
    assert ax.get_xlabel() == "time [s]"


@pytest.mark.parametrize("form", ["tuple", "frame"])
def test_time_history_corridor_polygon_spans_lower_and_upper_bounds(form):
    t = np.linspace(0.0, 0.02, 11)
    tc = np.linspace(0.0, 0.02, 5)
    lo = np.array([0.0, 100.0, 300.0, 200.0, 50.0])
    hi = lo + np.array([50.0, 80.0, 120.0, 90.0, 60.0])
    corridor = (tc, lo, hi) if form == "tuple" else pd.DataFrame({"time_s": tc, "lower": lo, "upper": hi})
    ax = plots.time_history(t, 10 * t, corridor=corridor, scale=1e-3)
    (band,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert band.get_label() == "corridor"
    verts = np.concatenate([p.vertices for p in band.get_paths()])
    for ti, l, h in zip(tc * 1e3, lo * 1e-3, hi * 1e-3):
        at = verts[np.isclose(verts[:, 0], ti)]
        assert np.isclose(at[:, 1].min(), l) and np.isclose(at[:, 1].max(), h)
    assert np.isclose(verts[:, 1].min(), lo.min() * 1e-3) and np.isclose(verts[:, 1].max(), hi.max() * 1e-3)
    assert "corridor" in [txt.get_text() for txt in ax.get_legend().get_texts()]


def test_time_history_draws_on_given_axes():
    fig, ax = plt.subplots()
    assert plots.time_history([0.0, 0.001], [1.0, 2.0], ax=ax) is ax and len(ax.lines) == 1


@pytest.mark.parametrize("kwargs, words", [
    (dict(t=np.zeros(5), y=np.zeros(4)), ["t", "y", "5", "4"]),
    (dict(t=np.zeros(3), y=np.zeros(3), corridor=([0, 1, 2], [0, 2, 1], [1, 1, 1])), ["corridor", "lo", "hi"]),
    (dict(t=np.zeros(3), y=np.zeros(3), corridor=([0, 1, 2], [0, 0], [1, 1, 1])), ["corridor", "lengths"]),
    (dict(t=np.zeros(3), y=np.zeros(3), corridor=pd.DataFrame({"time_s": [0, 1], "lo": [0, 0]})),
     ["corridor", "lower", "upper"]),
    (dict(t=np.zeros(3), y=np.zeros(3), corridor=5.0), ["corridor"]),
    (dict(t=np.zeros(3), y=np.zeros(3), time_unit="min"), ["time_unit", "ms"]),
    (dict(t=np.zeros(3), y=np.zeros((3, 2)), label=["a"]), ["label"]),
])
def test_time_history_bad_input_raises_param_error_naming_the_argument(kwargs, words):
    with pytest.raises(ParamError) as e:
        plots.time_history(**kwargs)
    for w in words:
        assert w in str(e.value)


# --- peak_vs_param --------------------------------------------------------------------------


def _sweep():
    rng = np.random.default_rng(0)
    rows = [{"shape": s, "butt_mass_kg": m, "femur_mid_moment_Nm": 100.0 * k + 10.0 * m}
            for k, s in enumerate(["shape2", "shape1", "shape3"]) for m in (3.0, 0.0, 2.0, 1.0)]
    return pd.DataFrame(rows).sample(frac=1.0, random_state=int(rng.integers(100))).reset_index(drop=True)


def test_peak_vs_param_one_sorted_line_per_group_with_unit_labels():
    df = _sweep()
    ax = plots.peak_vs_param(df, "butt_mass_kg", "femur_mid_moment_Nm", group="shape")
    assert len(ax.lines) == df["shape"].nunique() == 3
    assert [ln.get_label() for ln in ax.lines] == ["shape=shape1", "shape=shape2", "shape=shape3"]
    for ln in ax.lines:
        xd = np.asarray(ln.get_xdata())
        assert np.all(np.diff(xd) > 0)
        shape = ln.get_label().split("=")[1]
        expected = df[df["shape"] == shape].sort_values("butt_mass_kg")["femur_mid_moment_Nm"]
        np.testing.assert_allclose(ln.get_ydata(), expected)
    assert ax.get_xlabel() == "butt mass [kg]" and ax.get_ylabel() == "femur mid moment [N m]"


def test_peak_vs_param_reference_is_dashed_open_markers_and_relerr_in_percent():
    df = pd.DataFrame({"butt_mass_kg": [2.0, 0.0, 1.0], "mean_relerr": [0.1, 0.3, 0.2]})
    ref = pd.DataFrame({"butt_mass_kg": [1.0, 0.0], "mean_relerr": [0.25, 0.35]})
    ax = plots.peak_vs_param(df, "butt_mass_kg", "mean_relerr", reference=ref)
    main, refl = ax.lines
    np.testing.assert_allclose(main.get_ydata(), [30.0, 20.0, 10.0])
    np.testing.assert_allclose(refl.get_xdata(), [0.0, 1.0])
    np.testing.assert_allclose(refl.get_ydata(), [35.0, 25.0])
    assert refl.get_linestyle() == "--" and refl.get_markerfacecolor() == "none"
    assert refl.get_label() == "reference" and ax.get_ylabel() == "mean relative error [%]"


def test_peak_vs_param_grouped_reference_takes_the_group_colour_and_one_legend_entry():
    df = _sweep()
    ref = df[df["shape"] != "shape3"].assign(femur_mid_moment_Nm=lambda d: d["femur_mid_moment_Nm"] + 5)
    ax = plots.peak_vs_param(df, "butt_mass_kg", "femur_mid_moment_Nm", group="shape", reference=ref)
    assert len(ax.lines) == 5
    assert ax.lines[3].get_color() == ax.lines[0].get_color() and ax.lines[4].get_color() == ax.lines[1].get_color()
    assert [t.get_text() for t in ax.get_legend().get_texts()].count("reference") == 1


@pytest.mark.parametrize("kwargs, words", [
    (dict(x="mass", y="femur_mid_moment_Nm"), ["x", "'mass'", "columns:", "butt_mass_kg"]),
    (dict(x="butt_mass_kg", y="femur_mid_moment_Nm", group="frontend"), ["group", "'frontend'"]),
    (dict(x="butt_mass_kg", y="femur_mid_moment_Nm", reference=pd.DataFrame({"butt_mass_kg": [0.0]})),
     ["reference", "'femur_mid_moment_Nm'"]),
])
def test_peak_vs_param_missing_column_raises_param_error_naming_it(kwargs, words):
    with pytest.raises(ParamError) as e:
        plots.peak_vs_param(_sweep(), **kwargs)
    for w in words:
        assert w in str(e.value)


# --- relerr_heatmap -------------------------------------------------------------------------


def _summary():
    shapes, masses = ["shape2", "shape1"], [2.0, 0.0, 1.0]
    return pd.DataFrame([{"shape": s, "butt_mass_kg": m, "mean_relerr": 0.05 * (i + 1) + 0.01 * m}
                         for i, s in enumerate(shapes) for m in masses])


def test_relerr_heatmap_image_equals_hand_pivot_in_percent_with_annotations():
    df = _summary()
    ax = plots.relerr_heatmap(df, "shape", "butt_mass_kg")
    hand = np.array([[df[(df["shape"] == s) & (df["butt_mass_kg"] == m)]["mean_relerr"].item()
                      for m in (0.0, 1.0, 2.0)] for s in ("shape1", "shape2")])
    np.testing.assert_allclose(np.ma.getdata(ax.images[0].get_array()), 100 * hand)
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "1", "2"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["shape1", "shape2"]
    texts = {(round(t.get_position()[1]), round(t.get_position()[0])): t.get_text() for t in ax.texts}
    assert texts == {(i, j): f"{100 * hand[i, j]:.1f}" for i in range(2) for j in range(3)}
    assert ax.get_xlabel() == "butt mass [kg]" and ax.get_ylabel() == "shape"
    assert ax.figure.axes[-1].get_ylabel() == "mean relative error [%]"  # colour bar


def test_relerr_heatmap_fraction_mode_and_missing_cells_shown_as_na():
    df = _summary().iloc[1:]  # one cell missing
    ax = plots.relerr_heatmap(df, "shape", "butt_mass_kg", percent=False)
    arr = ax.images[0].get_array()
    assert np.ma.getmaskarray(arr).sum() == 1 and np.isclose(arr.max(), df["mean_relerr"].max())
    assert sorted(t.get_text() for t in ax.texts).count("n/a") == 1


def test_relerr_heatmap_without_annotations_writes_no_text():
    assert len(plots.relerr_heatmap(_summary(), "shape", "butt_mass_kg", annotate=False).texts) == 0


def test_relerr_heatmap_duplicate_cells_raise_instead_of_averaging():
    df = pd.concat([_summary(), _summary().iloc[:1]])
    with pytest.raises(ParamError) as e:
        plots.relerr_heatmap(df, "shape", "butt_mass_kg")
    msg = str(e.value)
    assert "row='shape'" in msg and "col='butt_mass_kg'" in msg and "2 times" in msg


def test_relerr_heatmap_missing_value_column_raises_naming_it():
    with pytest.raises(ParamError, match="value: column 'relerr_x' not in the DataFrame"):
        plots.relerr_heatmap(_summary(), "shape", "butt_mass_kg", value="relerr_x")


# --- risk_map -------------------------------------------------------------------------------


def _grid(fn, xs=(400.0, 450.0, 520.0, 600.0), ys=(700.0, 760.0, 800.0)):
    X, Y = np.meshgrid(xs, ys)
    return pd.DataFrame({"bumper_height_mm": X.ravel(), "ble_height_mm": Y.ravel(),
                         "tibia_up_moment_Nm": fn(X.ravel(), Y.ravel())})


def test_risk_map_grid_uses_pcolormesh_and_threshold_contour_lies_on_level():
    df = _grid(lambda x, y: x + y)
    t = 1250.0
    ax = plots.risk_map(df, "bumper_height_mm", "ble_height_mm", "tibia_up_moment_Nm", threshold=t)
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert np.ma.getdata(mesh.get_array()).size == len(df)
    cs = _threshold_contour(ax)
    assert list(cs.levels) == [t] and not cs.filled
    v = _contour_vertices(cs)
    np.testing.assert_allclose(v[:, 0] + v[:, 1], t, rtol=1e-6)
    assert "threshold 1250 N m" in ax.figure.axes[-1].get_ylabel()
    assert "threshold 1250" in ax.get_title()
    assert ax.get_xlabel() == "bumper height [mm]" and ax.get_ylabel() == "ble height [mm]"


def test_risk_map_counts_failed_variants_in_title_and_masks_them():
    df = _grid(lambda x, y: x + y)
    df.loc[[1, 6], "tibia_up_moment_Nm"] = np.nan
    ax = plots.risk_map(df, "bumper_height_mm", "ble_height_mm", "tibia_up_moment_Nm")
    assert "(2 failed)" in ax.get_title()
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert np.ma.getmaskarray(mesh.get_array()).sum() == 2
    assert sum(p.get_hatch() == "///" for p in ax.patches) == 2


def test_risk_map_scattered_rows_use_tricontourf_and_exact_threshold_on_linear_field():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(400, 600, 25), rng.uniform(700, 800, 25)
    df = pd.DataFrame({"bumper_height_mm": x, "ble_height_mm": y, "tibia_up_moment_Nm": x + y})
    df.loc[3, "tibia_up_moment_Nm"] = np.nan
    t = 1250.0
    ax = plots.risk_map(df, "bumper_height_mm", "ble_height_mm", "tibia_up_moment_Nm", threshold=t)
    assert any(isinstance(c, ContourSet) and c.filled for c in ax.collections)
    assert not any(isinstance(c, QuadMesh) for c in ax.collections)
    v = _contour_vertices(_threshold_contour(ax))
    np.testing.assert_allclose(v[:, 0] + v[:, 1], t, rtol=1e-6)
    assert "(1 failed)" in ax.get_title()
    crosses = [ln for ln in ax.lines if ln.get_marker() == "x"]
    assert len(crosses) == 1 and np.allclose(crosses[0].get_xdata(), [x[3]])


def test_risk_map_relerr_value_shown_in_percent_and_threshold_scaled():
    df = _grid(lambda x, y: (x + y) / 10000.0).rename(columns={"tibia_up_moment_Nm": "mean_relerr"})
    ax = plots.risk_map(df, "bumper_height_mm", "ble_height_mm", "mean_relerr", threshold=0.125)
    v = _contour_vertices(_threshold_contour(ax))
    np.testing.assert_allclose(v[:, 0] + v[:, 1], 1250.0, rtol=1e-6)
    assert "threshold 12.5 %" in ax.get_title()


def test_risk_map_higher_is_worse_false_reverses_the_colormap():
    df = _grid(lambda x, y: x + y)
    worse_high = plots.risk_map(df, "bumper_height_mm", "ble_height_mm", "tibia_up_moment_Nm")
    worse_low = plots.risk_map(df, "bumper_height_mm", "ble_height_mm", "tibia_up_moment_Nm", higher_is_worse=False)
    a = [c for c in worse_high.collections if isinstance(c, QuadMesh)][0].cmap
    b = [c for c in worse_low.collections if isinstance(c, QuadMesh)][0].cmap
    np.testing.assert_allclose(a(0.0), b(1.0))
    np.testing.assert_allclose(a(1.0), b(0.0))


@pytest.mark.parametrize("df, words", [
    (pd.DataFrame({"a": [0.0, 1.0], "b": [0.0, 1.0], "z": [1.0, 2.0]}), ["x='a'", "y='b'", "3 non-collinear"]),
    (pd.DataFrame({"a": [0.0, 1.0, 2.0, 3.0], "b": [0.0, 1.0, 2.0, 3.0], "z": [1.0, 2.0, 3.0, 4.0]}),
     ["x='a'", "collinear"]),
    (pd.DataFrame({"a": [0.0, 1.0, 0.0, 1.0], "b": [0.0, 0.0, 1.0, 1.0], "z": [np.nan] * 4}), ["value", "'z'"]),
    (pd.DataFrame({"a": [0.0, 0.0, 1.0], "b": [0.0, 0.0, 1.0], "z": [1.0, 2.0, 3.0]}), ["x='a'", "y='b'", "2 times"]),
    (pd.DataFrame({"a": [0.0, np.nan, 1.0], "b": [0.0, 1.0, 1.0], "z": [1.0, 2.0, 3.0]}), ["x", "'a'", "finite"]),
    (pd.DataFrame({"a": [0.0, 1.0, 1.0]}), ["y", "'b'", "columns: a"]),
])
def test_risk_map_bad_input_raises_param_error_naming_the_field(df, words):
    with pytest.raises(ParamError) as e:
        plots.risk_map(df, "a", "b", "z")
    for w in words:
        assert w in str(e.value)


# --- save -----------------------------------------------------------------------------------


def test_save_writes_png_closes_figure_and_returns_path(tmp_path):
    ax = plots.peak_vs_param(_sweep(), "butt_mass_kg", "femur_mid_moment_Nm", group="shape")
    num = ax.figure.number
    out = plots.save(ax, tmp_path / "sub" / "peak.png", dpi=50)
    assert out == tmp_path / "sub" / "peak.png" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(num)
    with pytest.raises(ParamError, match="fig_or_ax"):
        plots.save("not a figure", tmp_path / "x.png")
