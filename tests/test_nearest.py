"""The nearest rule (flexstudy.design.nearest) against a brute force over the gain box.

The brute force knows nothing of rays or projections: it evaluates |rho|max on a 61 x 61 grid of the
box in ln k (the engine's plain single-arm path, flexstudy.engine.stability.floquet), finds every grid
edge where ln|rho|max - ln rho_d changes sign, puts the root of each edge to 1e-10 by bisection, and
takes the nearest of these points of the target set.  Every such point is on the target and inside
the box, so the rule's design may not be farther than the nearest of them (by more than 1e-6 in ln k).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from conftest import ARMS_DIR
from flexstudy.design.nearest import GainEngine, nearest_design, nearest_on_target, scale_on_target
from flexstudy.design.targets import rho_from_decay_rate
from flexstudy.engine.stability import floquet
from flexstudy.models.arms import arm_from_dict, read_yaml
from flexstudy.sweeps.spec import resolve_sweep

ROOT = ARMS_DIR.parent.parent
SWEEPS = ROOT / "config" / "sweeps.yaml"
GRID = 61


def _sweep(name):
    return resolve_sweep(name, read_yaml(SWEEPS)["sweeps"][name], source=str(SWEEPS), root=ROOT)


def _f(arm, omega, rho_d, X):
    r = floquet(arm, omega, {"kp1": np.exp(X[:, 0]), "kd1": np.exp(X[:, 1])}, tol=1e-10)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.log(np.asarray(r.rho_max, dtype=float)) - math.log(rho_d)
    return np.where(np.isfinite(f), f, 50.0)


def _brute_force(arm, omega, rho_d, lo, hi, xref):
    """Distance in ln k from xref to the nearest target point found on the grid edges of the box."""
    u = [np.linspace(lo[i], hi[i], GRID) for i in range(2)]
    A, B = np.meshgrid(u[0], u[1], indexing="ij")
    F = _f(arm, omega, rho_d, np.stack([A.ravel(), B.ravel()], axis=1)).reshape(GRID, GRID)
    a, b = [], []
    for axis in (0, 1):
        s0 = F[:-1, :] if axis == 0 else F[:, :-1]
        s1 = F[1:, :] if axis == 0 else F[:, 1:]
        i, j = np.nonzero(np.sign(s0) != np.sign(s1))
        i1, j1 = (i + 1, j) if axis == 0 else (i, j + 1)
        a.append(np.stack([A[i, j], B[i, j]], axis=1))
        b.append(np.stack([A[i1, j1], B[i1, j1]], axis=1))
    a, b = np.vstack(a), np.vstack(b)
    assert len(a), "the brute force found no point of the target set"
    fa = _f(arm, omega, rho_d, a)
    for _ in range(36):  # bisection of every edge at once: 2^-36 of an edge of ~0.13 is ~2e-12
        m = 0.5 * (a + b)
        fm = _f(arm, omega, rho_d, m)
        left = np.sign(fm) == np.sign(fa)
        a = np.where(left[:, None], m, a)
        fa = np.where(left, fm, fa)
        b = np.where(left[:, None], b, m)
    roots = 0.5 * (a + b)
    d = np.linalg.norm(roots - xref, axis=1)
    return float(d.min()), roots[np.argmin(d)]


def _random_points(n, seed):
    sw = _sweep("single_link_length_payload")
    rng = np.random.default_rng(seed)
    pts = []
    for _ in range(n):
        pts.append((float(rng.uniform(0.6, 1.2)), float(rng.uniform(0.0, 0.5)), float(rng.choice([2, 4, 6, 8, 10, 12]))))
    return sw, pts


@pytest.mark.parametrize("block", range(3))
def test_nearest_is_the_nearest_point_of_the_target_set_in_the_box(block):
    """30 random points of the single-link sweep (3 blocks of 10): no target point of the brute force is nearer."""
    sw, pts = _random_points(30, seed=2026)
    spec = sw.analyses["design"]
    names = ["kp1", "kd1"]
    lo = np.log([spec["box"][g][0] for g in names])
    hi = np.log([spec["box"][g][1] for g in names])
    xref = np.log([spec["reference"][g] for g in names])
    worse = []
    for length, payload, w_pi in pts[10 * block:10 * block + 10]:
        data = copy.deepcopy(sw.arm_data)
        data["parameters"].update(length=length, payload_mass=payload)
        arm = arm_from_dict(data, f"{sw.arm_file} at length {length}, payload {payload}")
        omega = w_pi * math.pi
        rho_d = float(rho_from_decay_rate(-3.0, omega))
        des = nearest_design(arm, omega, rho_d, spec)
        d_bf, x_bf = _brute_force(arm, omega, rho_d, lo, hi, xref)
        if not des["converged"]:
            worse.append((length, payload, w_pi, "not converged", des["reason"], d_bf))
            continue
        assert abs(des["rho_max"] - rho_d) <= spec.get("tol", 1e-6)
        if des["distance_ln"] > d_bf + 1e-6:
            worse.append((length, payload, w_pi, des["distance_ln"], d_bf, x_bf))
    assert not worse, worse


def test_nearest_does_not_move_with_the_ray_budget():
    """Twice the rays and points per ray give the same design (to the rule's own tolerances)."""
    sw, pts = _random_points(6, seed=7)
    spec = sw.analyses["design"]
    for length, payload, w_pi in pts:
        data = copy.deepcopy(sw.arm_data)
        data["parameters"].update(length=length, payload_mass=payload)
        arm = arm_from_dict(data, "x")
        omega = w_pi * math.pi
        rho_d = float(rho_from_decay_rate(-3.0, omega))
        a = nearest_design(arm, omega, rho_d, spec)
        b = nearest_design(arm, omega, rho_d, {**spec, "rays": 64, "ray_points": 32, "candidates": 6})
        assert a["converged"] and b["converged"]
        assert a["distance_ln"] == pytest.approx(b["distance_ln"], abs=1e-6)
        for g in ("kp1", "kd1"):
            assert a["gains"][g] == pytest.approx(b["gains"][g], rel=1e-4)


def test_the_issue_point_finds_the_nearer_design():
    """Length 0.9 m, payload 0.5 kg, 8 pi, sigma_d = -3 1/s: the stationary point at ln-distance ~0.40 is
    not the nearest; a point of the target set at ~0.14 is (brute force above)."""
    sw = _sweep("single_link_length_payload")
    data = copy.deepcopy(sw.arm_data)
    data["parameters"].update(length=0.9, payload_mass=0.5)
    arm = arm_from_dict(data, "x")
    omega = 8 * math.pi
    rho_d = float(rho_from_decay_rate(-3.0, omega))
    spec = sw.analyses["design"]
    des = nearest_design(arm, omega, rho_d, spec)
    names = ["kp1", "kd1"]
    d_bf, _ = _brute_force(arm, omega, rho_d, np.log([spec["box"][g][0] for g in names]),
                           np.log([spec["box"][g][1] for g in names]), np.log([spec["reference"][g] for g in names]))
    assert des["converged"] and des["distance_ln"] <= d_bf + 1e-6 and des["distance_ln"] < 0.2


def test_nearest_converges_on_the_four_gain_chain_and_is_nearer_than_the_scaled_reference():
    """RR arm with a flexible link 2 (the chain sweep): the nearest rule converges at points of the sweep,
    and its design is never farther than the scale rule's (a point of the same target set in the box)."""
    sw = _sweep("rr_link2_length_payload")
    spec = {**sw.analyses["design"], "rule": "nearest"}
    rng = np.random.default_rng(3)
    pts = [(float(rng.uniform(0.3, 0.7)), float(rng.uniform(0.0, 0.2))) for _ in range(2)]
    for w_pi in (1.0, 2.0):
        arms = []
        for length, mass in pts:
            data = copy.deepcopy(sw.arm_data)
            data["chain"][1]["body"]["length"] = length
            data["chain"][1]["body"]["payload"]["mass"] = mass
            arms.append(arm_from_dict(data, f"chain at {length}, {mass}"))
        names = list(arms[0].gain_names)
        omega = w_pi * math.pi
        eng = GainEngine(arms, omega, names, 1e-7, arm_from_dict(sw.arm_data, "nominal"), spec["reference"])
        idx = np.arange(len(arms))
        rho_d = np.full(len(arms), 0.5)
        near = nearest_on_target(eng, idx, rho_d, spec)
        scale = scale_on_target(eng, idx, rho_d, spec)
        assert near["converged"].all(), near["reason"]
        assert np.all(np.abs(near["rho"] - 0.5) <= spec["tol"])
        ok = scale["converged"]
        assert np.all(near["distance"][ok] <= scale["distance"][ok] + 1e-6)


def test_gain_sensitivity_of_a_batch_of_arms_equals_each_arm_alone():
    """The batched gradient (several arms in one batch, flexstudy.engine.sensitivity.gain_sensitivity) against
    rho_sensitivity of each arm alone (its affine single-arm path), and against central differences."""
    from flexstudy.engine.sensitivity import gain_sensitivity, rho_sensitivity

    sw = _sweep("single_link_length_payload")
    arms, data = [], []
    for length, payload in ((0.7, 0.1), (1.1, 0.4), (0.9, 0.0)):
        d = copy.deepcopy(sw.arm_data)
        d["parameters"].update(length=length, payload_mass=payload)
        arms.append(arm_from_dict(d, "x"))
        data.append(d)
    K = np.array([[20.0, 6.0], [150.0, 2.0], [3.0, 40.0]])
    omega = 6 * math.pi
    s = gain_sensitivity(arms, omega, np.arange(3), K, ["kp1", "kd1"], tol=1e-11)
    for b in range(3):
        one = rho_sensitivity(arms[b], omega, {"kp1": K[b:b + 1, 0], "kd1": K[b:b + 1, 1]}, ["kp1", "kd1"], tol=1e-11)
        assert s.rho_max[b] == pytest.approx(one.rho_max[0], rel=1e-9)
        assert s.gradient[b] == pytest.approx(one.gradient[0], rel=1e-6)
        for j in range(2):
            h = 1e-4 * K[b, j]
            up, dn = K[b].copy(), K[b].copy()
            up[j] += h
            dn[j] -= h
            r = floquet(arms[b], omega, {"kp1": np.array([up[0], dn[0]]), "kd1": np.array([up[1], dn[1]])},
                        tol=1e-12).rho_max
            assert s.gradient[b, j] == pytest.approx((r[0] - r[1]) / (2 * h), rel=1e-5)
