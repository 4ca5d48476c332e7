"""The reproduction at a glance (flexstudy.report.summary) on synthetic tables built by flexstudy.report.tables.

The stage tables and the "printed" reference values here are made up; the expected rows are worked
out by hand from them (the papers' own values are checked on the workflow's tables elsewhere).
"""

import copy

import numpy as np
import pandas as pd
import pytest
from docutils.core import publish_parts

from flexstudy.errors import ConfigError
from flexstudy.report.summary import (BEGIN, END, ROW_KINDS, SummaryRow, check_block, main, paper_item, summary_rows,
                               to_html, to_markdown, to_rst)
from flexstudy.report.tables import TABLE_KINDS, build_table
from flexstudy.design.taguchi import snr

RHO_OURS = [0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.97, 0.98, 0.99]
RHO_PRINTED = [0.5, 0.6, 0.72, 0.8, 0.9001, 0.95, 0.97, 0.98, 0.99]  # trial 3 off, trial 5 one unit off

REF = {
    "modal_constants": {"C": -0.7046317896, "D": -0.4607100845, "X_tip": -2.0},
    "first_iteration": {"rho_max": RHO_PRINTED, "snr": [round(float(v), 4) for v in snr(np.array(RHO_PRINTED), 0.3)]},
    "levels_after_first": {"kp1": [15.0, 25.0, 35.0], "kd1": [16.5, 26.0, 35.0]},
    "snr_history": {"rows": {1: [10.0, 20.1, 15.2, 25.0]}},
    "gains": {"a": {"kp1": 10.3, "kd1": 5.0}, "b": {"kp1": 20.0, "kd1": 4.0}},
    "uncontrolled": {"c": [1.0, 0.7]},
}


def _modal():
    return pd.DataFrame({"mode": [1], "beta_l": [1.875], "X_tip": [-1.9998472014], "C": [-0.7046317898],
                         "D": [-0.4607100846], "m": [0.8998501525], "k_star": [16.9551510124]})


def _trials():
    rows = []
    for it in (1, 2):
        for t, rho in enumerate(RHO_OURS, start=1):
            rows.append({"iteration": it, "trial": t, "kp1": float(t), "kd1": 1.0, "rho_max": rho / it,
                         "snr": float(snr(np.array([rho / it]), 0.3)[0])})
    return pd.DataFrame(rows)


def _levels():
    values = {1: {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]},
              2: {"kp1": [15.0, 25.0, 35.0], "kd1": [16.5, 26.0, 35.5]}}
    best = {1: {"kp1": (2, 10.0), "kd1": (2, 20.5)}, 2: {"kp1": (1, 30.0), "kd1": (1, 40.0)}}
    rows = []
    for it, factors in values.items():
        for f, vals in factors.items():
            for lv, v in enumerate(vals, start=1):
                chosen = best[it][f][0] == lv - 1
                rows.append({"iteration": it, "factor": f, "level": lv, "value": v, "chosen": chosen,
                             "mean_snr": best[it][f][1] if chosen else 0.0})
    return pd.DataFrame(rows)


def _gains_rows():
    common = {"omega": 6.283185307179586, "rho_d": 0.3, "converged": True}
    return [pd.DataFrame([{"case": "a", **common, "kp1": 10.0, "kd1": 5.0, "rho_max": 0.3,
                           "refinement": "none", "refine_status": "not_run", "taguchi_rho_max": 0.3,
                           "taguchi_converged": True}]),
            pd.DataFrame([{"case": "b", **common, "kp1": 20.0, "kd1": 4.0, "rho_max": 0.3,
                           "refinement": "nelder_mead", "refine_status": "success", "taguchi_rho_max": 0.5,
                           "taguchi_converged": False}])]


def _floquet():
    def table(paper_rho, none_abs):
        rows = [{"controller": "paper", "index": 1, "abs": paper_rho, "re": paper_rho, "im": 0.0, "rho_max": paper_rho,
                 "log_abs": float(np.log(paper_rho)), "log_det": 0.0, "trace_integral": 0.0, "liouville_residual": 0.0,
                 "moduli_residual": 0.0}]
        for i, a in enumerate(none_abs, start=1):
            rows.append({"controller": "none", "index": i, "abs": a, "re": a, "im": 0.0, "rho_max": max(none_abs),
                         "log_det": float(np.log(np.prod(none_abs))), "trace_integral": float(np.log(np.prod(none_abs))),
                         "log_abs": float(np.log(a)), "liouville_residual": 1e-12, "moduli_residual": 2e-12})
        return pd.DataFrame(rows)

    return {"a": table(0.31, [1.0, 0.5]), "b": table(0.3, [1.0, 0.5]), "c": table(0.3, [1.0, 0.5])}


SPECS = {
    "modal": {"kind": "modal_constants", "caption": "Modal constants after Table I"},
    "t3": {"kind": "first_iteration", "case": "c1", "caption": "Table III: first L9 iteration"},
    "t4": {"kind": "levels_after_first", "case": "c1", "caption": "Table IV: levels after the first iteration"},
    "t5": {"kind": "snr_history", "case": "c1", "caption": "Table V: best mean SNR"},
    "t6": {"kind": "gains", "caption": "Table VI: designed gains"},
    "t2": {"kind": "uncontrolled", "cases": ["c"], "caption": "Table 2: uncontrolled multipliers"},
}


def _inputs(kind):
    floquet = _floquet()
    return {"modal_constants": {"modal": _modal()},
            "first_iteration": {"trials": _trials(), "rho_d": 0.3},
            "levels_after_first": {"levels": _levels()},
            "snr_history": {"levels": _levels()},
            "gains": {"gains": _gains_rows(), "floquet": {c: floquet[c] for c in ("a", "b")}},
            "uncontrolled": {"floquet": {"c": floquet["c"]}}}[kind]


def _tables(ref=REF, names=tuple(SPECS)):
    return [(n, {**SPECS[n], "study": "arm"}, build_table(SPECS[n]["kind"], _inputs(SPECS[n]["kind"]), ref, SPECS[n]))
            for n in names]


def _row(rows, start):
    hits = [r for r in rows if r.item.startswith(start)]
    assert len(hits) == 1, [r.item for r in rows]
    return hits[0]


def test_every_table_kind_has_a_row_builder():
    assert set(ROW_KINDS) == set(TABLE_KINDS)


@pytest.mark.parametrize("spec, item", [
    ({"kind": "first_iteration", "caption": "Table III: first L9 iteration at Omega = 2 pi"}, "Table III"),
    ({"kind": "torque", "caption": "T-R Fig. 13: F and tau, flexible vs rigid"}, "Fig. 13"),
    ({"kind": "mean_snr", "caption": "Fig. 2: mean SNR per level"}, "Fig. 2"),
    ({"kind": "modal_constants", "caption": "Modal constants after Table I"}, "modal constants"),
    ({"kind": "convergence", "caption": "Single-link: convergence of the iterated Taguchi design"}, "convergence"),
    ({"kind": "gains"}, "gains"),
])
def test_paper_item_is_read_from_the_caption(spec, item):
    assert paper_item("name", spec) == item


def test_first_iteration_row_by_hand():
    rows = summary_rows(_tables(names=("t3",)))
    # trial 3: 0.7 / 0.72 - 1 = -2.78 %; trial 5: |0.9 - 0.9001| = 1e-4, one unit of the 4th printed
    # decimal, rel. dev. 0.9 / 0.9001 - 1 = -0.0111 %; the other seven are printed as ours
    assert _row(rows, "arm Table III: |ρ|max") == SummaryRow(
        "arm Table III: |ρ|max of the 9 trials, case c1", "trial 3: 0.7000", "0.72",
        "trial 3: -2.8 %; the other 8 within one unit of the printed last digit (max |rel. dev.| 0.011 %)")
    # the printed SNRs are those of the printed |rho|max at rho_d = 0.3, rounded to 4 decimals
    fit = _row(rows, "arm Table III: printed SNRs vs the SNR of the printed |ρ|max at ρ_d = 0.3")
    assert fit.deviation.endswith("; all 9 within one unit of the printed last digit"), fit


def test_levels_row_by_hand():
    rows = summary_rows(_tables(names=("t4",)))
    # kd1 level 3: 35.5 / 35 - 1 = +1.43 %; the other five equal their print
    assert rows == [SummaryRow("arm Table IV: levels after the first iteration, case c1",
                               "kp1 15, 25, 35; kd1 16.5, 26, 35.5", "kp1 15, 25, 35; kd1 16.5, 26, 35",
                               "5 of 6 equal; kd1 level 3: +1.4 %")]


def test_modal_rows_by_hand():
    fine, coarse = summary_rows(_tables(names=("modal",)))
    # C: -0.7046317898 / -0.7046317896 - 1 = 2.8e-10, D: 2.2e-10 -> >= 9.5 digits; m, k_star not printed
    assert fine.item == "arm Modal constants after Table I: C, D (mode 1, β₁l = 1.875), printed to ≥ 10 digits"
    assert fine.ours == "-0.7046317898, -0.4607100846" and fine.paper == "-0.7046317896, -0.4607100845"
    assert fine.deviation == "≥ 9.5 agreeing significant digits (max |rel. dev.| 2.8e-10)"
    # X_tip: -1.9998472014 / -2 - 1 = -7.6e-5 = -0.0076 %, and it rounds to -2 at one digit
    assert coarse == SummaryRow("arm Modal constants after Table I: X_tip (mode 1, β₁l = 1.875), printed to 1 "
                                "significant digit", "-1.9998472", "-2", "-0.0076 %; ours rounds to the printed value")


def test_snr_history_row_by_hand():
    (row,) = summary_rows(_tables(names=("t5",)))
    # iteration 1: kp1 10 vs 10; kd1 20.5 vs 20.1, 0.4 dB, four units of the printed decimal; the mean
    # (10 + 20.5) / 2 = 15.25 vs 15.2, half a unit
    assert row == SummaryRow("arm Table V: best mean SNR per factor (kp1, kd1, mean), iteration 1, case c1",
                             "iteration 1, kd1: 20.50", "20.1",
                             "iteration 1, kd1: +0.4 dB; the other 2 within one unit of the printed last digit "
                             "(max |Δ| 0.05 dB)")


def test_gains_rows_by_hand():
    rows = summary_rows(_tables(names=("t6",)))
    assert len(rows) == 4
    # kp1 at a: 10 / 10.3 - 1 = -2.9 %, three units of the printed decimal, the worst of the four; kd1 at
    # a, b and kp1 at b equal their print
    assert rows[0].ours == "10.00 (kp1 at a)" and rows[0].paper == "10.3"
    assert rows[0].deviation == ("max |rel. dev.| 2.9 % (kp1 at a); 3 of 4 within one unit of the printed last digit; "
                                 "median |rel. dev.| 0 %")
    assert rows[1] == SummaryRow("arm Table VI: |ρ|max of the designed gains vs the target ρ_d (a, b)",
                                 "0.3000, 0.3000", "ρ_d: 0.3, 0.3", "max |Δ| 0; 2 of 2 designs converged")
    # the printed gains give 0.31 at a: 0.01 above rho_d
    assert rows[2] == SummaryRow("arm Table VI: the printed gains in our engine, |ρ|max vs the target ρ_d",
                                 "a 0.3100, b 0.3000", "ρ_d: 0.3, 0.3", "max |Δ| 0.01 (a)")
    assert rows[3] == SummaryRow("arm Table VI: cases where the plain Taguchi design does not converge (b)",
                                 "Taguchi |ρ|max 0.5000 (taguchi_converged = false); refined (nelder_mead: success): "
                                 "0.3000", "ρ_d: 0.3", "refined |ρ|max - ρ_d: 0")


def test_uncontrolled_rows_by_hand():
    largest, liouville = summary_rows(_tables(names=("t2",)))
    # sorted moduli 1, 0.5 vs printed 1, 0.7: the first within one unit, the second 0.2 off
    assert largest == SummaryRow("arm Table 2: largest modulus of the uncontrolled multipliers (c)", "c 1.0000", "1",
                                 "1 of 2 moduli (sorted) within one unit of the printed last digit")
    # |det Phi| = 1 * 0.5; printed product 1 * 0.7
    assert liouville == SummaryRow("arm Table 2: product of the moduli = |det Φ(T)| = exp ∫₀ᵀ tr P dt (Liouville)",
                                   "c 0.5", "0.7", "printed products ≤ 1; ours ≤ 0.5 (Liouville residual ≤ 1.0e-12; "
                                   "product of our moduli vs Liouville ≤ 2.0e-12)")


@pytest.mark.parametrize("name", list(SPECS))
def test_a_table_without_printed_values_gives_no_row(name):
    assert summary_rows(_tables(ref=None, names=(name,))) == []


def test_tables_of_other_kinds_and_empty_tables_give_no_row():
    other = [("verification", {"kind": "verification", "study": "arm"}, pd.DataFrame({"x": [1.0]})),
             ("t3", {**SPECS["t3"], "study": "arm"}, pd.DataFrame(columns=["trial", "rho_max"]))]
    assert summary_rows(other) == []
    text = to_markdown([])
    assert "No configured table holds printed values" in text and "|" not in text.splitlines()[-1]
    with pytest.raises(ConfigError, match="`kind`"):
        summary_rows([("t", {"study": "arm"}, pd.DataFrame({"x": [1.0]}))])


def test_rows_follow_the_order_of_the_tables_and_omit_missing_ones():
    rows = summary_rows(_tables(names=("t6", "t4")))
    assert [r.item.split(":")[0] for r in rows] == ["arm Table VI"] * 4 + ["arm Table IV"]
    assert not any("Table III" in r.item for r in rows)


def test_markdown_table_and_escapes():
    rows = summary_rows(_tables())
    text = to_markdown(rows)
    lines = text.splitlines()
    table = [ln for ln in lines if ln.startswith("|")]
    assert table[0] == "| paper item | ours | paper | deviation |"
    assert len(table) == 2 + len(rows)
    assert all(ln.count(" | ") == 3 and ln.endswith(" |") for ln in table)  # every '|' in a cell is escaped
    assert "\\|ρ\\|max" in text


def test_rst_and_html_renderings_are_valid():
    rows = summary_rows(_tables())
    html = publish_parts(to_rst(rows), writer="html", settings_overrides={"halt_level": 2, "report_level": 5})
    assert html["body"].count("<tr>") == len(rows) + 1  # halt_level 2: any docutils warning raises
    assert "|ρ|max of the 9 trials" in html["body"]
    page = to_html(rows)
    assert page.startswith("<!DOCTYPE html>") and page.count("<tr>") == len(rows) + 1


def test_same_tables_give_the_same_bytes():
    tables = _tables()
    first = (to_markdown(summary_rows(tables)), to_rst(summary_rows(tables)), to_html(summary_rows(tables)))
    again = (to_markdown(summary_rows(copy.deepcopy(tables))), to_rst(summary_rows(_tables())),
             to_html(summary_rows(_tables())))
    assert [t.encode() for t in first] == [t.encode() for t in again]


def _readme(block):
    return f"# Project\n\n## Reproduction at a glance\n\n{BEGIN}\n\n{block}\n{END}\n\nMore text.\n"


def test_check_block_agrees_with_its_summary_and_shows_a_diff_otherwise():
    summary = to_markdown(summary_rows(_tables(names=("t4",))))
    assert check_block(_readme(summary), summary) == []
    diff = check_block(_readme(summary.replace("+1.4 %", "+1.5 %")), summary)
    assert any(ln.startswith("-") and "+1.5 %" in ln for ln in diff)
    assert any(ln.startswith("+") and "+1.4 %" in ln for ln in diff)


@pytest.mark.parametrize("readme, message", [
    ("# Project\n\nno markers\n", BEGIN),
    (f"# Project\n{BEGIN}\ntext\n", END),
    (f"{END}\ntext\n{BEGIN}\n", "comes before"),
    (f"{BEGIN}\n{BEGIN}\n{END}\n", "found 2"),
])
def test_check_block_says_when_the_markers_are_missing(readme, message):
    with pytest.raises(ConfigError, match=message):
        check_block(readme, "text\n")


def test_check_command_line(tmp_path, capsys):
    summary = tmp_path / "summary.md"
    summary.write_text(to_markdown(summary_rows(_tables(names=("t4",)))))
    readme = tmp_path / "README.md"
    readme.write_text(_readme(summary.read_text()))
    assert main(["--check", str(readme), str(summary)]) == 0
    readme.write_text(_readme("an old table\n"))
    assert main(["--check", str(readme), str(summary)]) == 1
    assert "-an old table" in capsys.readouterr().out
    readme.write_text("# no markers\n")
    assert main(["--check", str(readme), str(summary)]) == 2
    assert BEGIN in capsys.readouterr().err
    assert main(["--check", str(readme), str(tmp_path / "missing.md")]) == 2
