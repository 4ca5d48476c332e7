"""Tests of flexstudy.report.plots on small synthetic tables (no ODE is integrated)."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pandas as pd
import pytest
from matplotlib import colors as mcolors
from matplotlib.figure import Figure

import flexstudy
from flexstudy.report import plots
from flexstudy.models.arms import read_yaml
from flexstudy.errors import ConfigError

from conftest import SINGLE_LINK_FILE, TR_FILE

FACTORS2 = ["kp1", "kd1"]
FACTORS4 = ["kp1", "kp2", "kd1", "kd2"]


# -- synthetic tables ------------------------------------------------------------
def levels_table(factors=FACTORS2, iterations=3):
    rows = []
    for it in range(1, iterations + 1):
        for n, f in enumerate(factors):
            snr = [1.0 * it + n, 3.0 * it, 2.0 * it - n]
            best = int(np.argmax(snr))
            for lv in range(3):
                rows.append({"iteration": it, "factor": f, "level": lv + 1, "value": (lv + 1) * (n + 1.0) / it,
                             "mean_snr": snr[lv], "chosen": lv == best})
    return pd.DataFrame(rows)


def trials_table(factors=FACTORS2, iterations=3, rho_d=0.3):
    rows = []
    for it in range(1, iterations + 1):
        for j in range(9):
            rho = rho_d + (j + 1) * 10.0 ** (-it)
            rec = {"iteration": it, "trial": j + 1}
            rec.update({f: 1.0 + j + n for n, f in enumerate(factors)})
            rec.update(rho_max=rho, snr=-20 * math.log10(abs(rho - rho_d)), liouville_residual=1e-12, steps=256)
            rows.append(rec)
    return pd.DataFrame(rows)


def periodic_table(n=2, period=1.0, points=41):
    t = np.linspace(0.0, period, points)
    w = 2 * np.pi / period
    d = {"t": t}
    for i in range(1, n + 1):
        d[f"y{i}"] = 0.01 * i * np.sin(w * t + i)
    for i in range(1, n + 1):
        d[f"dy{i}"] = 0.01 * i * w * np.cos(w * t + i)
    for i in range(1, n + 1):
        d[f"ddy{i}"] = -0.01 * i * w**2 * np.sin(w * t + i)
    return pd.DataFrame(d)


def inverse_table(actuators=1, period=1.0, points=41, amp=0.02):
    t = np.linspace(0.0, period, points)
    q = np.pi / 2 + np.pi / 2 * np.sin(2 * np.pi * t / period)
    d = {"t": t, "x_E": 0.9 * np.cos(q + amp), "y_E": 0.9 * np.sin(q + amp),
         "x_E_rigid": 0.9 * np.cos(q), "y_E_rigid": 0.9 * np.sin(q)}
    d["d_e"] = np.hypot(d["x_E"] - d["x_E_rigid"], d["y_E"] - d["y_E_rigid"])
    d["w_E"] = amp * np.sin(q)
    for j in range(1, actuators + 1):
        d[f"tau{j}"] = j * np.sin(2 * np.pi * t / period) + amp
    for j in range(1, actuators + 1):
        d[f"tau{j}_rigid"] = j * np.sin(2 * np.pi * t / period)
    return pd.DataFrame(d)


def transient_table(n=3, points=61):
    t = np.linspace(0.0, 3.0, points)
    d = {"t": t}
    for i in range(1, n + 1):
        d[f"y{i}"] = np.exp(-i * t) * np.cos(5 * t)
    for i in range(1, n + 1):
        d[f"dy{i}"] = np.gradient(d[f"y{i}"], t)
    return pd.DataFrame(d)


def map_table():
    kp, kd = np.meshgrid(np.linspace(0.5, 40, 9), np.linspace(0.5, 30, 7), indexing="ij")
    rho = 0.05 + 3.0 / (1.0 + kp) + 0.01 * kd
    return pd.DataFrame({"kp1": kp.ravel(), "kd1": kd.ravel(), "rho_max": rho.ravel()})


SL = plots.arm_labels(flexstudy.load_arm(SINGLE_LINK_FILE))
TR = plots.arm_labels(flexstudy.load_arm(TR_FILE))


def single_link_labels(modes):
    data = read_yaml(SINGLE_LINK_FILE)
    data["modes"] = {"count": modes}
    return plots.arm_labels(flexstudy.arm_from_dict(data))


class ChainLike:
    """A model of a kind the plotting code has never seen: three revolute joints, two modes (duck-typed)."""

    name, kind = "three_joints", "some_new_kind"
    n_actuated = 3
    coordinate_labels = ["Δθ_1", "Δθ_2", "Δθ_3", "q_e1", "q_e2"]
    coordinate_units = ["rad", "rad", "rad", "m", "m"]
    force_names = ["τ_1", "τ_2", "τ_3"]
    force_units = ["N m", "N m", "N m"]
    joint_units = ["rad", "rad", "rad"]


NEW = plots.arm_labels(ChainLike())
CASE = plots.case_label(2 * np.pi, {"kp1": 37.1617, "kd1": 29.241}, multiline=True)


# -- checks ------------------------------------------------------------------------
def panels(fig):
    return [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]


def check_figure(fig):
    """A Figure whose panels have quantity-and-unit labels and which has a legend."""
    assert isinstance(fig, Figure)
    axes = panels(fig)
    assert axes
    for ax in axes:
        xs = [ax] + list(ax.get_shared_x_axes().get_siblings(ax))
        ys = [ax] + list(ax.get_shared_y_axes().get_siblings(ax))
        xlabel = next((a.get_xlabel() for a in xs if a.get_xlabel()), "")
        ylabel = next((a.get_ylabel() for a in ys if a.get_ylabel()), "")
        assert xlabel and ylabel, f"unlabelled axes {ax!r}"
        assert "(" in ylabel and ylabel.rstrip().endswith(")"), f"no unit in {ylabel!r}"
        assert "(" in xlabel and xlabel.rstrip().endswith(")"), f"no unit in {xlabel!r}"
    assert fig.legends or any(ax.get_legend() for ax in fig.axes), "no legend"
    assert fig.get_size_inches()[0] == pytest.approx(7.0)  # fixed width of the style
    return fig


def line_styles(fig):
    out = {}
    for ax in panels(fig):
        for line in ax.get_lines():
            if line.get_label() in (plots.FLEXIBLE["label"], plots.RIGID["label"]):
                out.setdefault(line.get_label(), set()).add(
                    (mcolors.to_hex(line.get_color()), line.get_linestyle()))
    return out


# -- figures -----------------------------------------------------------------------
@pytest.mark.parametrize("factors", [FACTORS2, FACTORS4])
def test_fig_mean_snr(factors):
    fig = check_figure(plots.fig_mean_snr(levels_table(factors), iteration=2, case="Ω = 2π rad/s",
                                          gain_units=TR["gain_units"]))
    assert len(panels(fig)) == len(factors)
    assert "iteration 2" in fig.get_suptitle() and "Ω = 2π rad/s" in fig.get_suptitle()
    starred = [ln for ax in panels(fig) for ln in ax.get_lines() if ln.get_marker() == "*"]
    assert len(starred) == len(factors) and all(len(ln.get_xdata()) == 1 for ln in starred)
    assert list(starred[0].get_xdata()) == [2]  # the level with the largest mean SNR


def test_fig_mean_snr_missing_iteration():
    with pytest.raises(ConfigError, match="no iteration 9"):
        plots.fig_mean_snr(levels_table(), iteration=9)


@pytest.mark.parametrize("layout", ["grid", "overlay"])
def test_fig_periodic_cases(layout):
    cases = {CASE: periodic_table(period=1.0), "Ω = 6π rad/s": periodic_table(period=1 / 3)}
    fig = check_figure(plots.fig_periodic(cases, SL["coord_labels"], SL["coord_units"], title="Fig. 3",
                                          layout=layout))
    assert len(panels(fig)) == (4 if layout == "grid" else 2)
    ylabels = {ax.get_ylabel() for ax in panels(fig)}
    assert r"$y_{1} = \Delta q_{a}$ (rad)" in ylabels


def test_fig_periodic_single_case_puts_case_in_title():
    fig = check_figure(plots.fig_periodic({"Ω = π rad/s": periodic_table(3)}, TR["coord_labels"],
                                          TR["coord_units"], quantity="dy"))
    assert "Ω = π rad/s" in fig.get_suptitle()
    assert {ax.get_ylabel() for ax in panels(fig)} == {r"$\dot{y}_{1}$ (m/s)", r"$\dot{y}_{2}$ (rad/s)",
                                                       r"$\dot{y}_{3}$ (m/s)"}


def test_fig_periodic_many_cases_wrap():
    cases = {f"case {k}": periodic_table() for k in range(4)}
    fig = check_figure(plots.fig_periodic(cases))  # default labels y_i (–)
    assert len(panels(fig)) == 8


def test_fig_periodic_label_count_mismatch():
    with pytest.raises(ConfigError, match="2 of them but 3 label"):
        plots.fig_periodic(periodic_table(2), TR["coord_labels"], TR["coord_units"])


@pytest.mark.parametrize("error", [False, True])
def test_fig_tip_path(error):
    cases = {"Ω = 2π rad/s": inverse_table(amp=0.001), "Ω = 10π rad/s": inverse_table(amp=0.05)}
    fig = check_figure(plots.fig_tip_path(cases, error=error))
    paths = [ax for ax in panels(fig) if ax.get_xlabel().startswith("$x_E$")]
    assert len(paths) == 2
    assert all(ax.get_aspect() == 1.0 for ax in paths)
    styles = line_styles(fig)
    assert styles[plots.FLEXIBLE["label"]] == {(mcolors.to_hex("C0"), "-")}
    assert styles[plots.RIGID["label"]] == {("#000000", "--")}


def test_fig_tip_path_missing_column():
    with pytest.raises(ConfigError, match="y_E_rigid"):
        plots.fig_tip_path({"a": inverse_table().drop(columns="y_E_rigid")})


def test_fig_torque_single_link_cases():
    cases = {"Ω = 6π rad/s": inverse_table(), "Ω = 10π rad/s": inverse_table(amp=0.2)}
    fig = check_figure(plots.fig_torque(cases, SL["force_labels"], SL["force_units"], title="Fig. 5"))
    assert len(panels(fig)) == 2
    assert [ax.get_title() for ax in panels(fig)] == ["(a) Ω = 6π rad/s", "(b) Ω = 10π rad/s"]
    styles = line_styles(fig)
    assert styles[plots.FLEXIBLE["label"]] == {(mcolors.to_hex("C0"), "-")}
    assert styles[plots.RIGID["label"]] == {("#000000", "--")}


def test_fig_torque_tr_actuators():
    gains = {"kp1": 9.0838, "kp2": 0.1057, "kd1": 20.478, "kd2": 0.0026}
    case = plots.case_label(np.pi, gains)
    fig = check_figure(plots.fig_torque({case: inverse_table(2)}, TR["force_labels"], TR["force_units"]))
    assert [ax.get_ylabel() for ax in panels(fig)] == ["$F$ (N)", r"$\tau$ (N·m)"]
    assert case in fig.get_suptitle() and "$k_{d2}$ = 0.0026" in fig.get_suptitle()


@pytest.mark.parametrize("velocities", [False, True])
def test_fig_transient(velocities):
    fig = check_figure(plots.fig_transient({"Ω = π rad/s": transient_table()}, TR["coord_labels"],
                                           TR["coord_units"], velocities=velocities))
    assert len(panels(fig)) == (6 if velocities else 3)


def test_fig_transient_two_cases_with_velocities():
    cases = {"Ω = π rad/s": transient_table(), "Ω = 2π rad/s": transient_table()}
    check_figure(plots.fig_transient(cases, TR["coord_labels"], TR["coord_units"], velocities=True))


@pytest.mark.parametrize("factors", [FACTORS2, FACTORS4])
def test_fig_taguchi_convergence(factors):
    trials = {"Ω = 2π rad/s": trials_table(factors), "Ω = 6π rad/s": trials_table(factors, rho_d=0.4)}
    levels = {k: levels_table(factors) for k in trials}
    fig = check_figure(plots.fig_taguchi_convergence(
        trials, {"Ω = 2π rad/s": 0.3, "Ω = 6π rad/s": 0.4}, levels,
        paper_gains={"Ω = 2π rad/s": dict.fromkeys(factors, 1.5)}, gain_units=TR["gain_units"]))
    assert len(panels(fig)) == 2 + len(factors)
    rho_ax = panels(fig)[0]
    best = rho_ax.get_lines()[0].get_ydata()
    assert np.allclose(best, [0.3 + 10.0 ** (-it) for it in (1, 2, 3)])  # trial 1 is best in every iteration


def test_fig_taguchi_convergence_trials_only():
    check_figure(plots.fig_taguchi_convergence(trials_table(), 0.3))


def test_fig_stability_map():
    levels = levels_table()
    fig = check_figure(plots.fig_stability_map(
        map_table(), rho_d=0.3, path=plots.taguchi_path(levels),
        marks={"paper": (37.16, 29.24), "this study": (37.12, 29.20)}, case="Ω = 2π rad/s",
        gain_units=SL["gain_units"]))
    assert panels(fig)[0].get_xlabel() == "$k_{p1}$ (N·m/rad)"
    assert len(fig.axes) == 2  # the map and its colour bar


def test_taguchi_path():
    path = plots.taguchi_path(levels_table())
    assert path.shape == (3, 2)
    assert np.allclose(path[:, 0], [2.0, 1.0, 2 / 3])


def test_style_is_scoped():
    before = dict(matplotlib.rcParams)
    plots.fig_periodic(periodic_table())
    assert dict(matplotlib.rcParams) == before


# -- labels --------------------------------------------------------------------------
def test_case_label():
    assert plots.case_label(2 * np.pi) == "Ω = 2π rad/s"
    assert plots.case_label(np.pi, rho_d=0.4) == r"Ω = π rad/s, $\rho_d$ = 0.4"
    assert plots.case_label(np.pi / 2) == "Ω = π/2 rad/s"
    assert plots.case_label(3.0) == "Ω = 3 rad/s"
    assert plots.case_label(10 * np.pi, {"kp1": 20.1903, "kd1": 5.4368}, multiline=True) == \
        "Ω = 10π rad/s\n$k_{p1}$ = 20.19, $k_{d1}$ = 5.437"


def test_case_label_from_gains():
    gains = pd.DataFrame([{"case": "pi", "omega": np.pi, "rho_d": 0.4, "kp1": 9.0838, "kp2": 0.1057,
                           "kd1": 20.478, "kd2": 0.0026, "rho_max": 0.4, "iterations": 60, "converged": True}])
    assert plots.case_label_from_gains(gains, rho_d=True) == (
        r"Ω = π rad/s, $\rho_d$ = 0.4, $k_{p1}$ = 9.084, $k_{p2}$ = 0.1057, $k_{d1}$ = 20.48, $k_{d2}$ = 0.0026")


def test_input_type_checked():
    with pytest.raises(ConfigError):
        plots.fig_torque({})
    with pytest.raises(ConfigError):
        plots.fig_torque({"a": [1, 2, 3]})


# -- output --------------------------------------------------------------------------
def test_save_is_deterministic(tmp_path):
    def make():
        return plots.fig_torque({"Ω = 6π rad/s": inverse_table(), "Ω = 10π rad/s": inverse_table(amp=0.2)},
                                SL["force_labels"], SL["force_units"])

    a = plots.save(make(), tmp_path / "a.png")
    b = plots.save(make(), tmp_path / "sub" / "b.png")
    data = a.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data == b.read_bytes()
    assert b"Software" not in data and b"matplotlib" not in data.lower()
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a.png", "b.png", "sub"]  # no temporary left over
    assert a.stat().st_mode & 0o777 == 0o644


def test_save_same_figure_twice(tmp_path):
    fig = plots.fig_mean_snr(levels_table())
    a = plots.save(fig, tmp_path / "a.png")
    b = plots.save(fig, tmp_path / "b.png")
    assert a.read_bytes() == b.read_bytes()


def test_save_fixed_size(tmp_path):
    import struct

    data = plots.save(plots.fig_transient(transient_table()), tmp_path / "t.png").read_bytes()
    width, _height = struct.unpack(">II", data[16:24])
    assert width == round(7.0 * plots.DPI)


# -- pipeline dispatch -----------------------------------------------------------------
def gains_row(case, omega, rho_d, gains):
    return pd.DataFrame([{"case": case, "omega": omega, "rho_d": rho_d, **gains, "rho_max": rho_d,
                          "distance": 0.0, "iterations": 3, "converged": True, "taguchi_kp1": 1.0}])


@pytest.mark.parametrize("kind, labels, tables", [
    ("mean_snr", SL, {"taguchi_levels": {"2pi": levels_table()}}),
    ("periodic", SL, {"periodic": {"2pi": periodic_table(2), "6pi": periodic_table(2, 1 / 3)}}),
    ("periodic", single_link_labels(2), {"periodic": {"2pi": periodic_table(3)}}),  # two modes
    ("periodic", TR, {"periodic": {"1pi": periodic_table(3, 2.0)}}),
    ("tip_path", SL, {"inverse": {"2pi": inverse_table(), "10pi": inverse_table(amp=0.1)}}),
    ("torque", TR, {"inverse": {"1pi": inverse_table(2)}}),
    ("torque", NEW, {"inverse": {"a": inverse_table(3)}}),
    ("transient", TR, {"transient": {"1pi": transient_table()},
                       "gains": {"1pi": gains_row("1pi", np.pi, 0.4, dict.fromkeys(FACTORS4, 1.0))}}),
    ("convergence", SL, {
        "taguchi": {"2pi": trials_table(), "4pi": trials_table(rho_d=0.4)},
        "taguchi_levels": {"2pi": levels_table(), "4pi": levels_table()},
        "gains": {"2pi": gains_row("2pi", 2 * np.pi, 0.3, {"kp1": 2.0, "kd1": 3.0}),
                  "4pi": gains_row("4pi", 4 * np.pi, 0.4, {"kp1": 2.0, "kd1": 3.0})}}),
])
def test_make_figure(kind, labels, tables):
    fig = check_figure(plots.make_figure(kind, tables, labels, title="caption"))
    assert fig.get_suptitle().startswith("caption")


def test_make_figure_labels_from_case_ids_and_gains():
    fig = plots.make_figure("transient", {
        "transient": {"1pi": transient_table()},
        "gains": {"1pi": gains_row("1pi", np.pi, 0.4, dict(zip(FACTORS4, [9.0838, 0.1057, 20.478, 0.0026])))}}, TR)
    assert "Ω = π rad/s" in fig.get_suptitle() and "$k_{p2}$ = 0.1057" in fig.get_suptitle()
    fig = plots.make_figure("torque", {"inverse": {"6pi": inverse_table(), "10pi": inverse_table()}}, SL)
    assert [ax.get_title() for ax in panels(fig)] == ["(a) Ω = 6π rad/s", "(b) Ω = 10π rad/s"]


def test_make_figure_errors():
    with pytest.raises(ConfigError, match="needs the `inverse` tables"):
        plots.make_figure("torque", {"periodic": {"2pi": periodic_table()}}, SL)
    with pytest.raises(ConfigError, match="unknown figure kind"):
        plots.make_figure("bode", {}, SL)
    with pytest.raises(ConfigError, match="one case"):
        plots.make_figure("mean_snr", {"taguchi_levels": {"a": levels_table(), "b": levels_table()}}, SL)
    with pytest.raises(ConfigError, match="3 coordinates"):  # labels of another arm
        plots.make_figure("periodic", {"periodic": {"1pi": periodic_table(3)}}, SL)


def test_arm_labels_of_the_papers_arms():
    # the symbols and SI units of the papers (single-link eqs. 37-39, T-R eq. 12)
    assert SL == {"coord_labels": [r"$y_{1} = \Delta q_{a}$", "$y_{2} = q_{e}$"], "coord_units": ["rad", "m"],
                  "force_labels": [r"$\tau$"], "force_units": ["N·m"],
                  "gain_units": {"kp1": "N·m/rad", "kd1": "N·m·s/rad"}}
    assert TR["coord_labels"] == [r"$y_{1} = \Delta q_{a1}$", r"$y_{2} = \Delta q_{a2}$", "$y_{3} = q_{e}$"]
    assert TR["coord_units"] == ["m", "rad", "m"]
    assert TR["force_labels"] == ["$F$", r"$\tau$"] and TR["force_units"] == ["N", "N·m"]
    assert TR["gain_units"] == {"kp1": "N/m", "kd1": "N·s/m", "kp2": "N·m/rad", "kd2": "N·m·s/rad"}


def test_arm_labels_follow_the_model():
    three = single_link_labels(2)
    assert three["coord_labels"][1:] == ["$y_{2} = q_{e1}$", "$y_{3} = q_{e2}$"]
    assert three["coord_units"] == ["rad", "m", "m"]
    assert NEW["coord_labels"][0] == r"$y_{1} = \Delta\theta_{1}$"
    assert NEW["force_labels"] == [r"$\tau_{1}$", r"$\tau_{2}$", r"$\tau_{3}$"]
    assert NEW["gain_units"]["kd3"] == "N·m·s/rad"
    fig = plots.make_figure("torque", {"inverse": {"a": inverse_table(3)}}, NEW)
    assert [ax.get_ylabel() for ax in panels(fig)] == [r"$\tau_{1}$ (N·m)", r"$\tau_{2}$ (N·m)", r"$\tau_{3}$ (N·m)"]


def test_arm_labels_check_the_model():
    class Broken(ChainLike):
        force_units = ["N m"]

    with pytest.raises(ConfigError, match="1 force unit"):
        plots.arm_labels(Broken())


def test_every_figure_kind_is_drawable():
    for name, kind in plots.FIGURE_KINDS.items():
        assert callable(kind.load()), name
        assert set(kind.stages) <= set(kind.inputs)


def test_importing_the_package_does_not_import_matplotlib():
    import subprocess
    import sys

    code = "import sys, flexstudy.report.plots, flexstudy.config; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_mathtext():
    assert plots.labels.mathtext("Δq_a1") == r"\Delta q_{a1}"
    assert plots.labels.mathtext("τ") == r"\tau"
    assert plots.labels.mathtext("q_e") == "q_{e}"
    assert plots.labels.unit_text("N m") == "N·m" and plots.labels.unit_text("") == "–"


def test_fig_case_stability_marks_and_edge_note():
    df = map_table()
    df.loc[df["kp1"] == df["kp1"].min(), "rho_max"] = 1.0  # unstable only on the edge kp1 = min
    gains = gains_row("2pi", 2 * np.pi, 0.3, {"kp1": 37.12, "kd1": 29.2})
    fig = check_figure(plots.fig_case_stability(df, gains, levels_table(), {"omega": 2 * np.pi, "rho_d": 0.3},
                                                "kp1", "kd1", paper_gains={"kp1": 37.16, "kd1": 29.24},
                                                study="single_link", gain_units=SL["gain_units"]))
    ax = panels(fig)[0]
    assert ax.get_xlabel() == "$k_{p1}$ (N·m/rad)" and ax.get_ylabel() == "$k_{d1}$ (N·m·s/rad)"
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "designed gains (this study)" in labels and "paper's gains" in labels
    assert any("no restoring force" in t.get_text() for t in ax.texts)


def test_unstable_intervals():
    w = np.arange(8.0)
    rho = np.array([0.5, 1.2, 1.5, 0.9, 1.0, 1.1, 0.2, 3.0])
    assert plots.unstable_intervals(w, rho) == [(1.0, 2.0, 1.5), (5.0, 5.0, 1.1), (7.0, 7.0, 3.0)]
    assert plots.unstable_intervals(w, np.full(8, 0.5)) == []


def test_fig_omega_sweep():
    w = np.linspace(0.5, 4.0, 15)
    rows = [{"controller": "none", "case": None, "omega": np.pi * v, "omega_over_pi": v,
             "rho_max": 1.0 + 2.0 * np.exp(-v)} for v in w]
    rows += [{"controller": "designed", "case": c, "omega": np.pi * v, "omega_over_pi": v, "rho_max": r * (0.5 + v / 8)}
             for c, r in (("2pi", 0.3), ("4pi", 0.4)) for v in w]
    fig = check_figure(plots.fig_omega_sweep(pd.DataFrame(rows), ["2pi", "4pi"], {"2pi": 2 * np.pi, "4pi": 4 * np.pi},
                                             {"2pi": 0.3, "4pi": 0.4}, study="single_link"))
    assert len(panels(fig)) == 3
    assert "single_link" in fig.get_suptitle()
    with pytest.raises(ConfigError, match="uncontrolled"):
        plots.fig_omega_sweep(pd.DataFrame(rows[15:]), ["2pi"], {"2pi": 1.0}, {"2pi": 0.3})


def test_parameter_units_from_the_arm_schema():
    from flexstudy.validation import parameter_units

    sl, tr = parameter_units("single_link"), parameter_units("tr_manipulator")
    assert sl["payload_mass"] == "kg" and sl["hub_inertia"] == "kg m^2" and sl["youngs_modulus"] == "N/m^2"
    assert tr["payload_mass"] == "kg" and tr["drag_1"] == "N s/m" and tr["disc_radius"] == "m"
    assert parameter_units("no_such_kind") == {}


def test_fig_orbit_deflection_marks_an_orbit_that_did_not_converge():
    """A case whose orbit did not converge draws the linear response alone, on a shaded panel whose title says so
    with the residual, and gives no orbit |rho|max; a converged case draws both curves."""
    from flexstudy.report.plots.orbits import fig_orbit_deflection

    t = np.linspace(0.0, 2.0, 65)
    rows = [pd.DataFrame({"case": c, "response": resp, "t": t, "w_E": 1e-3 * np.sin(np.pi * t), "omega_over_pi": k})
            for c, k in (("1pi", 1.0), ("2pi", 2.0)) for resp in ("linear", "orbit")]
    summary = pd.DataFrame({"case": ["1pi", "2pi"], "rho_max_linear": [0.5, 0.4], "mu_max": [0.4969, 0.41],
                            "converged": [False, True], "residual": [1.0, 1e-12]})
    fig = check_figure(fig_orbit_deflection(pd.concat(rows, ignore_index=True), summary))
    bad, good = panels(fig)
    assert len(bad.get_lines()) == 1 and len(good.get_lines()) == 2
    assert "did not converge (residual 1.0e+00)" in bad.get_title() and "0.4969" not in bad.get_title()
    assert "0.4100 orbit" in good.get_title()
