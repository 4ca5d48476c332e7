"""Tests of flexstudy.report.tables: the table-kind registry and the fidelity summary (synthetic tables)."""

import numpy as np
import pandas as pd
import pytest

from flexstudy import config

from flexstudy.report import tables
from flexstudy.errors import ConfigError
from flexstudy.report.plots.registry import FIGURE_KINDS
from flexstudy.models.arms import read_yaml

from conftest import REPO_ROOT


def test_table_registry_matches_the_schema_enum():
    schema = read_yaml(REPO_ROOT / "workflow" / "schemas" / "config.schema.json")
    assert set(schema["$defs"]["table"]["properties"]["kind"]["enum"]) == set(tables.TABLE_KINDS)
    assert set(schema["$defs"]["figure"]["properties"]["kind"]["enum"]) == set(FIGURE_KINDS)
    assert config.TABLE_KINDS is tables.TABLE_KINDS and config.FIGURE_KINDS is FIGURE_KINDS


def test_build_table_unknown_kind():
    with pytest.raises(ConfigError, match="unknown table kind 'bode'"):
        tables.build_table("bode", {}, None, {})


def test_build_table_dispatches_to_the_builder():
    modal = pd.DataFrame([{"mode": 1, "beta_l": 1.875, "X_tip": -2.0, "C": -0.7, "D": 0.5, "m": 0.2, "k_star": 3.0}])
    t = tables.build_table("modal_constants", {"modal": modal, "rho_d": None}, {"modal_constants": {"C": -0.7}}, {})
    assert list(t["quantity"]) == ["X_tip", "C", "D", "m", "k_star"]
    assert t.loc[t["quantity"] == "C", "rel_dev"].iloc[0] == 0.0


def frame(scale, t):
    rows = []
    for model, s in (("paper", 1.0 + scale), ("gs", 1.0 + scale / 10), ("best", 1.0)):
        rows.append(pd.DataFrame({"model": model, "t": t, "y1": s * np.sin(t), "w_E": s * 0.01 * np.sin(t),
                                  "x_E": np.cos(t), "y_E": np.sin(t), "tau1": 2.0 + s * np.cos(t),
                                  "tau1_law": 2.0 + s * np.cos(t)}))
    return pd.concat(rows, ignore_index=True)


def test_fidelity_summary_against_best_and_against_hifi():
    t = np.linspace(0.0, 1.0, 41)  # one period of Omega = 2 pi
    cases = [("a", "2pi"), ("b", "2pi")]
    frames = [frame(0.1, 2 * np.pi * t), frame(0.2, 2 * np.pi * t)]
    frames = [f.assign(t=np.tile(t, 3)) for f in frames]
    table, meta = tables.fidelity_summary(cases, frames, [2 * np.pi] * 2)
    assert meta["reference"] == "best" and set(table["reference"]) == {"best"}
    assert list(table["study"]) == ["a", "a", "b", "b"] and set(table["model"]) == {"paper", "gs"}
    paper_a = table[(table["study"] == "a") & (table["model"] == "paper")].iloc[0]
    assert paper_a["max_abs_diff_y1"] == pytest.approx(0.1, rel=1e-3)  # 0.1 * max|sin| on the grid
    hifi = [f[f["model"] == "best"].drop(columns=["model", "tau1_law"]).reset_index(drop=True) for f in frames]
    table_h, meta_h = tables.fidelity_summary(cases, frames, [2 * np.pi] * 2, hifi, [{"elements": 16}, {}])
    assert meta_h["reference"] == "hifi" and set(table_h["model"]) == {"paper", "gs", "best"}
    assert meta_h["hifi"]["a/2pi"]["elements"] == 16
    with pytest.raises(ConfigError, match="2 case"):
        tables.fidelity_summary(cases, frames[:1], [1.0])


def test_stack_rows_allows_only_nulls_by_design(tmp_path):
    from flexstudy.errors import NumericalError
    from flexstudy.io import write_parquet

    sl = pd.DataFrame([{"study": "sl", "max_abs_y1": 1.0, "rel_diff_y1": 0.1, "rel_tip_diff": None,
                        "undefined_ratios": "rel_tip_diff"}])
    tr = pd.DataFrame([{"study": "tr", "max_abs_y1": 1.0, "rel_diff_y1": 0.2, "rel_tip_diff": 0.3,
                        "max_abs_y3": 2.0, "undefined_ratios": ""}])
    table, ok = tables.stack_rows([sl, tr])
    assert list(table.columns) == ["study", "max_abs_y1", "rel_diff_y1", "rel_tip_diff", "undefined_ratios", "max_abs_y3"]
    assert ok["max_abs_y3"].tolist() == [True, False] and ok["rel_tip_diff"].tolist() == [True, False]
    assert not ok["rel_diff_y1"].any()
    write_parquet(table, tmp_path / "ok.parquet", null_ok=ok)  # y3 of the single-link row, its named ratio
    bad = table.copy()
    bad.loc[1, "rel_diff_y1"] = np.nan  # a NaN the T-R row should not have
    with pytest.raises(NumericalError, match="rel_diff_y1"):
        write_parquet(bad, tmp_path / "bad.parquet", null_ok=ok)
    bad = table.copy()
    bad.loc[1, "max_abs_y3"] = np.nan  # T-R has y3: its NaN is an error although single-link's is not
    with pytest.raises(NumericalError, match="max_abs_y3"):
        write_parquet(bad, tmp_path / "bad.parquet", null_ok=ok)
