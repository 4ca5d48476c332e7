"""flexstudy.report.captions and the HTML tables: natural order, captions with units, units per column."""

import pandas as pd
import pytest

from flexstudy.report.captions import FIGURE_TEXT, TABLE_TEXT, figure_caption, natural_key, order_labels, table_caption
from flexstudy.report.tables import TABLE_KINDS, column_units, to_html
from flexstudy.report.plots.registry import FIGURE_KINDS

SL = {"gain_units": {"kp1": "N·m/rad", "kd1": "N·m·s/rad"}, "coord_units": ["rad", "m"], "force_units": ["N·m"]}
TR = {"gain_units": {"kp1": "N/m", "kd1": "N·s/m"}, "coord_units": ["m", "rad", "m"], "force_units": ["N", "N·m"]}


@pytest.mark.parametrize("names, expected", [
    (["T-R Fig. 10", "T-R Fig. 2", "T-R Fig. 15", "T-R Fig. 3"], ["T-R Fig. 2", "T-R Fig. 3", "T-R Fig. 10", "T-R Fig. 15"]),
    (["Table VI", "Table III", "Table V", "Table IV"], ["Table III", "Table IV", "Table V", "Table VI"]),
    (["10pi", "12pi", "2pi", "4pi"], ["2pi", "4pi", "10pi", "12pi"]),
])
def test_order_labels_sort_as_strings_in_natural_order(names, expected):
    pos = order_labels(names)
    assert sorted(names, key=pos.get) == expected
    assert sorted(pos.values()) == [pos[n] for n in expected]  # a string sort of the labels gives the order
    assert natural_key("Fig. 2") < natural_key("Fig. 10")


def test_order_labels_by_text_keep_ties_in_the_given_order():
    pos = order_labels(["b", "a", "c"], {"b": "Fig. 3", "a": "Fig. 3", "c": "Fig. 1"})
    assert pos == {"c": "01", "b": "02", "a": "03"}


def test_every_kind_has_a_caption_text():
    assert set(TABLE_TEXT) == set(TABLE_KINDS)
    assert set(FIGURE_TEXT) == set(FIGURE_KINDS)


def test_captions_name_the_item_what_is_compared_and_the_units():
    cap = table_caption("table_7", {"kind": "gains", "caption": "Table 7: designed gains per Omega"}, "tr", "Table 7",
                        "tr_2022", "1pi", TR)
    assert cap.startswith("**Table 7: designed gains per Omega** (study ``tr``, case 1pi).")
    assert "kp1 in N/m" in cap and "kd1 in N·s/m" in cap and "paper ``tr_2022``" in cap
    fig = figure_caption("fig5", {"kind": "torque", "caption": "Fig. 5: hub torque"}, "sl", "Fig. 5", "6pi, 10pi", SL)
    assert fig.startswith("**Fig. 5: hub torque**") and "N·m" in fig and "{" not in fig
    plain = figure_caption("f", {"kind": "periodic"}, "sl", "periodic")
    assert "{" not in plain and "each coordinate in its unit" in plain


def test_column_units_follow_the_arms():
    cols = ["omega", "rho_max", "snr", "kp1", "paper_kd1", "rel_dev_kp1", "max_abs_diff_y1", "max_torque_diff_1",
            "level_kp1", "case", "y1_amplitude", "rho_max_min"]
    u = column_units(cols, {"sl": SL})
    assert u == {"omega": "rad/s", "rho_max": "-", "snr": "dB", "kp1": "N·m/rad", "paper_kd1": "N·m·s/rad",
                 "rel_dev_kp1": "-", "max_abs_diff_y1": "rad", "max_torque_diff_1": "N·m", "level_kp1": "-",
                 "y1_amplitude": "rad", "rho_max_min": "-"}
    mixed = column_units(["max_abs_diff_y1", "max_abs_diff_y3"], {"sl": SL, "tr": TR})
    assert mixed == {"max_abs_diff_y1": "rad (sl); m (tr)", "max_abs_diff_y3": "m"}
    assert "kp1" not in column_units(["kp1"])  # no arm: no unit claimed


def test_html_table_has_units_under_the_headers_and_styles_of_its_own():
    df = pd.DataFrame({"case": ["2pi"], "kp1": [37.16123456], "paper_kp1": [37.0], "converged": [True]})
    html = to_html(df, "Table VI", column_units(df.columns, {"sl": SL}), note="a note")
    assert '<th>kp1<span class="unit">[N·m/rad]</span></th>' in html
    assert '<td class="num">37.1612</td>' in html and '<td class="num ref">37</td>' in html
    assert "<style>" in html and "table.flexstudy" in html and '<p class="note">a note</p>' in html
    assert "<td>true</td>" in html
