"""flexstudy.plan: the files a checked configuration produces, from the configuration alone.

Expectations come from the data contract and the configuration reference (docs/), not from an
earlier output of the plan."""

import copy
from pathlib import Path

import yaml

from flexstudy.config import check_config, resolve_study
from flexstudy.plan import Plan

ROOT = Path(__file__).resolve().parents[1]
CONFIG = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def _plan(config):
    config = copy.deepcopy(config)
    for st in config["studies"].values():
        st["arm"] = str(ROOT / st["arm"])
    return Plan(config["studies"], check_config(config, root=ROOT)), config


def test_case_settings_are_the_resolved_case_computed_once():
    plan, config = _plan(CONFIG)
    for sid, st in config["studies"].items():
        for cid in st["cases"]:
            first = plan.case_settings(sid, cid)
            assert first == resolve_study(st, cid)
            assert plan.case_settings(sid, cid) is first


def test_every_case_has_its_stage_files_and_nothing_else_is_per_case():
    plan, config = _plan(CONFIG)
    targets = set(plan.all_targets())
    for sid, st in config["studies"].items():
        for cid in st["cases"]:
            for stage in ("gains", "floquet", "periodic", "inverse"):
                assert f"results/{sid}/{stage}/{cid}.parquet" in targets
        assert f"results/{sid}/modal_constants.parquet" in targets
    per_case = {p for p in targets if p.count("/") == 3 and p.startswith("results/") and not p.startswith("results/tables/")
                and "/figures/" not in p}
    cases = {(sid, cid) for sid, st in config["studies"].items() for cid in st["cases"]}
    assert all((p.split("/")[1], Path(p).stem) in cases for p in per_case), sorted(per_case)


def test_fidelity_is_planned_for_single_link_studies_unless_disabled():
    plan, config = _plan(CONFIG)
    kinds = {sid: plan.arms[sid].kind for sid in config["studies"]}
    assert plan.fidelity_studies == [sid for sid, k in kinds.items() if k == "single_link"]
    assert plan.fidelity_studies, "the default config has a single-link study"
    off = copy.deepcopy(CONFIG)
    for sid in plan.fidelity_studies:
        off["studies"][sid]["fidelity"] = {"enabled": False}
    plan_off, _ = _plan(off)
    assert plan_off.fidelity_studies == [] and plan_off.fidelity_targets() == []
    assert not any("/fidelity/" in p for p in plan_off.all_targets())
