"""Tests of flexstudy.design.gain_plane: the grid of a stability map (no Floquet problem is solved here)."""

import numpy as np
import pandas as pd
import pytest

from flexstudy.errors import ConfigError
from flexstudy.design.gain_plane import map_grid, taguchi_path, widen_range


def levels(path):
    rows = []
    for it, (kp, kd) in enumerate(path, start=1):
        for f, mid in (("kp1", kp), ("kd1", kd)):
            rows += [{"iteration": it, "factor": f, "level": lv, "value": mid * (0.5, 1.0, 1.5)[lv - 1]}
                     for lv in (1, 2, 3)]
    return pd.DataFrame(rows)


def test_taguchi_path_is_the_middle_levels_in_iteration_order():
    path = [(5.0, 7.0), (25.0, 3.75), (37.5, 30.75)]
    shuffled = levels(path).sample(frac=1.0, random_state=0)
    assert np.array_equal(taguchi_path(shuffled), np.array(path))


def test_taguchi_path_unknown_factor():
    with pytest.raises(ConfigError, match="no factor 'kp2'"):
        taguchi_path(levels([(1.0, 1.0)]), "kp2", "kd1")


@pytest.mark.parametrize("values, expected", [
    ([1.0, 9.0], [0.0, 10.0]),               # inside: unchanged
    ([12.0], [0.0, 12.5]),                   # above: 12 + 5 % of the span 10
    ([-3.0], [0.0, 10.0]),                   # below: widened, but never below 0
    ([2.0, 14.0], [0.0, 14.5]),
])
def test_widen_range(values, expected):
    assert widen_range([10.0, 0.0], values) == pytest.approx(expected)


def test_widen_range_below_a_positive_lower_end():
    assert widen_range([4.0, 10.0], [3.0]) == pytest.approx([2.7, 10.0])  # 3 - 0.05 * 6


def test_map_grid_contains_every_marked_point():
    spec = {"x": "kp1", "y": "kd1", "x_range": [0.0, 20.0], "y_range": [0.0, 35.0], "points": 7}
    designed = {"kp1": 13.5, "kp2": 0.05, "kd1": 30.0, "kd2": 0.03}
    g = map_grid(spec, designed, path=np.array([[3.0, 5.0], [24.0, 30.0]]), paper={"kp1": 14.8, "kd1": 40.0})
    assert g["x_range"] == pytest.approx([0.0, 25.0]) and g["y_range"] == pytest.approx([0.0, 41.75])
    assert g["widened"] and g["fixed"] == {"kp2": 0.05, "kd2": 0.03}
    assert g["xs"].shape == (7,) and g["xs"][0] == 0.0 and g["xs"][-1] == pytest.approx(25.0)
    inside = map_grid(spec, designed)
    assert not inside["widened"] and inside["x_range"] == [0.0, 20.0]


def test_map_grid_rejects_a_gain_the_arm_does_not_have():
    with pytest.raises(ConfigError, match="'kp3'"):
        map_grid({"x": "kp3", "y": "kd1", "x_range": [0, 1], "y_range": [0, 1]}, {"kp1": 1.0, "kd1": 1.0})
