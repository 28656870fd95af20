"""``cosim plot``: one axis per unit (the ports' units), readable scales, legends or colour bars, one-line errors."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest
from hypothesis import given, strategies as st

from components.errors import CosimError
from cosim.cli.main import main
from cosim.cli.plot import LEGEND_MAX, axes_plan, csv_figure, select_columns, units_from_catalogue
from cosim.util.display import PREFIXABLE, display_scale

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HEADER = ["thermal.T_mean[1]", "thermal.T_mean[2]", "attitude.euler[1]", "attitude.euler[2]", "attitude.euler[3]",
          "attitude.w[1]", "controller.Tc[1]", "controller.Tc[2]", "pump.flow"]


@given(st.floats(min_value=1e-12, max_value=0.999999), st.sampled_from(sorted(PREFIXABLE) + ["1", "-", "kg.m2", ""]))
def test_display_scale_puts_the_largest_value_in_1_to_1000(largest, unit):
    factor, label = display_scale(largest, unit)
    e = round(math.log10(factor))
    assert factor == 10.0 ** e and e % 3 == 0 and 0 <= e <= 12   # a power of ten, by thousands
    assert 1 <= largest * factor * (1 + 1e-12) and largest * factor < 1000
    if e and unit in PREFIXABLE:
        assert label == {3: "m", 6: "µ", 9: "n", 12: "p"}[e] + unit
    elif e:
        assert label.startswith(f"×1e-{e}")


@pytest.mark.parametrize("largest", [0.0, 1.0, 330.0, math.inf, math.nan])
def test_display_scale_leaves_large_zero_and_non_finite_values(largest):
    assert display_scale(largest, "K") == (1.0, "K")


def test_a_port_names_all_its_elements_and_a_column_itself():
    assert select_columns(HEADER, ["attitude.euler", "controller.Tc[2]"]) == \
        ["attitude.euler[1]", "attitude.euler[2]", "attitude.euler[3]", "controller.Tc[2]"]


def test_a_missing_column_is_one_line_with_the_closest_port():
    with pytest.raises(CosimError) as exc:
        select_columns(HEADER, ["attitude.eulr"], "r.csv")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("plot: no column attitude.eulr in r.csv (did you mean attitude.euler")
    assert "its ports are: thermal.T_mean, attitude.euler, attitude.w, controller.Tc, pump.flow" in msg


def test_units_come_from_the_catalogue_models_holding_the_ports():
    units = units_from_catalogue(HEADER)
    assert units["thermal.T_mean"] == "K" and units["attitude.euler"] == "rad" and units["attitude.w"] == "rad/s"
    assert units["controller.Tc"] == "N.m"  # both controllers have Tc, in N.m
    assert "pump.flow" not in units         # no registered model has it: unknown


def test_one_axis_per_unit_in_the_order_asked():
    cols = ["attitude.euler[1]", "controller.Tc[1]", "attitude.w[1]", "attitude.euler[2]", "pump.flow"]
    plan = axes_plan(cols, {"attitude.euler": "rad", "attitude.w": "rad/s", "controller.Tc": "N.m"})
    assert plan == {"rad": [0, 3], "N.m": [1], "rad/s": [2], "?pump.flow": [4]}
    # two ports of one unit share an axis
    assert axes_plan(["a.x", "b.y"], {"a.x": "m", "b.y": "m"}) == {"m": [0, 1]}


def _table(tmp_path, n_beams=64):
    t = np.linspace(0.0, 2.0, 21)
    cols = {f"thermal.T_mean[{i}]": 330.0 + 1e-3 * i * t for i in range(1, n_beams + 1)}
    cols.update({f"attitude.euler[{i}]": 2e-9 * i * np.sin(t) for i in (1, 2, 3)})
    cols.update({f"controller.Tc[{i}]": 3e-6 * i * t for i in (1, 2, 3)})
    cols["pump.flow"] = 0.5 * t
    path = tmp_path / "r.csv"
    path.write_text(",".join(["time", *cols]) + "\n" + "\n".join(
        ",".join(repr(float(x)) for x in row) for row in np.column_stack([t, *cols.values()])) + "\n")
    return path


def test_the_figure_has_units_on_each_axis_legends_and_a_colour_bar(tmp_path):
    fig = csv_figure(_table(tmp_path), ["attitude.euler", "controller.Tc[2]", "thermal.T_mean", "pump.flow"])
    try:
        plots = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        assert [ax.get_ylabel() for ax in plots] == \
            ["attitude.euler\n(nrad)", "controller.Tc\n(µN.m)", "thermal.T_mean\n(K)", "pump.flow\n(unit unknown)"]
        # the Euler angles drawn in nrad: the values times 1e9 (the largest, 6e-9 sin(1.6) rad, reads 6.0)
        t = np.linspace(0.0, 2.0, 21)
        np.testing.assert_allclose(plots[0].get_lines()[2].get_ydata(), 6e-9 * np.sin(t) * 1e9, rtol=1e-12)
        assert [t.get_text() for t in plots[0].get_legend().get_texts()] == \
            ["attitude.euler[1]", "attitude.euler[2]", "attitude.euler[3]"]
        assert plots[2].get_legend() is None and len(plots[2].get_lines()) == 64  # a colour bar instead
        bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
        assert len(bars) == 1 and bars[0].get_ylabel() == "thermal.T_mean element"
        assert plots[-1].get_xlabel() == "time (s)" and plots[-1].get_xlim() == (0.0, 2.0)
    finally:
        plt.close(fig)


def test_a_small_port_gets_a_legend_up_to_the_limit(tmp_path):
    fig = csv_figure(_table(tmp_path, n_beams=LEGEND_MAX), ["thermal.T_mean"])
    try:
        assert len(fig.axes[0].get_legend().get_texts()) == LEGEND_MAX
    finally:
        plt.close(fig)


def test_cli_plot_and_its_one_line_errors(tmp_path, capsys):
    csv = _table(tmp_path)
    assert main(["plot", str(csv), "attitude.euler", "controller.Tc[2]", "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    assert main(["plot", str(csv), "attitude.eulr"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no column attitude.eulr" in err and "did you mean attitude.euler" in err
