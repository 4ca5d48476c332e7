"""The fastest decay within the Taguchi gain box (flexstudy.design.fastest)."""

import math

import numpy as np
import pandas as pd
import pytest

import flexstudy
from flexstudy.design.fastest import fastest_decay, fastest_table, gain_box
from flexstudy.design.robustness import engine_options
from flexstudy.design.study import design_gains

LEVELS = {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}


@pytest.fixture(scope="module")
def designs(single_link_arm):
    out = {}
    for cid, k, rho_d in (("4pi", 4, 0.3), ("10pi", 10, 0.4)):
        w = k * math.pi
        _, levels, gains = design_gains(single_link_arm, cid, w, rho_d, LEVELS, 60)
        out[cid] = {"omega": w, "rho_d": rho_d, "levels": levels, "rho_max": float(gains["rho_max"].iloc[0]),
                    "designed": {g: float(gains[g].iloc[0]) for g in single_link_arm.gain_names}}
    return out


@pytest.fixture(scope="module")
def table(single_link_arm, designs):
    return fastest_table(single_link_arm, designs, candidates=16, starts=2, maxiter=40, xtol=1e-2)


def test_fastest_never_above_the_designed_rho(single_link_arm, designs, table):
    for _, r in table.iterrows():
        d = designs[r["case"]]
        designed = flexstudy.rho_max(single_link_arm, d["omega"], {k: [v] for k, v in d["designed"].items()})[0]
        assert r["rho_min"] <= designed
        assert r["rho_min"] < r["rho_d"]  # both papers' targets are feasible at these Omega


def test_fastest_is_rechecked_and_inside_the_box(single_link_arm, table):
    for _, r in table.iterrows():
        g = {k: [r[k]] for k in single_link_arm.gain_names}
        assert flexstudy.rho_max(single_link_arm, r["omega"], g, **engine_options(None))[0] == r["rho_min"]
        for k in single_link_arm.gain_names:
            assert r[f"box_{k}_low"] <= r[k] <= r[f"box_{k}_high"]
        assert r["decay_rate"] == pytest.approx(math.log(r["rho_min"]) * r["omega"] / (2 * math.pi))


def test_fastest_beats_a_grid_search_of_the_box(single_link_arm, designs, table):
    """No point of a 25 x 25 log grid of the box decays faster than the optimizer's result (within 5 %)."""
    r = table.set_index("case").loc["10pi"]
    box = gain_box(designs["10pi"]["levels"], single_link_arm.gain_names, [designs["10pi"]["designed"]])
    kp, kd = np.meshgrid(np.geomspace(*box["kp1"], 25), np.geomspace(*box["kd1"], 25))
    grid = flexstudy.rho_max(single_link_arm, 10 * math.pi, {"kp1": kp.ravel(), "kd1": kd.ravel()})
    assert r["rho_min"] <= 1.05 * grid.min()


def test_gain_box_spans_levels_and_designed_gains():
    levels = pd.DataFrame({"factor": ["kp1"] * 3 + ["kd1"] * 3, "value": [0.0, 5.0, 25.0, 0.5, 7.0, 26.0]})
    box = gain_box(levels, ["kp1", "kd1"], [{"kp1": 40.0, "kd1": 1.0}])
    assert box == {"kp1": (5.0, 40.0), "kd1": (0.5, 26.0)}  # non-positive levels are left out (ln k)


def test_single_start_at_the_optimum_stays(single_link_arm):
    res = fastest_decay(single_link_arm, 10 * math.pi, {"kp1": (1.0, 40.0), "kd1": (0.5, 30.0)},
                        starts_from=[{"kp1": 20.0, "kd1": 5.0}], candidates=8, starts=1, maxiter=60, xtol=1e-3)
    again = fastest_decay(single_link_arm, 10 * math.pi, {"kp1": (1.0, 40.0), "kd1": (0.5, 30.0)},
                          starts_from=[res["gains"]], candidates=8, starts=1, maxiter=60, xtol=1e-3)
    assert again["rho_min"] <= res["rho_min"]
    assert again["rho_min"] == pytest.approx(res["rho_min"], rel=1e-2)
