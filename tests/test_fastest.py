"""The fastest decay within a stated gain box (flexstudy.design.fastest): BFGS on ln|rho|max with exact gradients."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import flexstudy
from flexstudy.design.fastest import (bfgs_box, check_box, check_polish, cma_box, fastest_decay, fastest_table, hop_valleys,
                                     min_norm_hull)
from flexstudy.design.study import design_gains
from flexstudy.design.targets import decay_rate
from flexstudy.errors import ConfigError

LEVELS = {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}
BOX = {"kp1": (0.5, 1000.0), "kd1": (0.1, 100.0)}


def test_bfgs_box_finds_a_smooth_minimum_and_a_bound():
    c = np.array([1.0, -0.5])

    def quad(X, gradient=True):
        return ((X - c) ** 2 * [1.0, 10.0]).sum(axis=1), 2 * (X - c) * [1.0, 10.0]

    res = bfgs_box(quad, np.array([[-1.5, 1.5]]), np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    assert np.allclose(res["X"][0], c, atol=1e-6)
    res = bfgs_box(quad, np.array([[-1.5, 1.5]]), np.array([-2.0, -2.0]), np.array([0.5, 2.0]))
    assert np.allclose(res["X"][0], [0.5, -0.5], atol=1e-6)  # x0 on its upper bound


def test_bfgs_box_on_a_nonsmooth_maximum():
    """f = max(|x0 - x1|, |x0 + x1 - 1|) + 0.1 x0: minimum 0.05 on the kink at (0.5, 0.5) ... nonsmooth, exact answer."""
    def f(X, gradient=True):
        a, b = X[:, 0] - X[:, 1], X[:, 0] + X[:, 1] - 1.0
        va = np.abs(a) >= np.abs(b)
        val = np.where(va, np.abs(a), np.abs(b)) + 0.1 * X[:, 0]
        g = np.where(va[:, None], np.sign(a)[:, None] * [1.0, -1.0], np.sign(b)[:, None] * [1.0, 1.0]) + [0.1, 0.0]
        return val, g

    res = bfgs_box(f, np.array([[1.7, -0.3]]), np.array([-2.0, -2.0]), np.array([2.0, 2.0]), maxiter=200)
    # the minimiser of max(|x0-x1|, |x0+x1-1|) + 0.1 x0: x0 = 0.5 - 0.5 * 0.1 / 1 ... checked by a fine grid
    g = np.linspace(-2, 2, 801)
    X = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    assert res["f"][0] <= f(X)[0].min() + 1e-6


def _cusp(X, gradient=True):
    """|u|^(1/3) + |v|^(1/3) with u = x0 + x1 - 0.1, v = x0 - 2 x1 - 0.5: not Lipschitz at its minimum 0,
    at (7/30, -2/15), the way |rho|max is where multipliers coalesce; and its gradient."""
    u, v = X[:, 0] + X[:, 1] - 0.1, X[:, 0] - 2 * X[:, 1] - 0.5
    du = np.sign(u) / (3 * np.maximum(np.abs(u), 1e-300) ** (2 / 3))
    dv = np.sign(v) / (3 * np.maximum(np.abs(v), 1e-300) ** (2 / 3))
    return np.cbrt(np.abs(u)) + np.cbrt(np.abs(v)), np.stack([du + dv, du - 2 * dv], axis=1)


def test_cma_box_reaches_the_minimiser_of_a_cusp():
    """On a cube-root cusp CMA-ES (it ranks values only) reaches the exact minimiser to 1e-6."""
    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    x_star = np.array([7 / 30, -2 / 15])
    r = cma_box(lambda X: _cusp(X)[0], np.array([1.2, 0.9]), lo, hi, sigma=0.5, evaluations=4000, seed=3)
    assert np.max(np.abs(r["x"] - x_star)) <= 1e-6
    assert r["f"] <= 1e-2 and r["f"] == pytest.approx(_cusp(r["x"][None])[0][0])
    # a box that excludes the minimiser: the result stays inside, within the budget
    r = cma_box(lambda X: _cusp(X)[0], np.array([0.5, 0.5]), np.array([0.3, -2.0]), hi, sigma=0.3, evaluations=3000)
    assert r["x"][0] >= 0.3 and r["evaluations"] <= 3000 + 10


def test_check_polish_rejects_bad_settings():
    assert check_polish(None) is None
    assert check_polish({"starts": 3})["evaluations"] == 30000
    for bad, key in (({"starts": 0}, "starts"), ({"sigma": -1.0}, "sigma"), ({"evaluations": 2.5}, "evaluations"),
                     ({"popsize": 2}, "popsize"), ({"seed": 1}, "seed"), (5, "polish"), ({"refine": -0.1}, "refine"),
                     ({"refine": True}, "refine"), ({"hops": -1}, "hops"), ({"hops": 2.5}, "hops"),
                     ({"hops": 4}, "hops"), ({"hops": 4, "refine": 0.0}, "refine")):
        with pytest.raises(ConfigError, match=key):
            check_polish(bad)
    assert check_polish({"hops": 4, "refine": 0.01})["hops"] == 4


def test_polish_never_worsens_the_bfgs_result(single_link_arm):
    """10 pi from (20, 6): with the polish, rho_min is at most the BFGS result at the same starts, and the status
    says which gave it."""
    w = 10 * math.pi
    kw = dict(starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0, starts=1)
    a = fastest_decay(single_link_arm, w, BOX, **kw)
    b = fastest_decay(single_link_arm, w, BOX, polish={"starts": 1, "evaluations": 600, "popsize": 8}, **kw)
    assert b["rho_min"] <= a["rho_min"]
    assert len(b["polished_rho"]) == 1
    assert b["status"].startswith("cma: ") == (b["rho_min"] < a["rho_min"])


def test_the_local_restart_never_worsens_the_polish(single_link_arm):
    """10 pi from (20, 6), two BFGS iterations and a short polish (48 values), far from the minimum near (605, 25.6):
    the polish's local restart (``refine``) goes on from the polish's point, and only a lower value at the search's
    tolerance replaces it; the status says which gave the result."""
    w = 10 * math.pi
    kw = dict(starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0, starts=1, maxiter=2)
    pol = {"starts": 1, "evaluations": 48, "popsize": 8}
    a = fastest_decay(single_link_arm, w, BOX, polish=pol, **kw)
    b = fastest_decay(single_link_arm, w, BOX, polish={**pol, "refine": 0.01}, **kw)
    assert "refined" not in a["status"]
    assert b["rho_min"] < a["rho_min"] and b["status"].startswith("cma: refined: ")
    # started from the minimum's neighbourhood, the restart finds nothing lower and the polish's point stays
    kw = dict(starts_from=[{"kp1": 605.6, "kd1": 25.65}], candidates=0, starts=1)
    c = fastest_decay(single_link_arm, w, BOX, polish={**pol, "evaluations": 600}, **kw)
    d = fastest_decay(single_link_arm, w, BOX, polish={**pol, "evaluations": 600, "refine": 0.01}, **kw)
    assert d["rho_min"] <= c["rho_min"]
    assert ("refined" in d["status"]) == (d["rho_min"] < c["rho_min"])


def test_the_probe_names_a_result_that_is_not_a_minimum(single_link_arm):
    """One BFGS iteration from (20, 6) at 10 pi stops far from a minimum: gains within 0.05 in ln k decay
    faster (checked here by an independent scan), and the row's note says so."""
    w = 10 * math.pi
    r = fastest_decay(single_link_arm, w, BOX, starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0, starts=1,
                      maxiter=1)
    x = np.log([r["gains"]["kp1"], r["gains"]["kd1"]])
    g = np.linspace(-0.05, 0.05, 11)
    X = np.exp(x + np.stack(np.meshgrid(g, g), -1).reshape(-1, 2))
    scan = flexstudy.floquet(single_link_arm, w, {"kp1": X[:, 0], "kd1": X[:, 1]}, tol=1e-9).rho_max
    assert np.min(scan) < r["rho_min"] ** 1.02  # a decay faster by more than 2 % in the neighbourhood
    assert r["probe_rho"] < r["rho_min"] and "the probe" in r["note"] and "upper bound" in r["note"]


def _slowest_near(arm, w, gains, radius, n=32, seed=5):
    """The slowest decay (1/s) at n uniform random gain sets within ``radius`` (max-norm, ln k) of ``gains``:
    an independent sample, not the search's Sobol points."""
    names = list(arm.gain_names)
    x = np.log([gains[k] for k in names])
    X = np.exp(x + np.random.default_rng(seed).uniform(-radius, radius, (n, len(names))))
    rho = flexstudy.floquet(arm, w, {k: X[:, i] for i, k in enumerate(names)}, tol=1e-9).rho_max
    return decay_rate(float(np.max(rho)), w)


def test_the_note_names_a_needle_and_only_a_needle():
    """The needle clause follows its definition: ln of the slowest |rho|max within 1e-6 above 0.98 ln rho_min, or
    0.98 ln floor where rho_min is below the resolution floor; never for an unstable rho_min."""
    from flexstudy.design.fastest import result_note

    assert "a needle" in result_note(1e-5, 1e-7, "cma: tolfun", needle_rho=1e-5 ** 0.97)
    assert result_note(1e-5, 1e-7, "cma: tolfun", needle_rho=1e-5 ** 0.99) == ""
    # unresolved: against the resolution 1e-7 (ln 1e-5 / ln 1e-7 = 5/7: 28.6 % slower), besides its own note
    n = result_note(1e-8, 1e-7, "gradient", needle_rho=1e-5)
    assert "below the engine's resolution" in n and "up to 28.6 % slower than at the resolution" in n
    assert "a needle" not in result_note(1e-8, 1e-7, "gradient", needle_rho=1e-7 ** 0.99)
    assert "a needle" not in result_note(1e-8, 1e-7, "gradient", needle_rho=1e-9)  # all below the resolution
    assert result_note(1.5, 1e-7, "gradient", needle_rho=2.0) == ""


def test_a_coalescence_minimum_of_the_tr_arm_is_named_a_needle(tr_arm):
    """T-R at pi, from gains where four multipliers nearly coalesce (|rho|max 1.7e-7, found by a large CMA-ES
    budget): an independent random sample within 1e-6 in ln k decays more than 2 % slower, and the row says it is
    a needle."""
    w = math.pi
    box = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["studies"]["tr_manipulator"]["fastest_decay"]["box"]
    start = {"kp1": 29.98535971686007, "kp2": 0.14557824910071096, "kd1": 12.972143175172883, "kd2": 0.02319414965956139}
    r = fastest_decay(tr_arm, w, box, starts_from=[start], candidates=0, starts=1, maxiter=2)
    s = decay_rate(r["rho_min"], w)
    assert _slowest_near(tr_arm, w, r["gains"], 1e-6) > 0.98 * s
    assert "a needle" in r["note"] and r["rho_min"] < r["needle_rho"] <= r["tolerant_rho"]


def test_the_tr_pi_box_holds_a_decay_below_the_search_resolution(tr_arm):
    """docs/designs.md: at T-R pi, gains inside the box where four multipliers coalesce give |rho|max = 3.2e-8,
    below the search's resolution (100 x 1e-9), so the fastest decay there is at most -8.06 1/s and the rows of
    both budgets (-7.1 and -7.8 1/s) are upper bounds.  Checked by two methods other than the search's: magnus6 at
    a fixed 65536 steps and the periodic Schur moduli of the adaptive magnus4 step maps."""
    g = {"kp1": 29.984400821116612, "kp2": 0.14558637952209616, "kd1": 12.97207956731102, "kd2": 0.02319482418304391}
    box = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["studies"]["tr_manipulator"]["fastest_decay"]["box"]
    assert all(box[k][0] < v < box[k][1] for k, v in g.items())
    G = {k: [v] for k, v in g.items()}
    six = flexstudy.floquet(tr_arm, math.pi, G, steps=65536, method="magnus6")
    schur = flexstudy.floquet(tr_arm, math.pi, G, tol=1e-11, all_multipliers=True)
    for rho in (six.rho_max[0], float(np.exp(np.max(schur.log_moduli[0])))):
        assert rho < 1e-7
    assert schur.moduli_residual[0] < 1e-9
    assert np.sort(np.exp(schur.log_moduli[0]))[-4] > 0.9 * np.exp(np.max(schur.log_moduli[0]))  # four coalesce


def test_a_meeting_of_two_multipliers_is_no_needle(single_link_arm):
    """The single-link 10 pi minimum from (20, 6): the same independent sample within 1e-6 changes its decay by
    less than 2 %, and the row does not call it a needle; within 0.1 % of the gains the decay is slower, and the
    row's tolerant value agrees with an independent sample of that neighbourhood."""
    w = 10 * math.pi
    q = fastest_decay(single_link_arm, w, BOX, starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0, starts=1)
    s = decay_rate(q["rho_min"], w)
    assert _slowest_near(single_link_arm, w, q["gains"], 1e-6) < 0.98 * s
    assert "a needle" not in q["note"]
    st = decay_rate(q["tolerant_rho"], w)
    assert s < st == pytest.approx(_slowest_near(single_link_arm, w, q["gains"], 1e-3, n=256), rel=0.05)


def test_min_norm_hull():
    assert np.allclose(min_norm_hull(np.array([[1.0, 1.0], [1.0, -1.0]])), [1.0, 0.0])
    assert np.allclose(min_norm_hull(np.array([[2.0, 0.0]])), [2.0, 0.0])
    assert np.allclose(min_norm_hull(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])), [0.0, 0.0], atol=1e-9)


def test_target_from_the_reference_gains(single_link_arm):
    """Single-link arm at 10 pi, box kp1 in [0.5, 1000], kd1 in [0.1, 100]: sigma_min <= -50 1/s from (20, 6)
    alone in at most 200 evaluated points; capped at 10 BFGS iterations, in at most 200 engine solves (values,
    tangents and their refinements)."""
    w = 10 * math.pi
    r = fastest_decay(single_link_arm, w, BOX, starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0, starts=1)
    assert decay_rate(r["rho_min"], w) <= -50.0
    assert r["evaluations"] <= 200
    r10 = fastest_decay(single_link_arm, w, BOX, starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0, starts=1,
                        maxiter=10)
    assert decay_rate(r10["rho_min"], w) <= -50.0 and r10["engine_calls"] <= 200
    assert r["liouville_residual"] < 1e-9 and r["at_bound"] == [] and len(r["active"]) >= 1
    # not beaten by a brute-force grid of the box (ln k, 40 x 40)
    kp, kd = np.meshgrid(np.geomspace(*BOX["kp1"], 40), np.geomspace(*BOX["kd1"], 40))
    grid = flexstudy.rho_max(single_link_arm, w, {"kp1": kp.ravel(), "kd1": kd.ravel()}, tol=1e-9)
    assert r["rho_min"] <= grid.min()


@pytest.fixture(scope="module")
def designs(single_link_arm):
    out = {}
    for cid, k, rho_d in (("4pi", 4, 0.3), ("10pi", 10, 0.4)):
        w = k * math.pi
        _, levels, gains = design_gains(single_link_arm, cid, w, rho_d, LEVELS, 60)
        out[cid] = {"omega": w, "rho_d": rho_d, "rho_max": float(gains["rho_max"].iloc[0]),
                    "designed": {g: float(gains[g].iloc[0]) for g in single_link_arm.gain_names}}
    return out


@pytest.fixture(scope="module")
def table(single_link_arm, designs):
    return fastest_table(single_link_arm, designs, box=BOX, candidates=16, starts=2, maxiter=40)


def test_fastest_never_above_the_designed_rho(single_link_arm, designs, table):
    for _, r in table.iterrows():
        d = designs[r["case"]]
        designed = flexstudy.rho_max(single_link_arm, d["omega"], {k: [v] for k, v in d["designed"].items()})[0]
        assert r["rho_min"] <= designed
        assert r["rho_min"] < r["rho_d"]


def test_fastest_is_rechecked_and_inside_the_box(single_link_arm, table):
    for _, r in table.iterrows():
        g = {k: [r[k]] for k in single_link_arm.gain_names}
        again = flexstudy.rho_max(single_link_arm, r["omega"], g, tol=1e-12)[0]
        assert again == pytest.approx(r["rho_min"], abs=1e-7)
        for k in single_link_arm.gain_names:
            assert r[f"box_{k}_low"] <= r[k] <= r[f"box_{k}_high"]
        assert r["decay_rate"] == pytest.approx(math.log(r["rho_min"]) * r["omega"] / (2 * math.pi))
        assert r["active_multipliers"] >= 1 and r["status"] and not r["on_constraint"]


@pytest.mark.parametrize("box, match", [
    ({"kp1": (5.0, 1.0), "kd1": (0.1, 100.0)}, r"fastest_decay.box.kp1: expected 0 < low < high"),
    ({"kp1": (0.0, 1.0), "kd1": (0.1, 100.0)}, r"fastest_decay.box.kp1"),
    ({"kp1": (0.5, 1.0)}, r"missing \['kd1'\]"),
    ({"kp1": "wide", "kd1": (0.1, 100.0)}, r"fastest_decay.box.kp1: expected \[low, high\]"),
])
def test_bad_box_is_rejected(box, match):
    with pytest.raises(ConfigError, match=match):
        check_box(box, ["kp1", "kd1"])


def test_a_torque_limit_holds_at_the_result_and_in_the_probe(single_link_arm):
    """10 pi from (20, 6) under a limit below the unconstrained result's peak torque: the result meets it, and
    the probe counts only gains that meet it."""
    from flexstudy.design.fastest import _peak_torque

    w = 10 * math.pi
    kw = dict(starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0, starts=1, maxiter=5)
    free = fastest_decay(single_link_arm, w, BOX, **kw)
    t0, t1 = _peak_torque(single_link_arm, w, kw["starts_from"][0]), _peak_torque(single_link_arm, w, free["gains"])
    assert t1 > t0  # the unconstrained search raises the peak torque (558 -> 621 N m): a limit between binds
    limit = 0.5 * (t0 + t1)
    r = fastest_decay(single_link_arm, w, BOX, torque_limit=limit, **kw)
    assert r["peak_torque"] <= limit and r["rho_min"] >= free["rho_min"]
    assert np.isfinite(r["probe_rho"])


def test_negative_torque_limit_is_rejected(single_link_arm):
    with pytest.raises(ConfigError, match="fastest_decay.torque_limit"):
        fastest_decay(single_link_arm, math.pi, BOX, starts_from=[{"kp1": 20.0, "kd1": 6.0}], candidates=0,
                      starts=1, torque_limit=-1.0)


# -- the default budget against a larger one ------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]


def _budget(study: str) -> dict:
    """The ``fastest_decay`` settings of a study in config/config.yaml, without its box."""
    spec = dict(yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["studies"][study]["fastest_decay"])
    spec.pop("box")
    spec.pop("enabled", None)
    return spec


def _larger(spec: dict) -> dict:
    """4 x the Sobol candidates (at least 16) and 4 x the starts, the same iterations and xtol."""
    return {**spec, "candidates": max(4 * spec.get("candidates", 0), 16), "starts": 4 * spec["starts"]}


def test_single_link_default_budget_agrees_with_a_larger_one(single_link_arm, designs):
    """10 pi, from the designed gains: the config's budget and 4 x its candidates and starts give sigma_min within 2 %."""
    spec = _budget("single_link")
    cases = {"10pi": designs["10pi"]}
    a = fastest_table(single_link_arm, cases, box=BOX, **spec).iloc[0]
    b = fastest_table(single_link_arm, cases, box=BOX, **_larger(spec)).iloc[0]
    assert a["note"] == "" and b["note"] == ""  # resolved, and stopped on its own
    assert b["decay_rate"] <= -50.0
    assert abs(a["decay_rate"] - b["decay_rate"]) <= 0.02 * abs(b["decay_rate"])


def test_tr_config_budget_agrees_with_a_larger_one(tr_arm):
    """T-R at 2 pi, from its design and the paper's gains: the config's settings (switched off in the default
    run; BFGS, then the CMA-ES polish and its local restart) and 4 x their Sobol candidates and starts give
    sigma_min within 2 %."""
    from flexstudy.papers.reference import PAPERS

    spec = _budget("tr_manipulator")
    box = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["studies"]["tr_manipulator"]["fastest_decay"]["box"]
    designed = {"kp1": 9.0949, "kp2": 0.41216, "kd1": 11.25, "kd2": 0.075883}  # the 2 pi Taguchi design
    paper = PAPERS["tr_2022"]["gains"]["2pi"]
    w = 2 * math.pi
    starts = [designed, {n: float(np.clip(paper[n], *box[n])) for n in tr_arm.gain_names}]
    a = fastest_decay(tr_arm, w, box, starts_from=starts, **spec)
    b = fastest_decay(tr_arm, w, box, starts_from=starts, **{**_larger(spec), "maxiter": 20})
    assert a["status"] != "maxiter" and a["resolved"]
    sa, sb = decay_rate(a["rho_min"], w), decay_rate(b["rho_min"], w)
    assert abs(sa - sb) <= 0.02 * abs(sb)


def _two_cones(X):
    """min(1 + 50 |x - a|_1, 0.5 + 50 |x - b|_1), a = (0, 0), b = (0.15, -0.1): a strict local minimum at a (the other
    cone is 13 there) and the global minimum 0.5 at b, 0.15 away in the max-norm."""
    X = np.atleast_2d(X)
    return np.minimum(1 + 50 * np.abs(X).sum(1), 0.5 + 50 * np.abs(X - [0.15, -0.1]).sum(1))


def test_the_hops_leave_a_local_minimum_for_a_lower_valley():
    """From the local minimum a of two cones, a local restart stays at a; the hops' distinct valleys include b's,
    whose full restart reaches the global minimum; no hops, no restarts."""
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    x = np.zeros(2)
    stay = cma_box(_two_cones, x, lo, hi, sigma=0.01, evaluations=3000, popsize=32, seed=1)
    assert stay["f"] == pytest.approx(1.0, abs=1e-3)
    followed = hop_valleys(_two_cones, _two_cones, x, lo, hi, hops=16, sigma=0.01)
    assert followed and all(np.max(np.abs(r["x"])) > 0.05 for r in followed)  # none is a again
    best = min(followed, key=lambda r: r["f"])
    assert np.max(np.abs(best["x"] - [0.15, -0.1])) <= 1e-4 and best["f"] == pytest.approx(0.5, abs=1e-3)
    assert best["evaluations"] <= 3000 + 32
    assert hop_valleys(_two_cones, _two_cones, x, lo, hi, hops=0, sigma=0.01) == []


def test_no_hops_below_the_resolution(tr_arm):
    """T-R at pi from gains where |rho|max is below the resolution (8.4e-8 < 1e-7): the hops do not run."""
    box = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["studies"]["tr_manipulator"]["fastest_decay"]["box"]
    deep = {"kp1": 29.425183195968053, "kp2": 0.14305727781501287, "kd1": 12.848363877133616,
            "kd2": 0.022989964096766437}
    r = fastest_decay(tr_arm, math.pi, box, starts_from=[deep], candidates=0, starts=1, maxiter=1,
                      polish={"evaluations": 64, "popsize": 4, "sigma": 1e-4, "refine": 0.01, "hops": 16})
    assert not r["resolved"] and r["valleys"] == 0 and "hopped" not in r["status"]
    assert "below the engine's resolution" in r["note"]


def test_check_moduli_never_passes_a_nan_on():
    """A NaN among the check values (an engine failure) neither becomes the probe's fastest value nor hides the
    slowest: the probe takes the finite minimum, the tolerance checks count the NaN as unbounded."""
    from flexstudy.design.fastest import PROBE_POINTS, check_moduli

    f = np.full(3 * PROBE_POINTS, np.log(1e-3))
    f[0], f[1] = np.nan, np.log(1e-4)
    f[PROBE_POINTS] = np.nan
    probe, tolerant, needle = check_moduli(f, 1e-3)
    assert probe == pytest.approx(1e-4) and tolerant == np.inf and needle == pytest.approx(1e-3)


def test_the_note_names_which_stage_hit_its_evaluation_limit():
    from flexstudy.design.fastest import result_note

    assert result_note(1e-3, 1e-7, "cma: maxfevals").startswith("the polish stopped at its evaluation limit")
    assert result_note(1e-3, 1e-7, "cma: refined: maxfevals").startswith(
        "the polish's local restart stopped at its evaluation limit")
    assert result_note(1e-3, 1e-7, "cma: refined: tolfunhist") == ""
    assert result_note(1e-3, 1e-7, "cma: hopped: maxfevals").startswith(
        "a hop's local restart stopped at its evaluation limit")
    assert result_note(1e-3, 1e-7, "cma: hopped: tolfunhist") == ""
