"""The analyses of a sweep's points: fastest decay, the nearest design on the target set, fixed gains; efforts.

Every result depends on its point only (its arm, :math:`\\Omega`, target and the sweep's
settings), never on the other points of its block: the points of a block at one
:math:`\\Omega` are evaluated in common batched engine calls (:class:`flexstudy.design.robustness.SampledArmsSystem`),
and the engine treats every batch entry on its own (its steps, its arithmetic).
The tests compare blocks of different sizes bit for bit.

**design** (the selection rule, :mod:`flexstudy.design.nearest`).  The target
:math:`|\\rho|_{\\max}(k) = \\rho_d` holds on a (G-1)-dimensional set of gains; the design of a point
is the gain set of that set inside the gain box *nearest in* :math:`\\ln k` *to the sweep's reference
gains* (``rule: nearest``: the first root of the target on a fan of rays from the reference, then
projections with the exact gradient of :math:`|\\rho|_{\\max}` from the nearest roots), or the
scaled reference gain set nearest to it (``rule: scale``).  A point that misses the target is kept
with ``converged = false`` and the reason (target below the fastest decay of the box, no ray of the
box reaches it, iteration limit, line search).

**fastest**: the smallest :math:`|\\rho|_{\\max}` in the gain box (:func:`flexstudy.design.fastest.bfgs_box`:
BFGS with the exact gradient of :math:`\\ln|\\rho|_{\\max}` in :math:`\\ln k`, from the best of the reference
gains, the design's gains when designed, and a fixed scrambled Sobol' set of the box).

**evaluate**: :math:`|\\rho|_{\\max}` and :math:`\\sigma` of fixed gains.

**efforts** (designed, fastest and evaluated points that are stable): the periodic response
(:func:`flexstudy.response.periodic.periodic_response`) and its actuator forces
(:func:`flexstudy.response.inverse.inverse_dynamics`): peak :math:`|\\tau_j|`, peak
:math:`|\\tau_j - \\tau_j^R|`, peak tip deflection :math:`|w_E|`, peak tip position error, with
the response's periodicity residual.

**validity** (every row): the model's validity measures and ``valid`` / ``invalid_reason``
(:mod:`flexstudy.validity`, the sweep's ``validity`` thresholds) from the efforts' periodic response;
a row without one is judged on :math:`K_{ee}(t)` alone.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ConfigError, FlexStudyError
from ..engine.floquet import solve_floquet
from ..engine.armbatch import SampledArmsSystem
from .spec import (ANALYSES, Sweep, arm_data_at, code_fingerprint, point_key, point_omega, point_target,
                     sweep_points)
from ..design.nearest import DESIGN_DEFAULTS, GainEngine as _Engine, nearest_design, RULES as _RULES
from .gradients import add_gradients, finish_gradient_columns, gradient_null_ok, wants_gradients
from ..design.targets import decay_rate, resolve_target
from ..validity import COLUMNS as VALIDITY_COLUMNS, NULLABLE as VALIDITY_NULLABLE, resolve_thresholds, validity_measures

__all__ = ["NULLABLE", "nearest_design", "compute_points", "compute_block", "DESIGN_DEFAULTS", "FASTEST_DEFAULTS", "EFFORT_DEFAULTS",
           "ENGINE_DEFAULTS", "read_store", "write_store"]

log = logging.getLogger(__name__)

FASTEST_DEFAULTS = {"candidates": 16, "starts": 2, "maxiter": 60, "xtol": 1e-3, "seed": 0}
EFFORT_DEFAULTS = {"points": 201, "substeps": 8}
#: requested accuracy of |rho|max (the engine's tol) for every sweep evaluation
ENGINE_DEFAULTS = {"tol": 1e-9}
#: columns that may hold nulls (not applicable to the row's analysis, or no target / no periodic response)
NULLABLE = ("rho_d", "decay_rate_d", "distance_ln", "rho_min", "decay_rate_min", "probe_decay_rate",
            "tolerant_decay_rate", "needle_decay_rate", "stationarity", "peak_tip_deflection",
            "peak_tip_error", "periodicity_residual", *[f"peak_force{j}" for j in range(1, 9)],
            *[f"peak_force_error{j}" for j in range(1, 9)], *VALIDITY_NULLABLE)
#: the fastest rows' checks and active set (flexstudy.design.fastest), on the other analyses' rows
_NOT_FASTEST = {"probe_decay_rate": np.nan, "tolerant_decay_rate": np.nan, "needle_decay_rate": np.nan,
                "active_multipliers": 0, "active_moduli": "", "stationarity": np.nan}
#: the fastest-decay search treats |rho|max below _RESOLUTION x the engine's tol as equal (not resolved)
_RESOLUTION = 100.0


def _fast_path(sw: Sweep) -> bool:
    """Whether a point's arm is the nominal arm with ``parameters`` replaced (:func:`flexstudy.design.robustness.sampled_arm`):
    a fixed-kind arm with clamped-free modes whose axes are all ``parameters.<name>``.  That arm equals the one
    :func:`flexstudy.models.arms.arm_from_dict` builds from the point's file content (tested); the schema's domain was
    checked at the axes' extremes."""
    d = sw.arm_data
    return (d.get("model") != "chain" and (d.get("modes") or {}).get("shape", "clamped_free") == "clamped_free"
            and all(a.path[:1] == ["parameters"] and len(a.path) == 2 for a in sw.axes if a.role == "parameter"))


def _arm_index(sw: Sweep, row: dict, arms: list, cache: dict, nominal) -> int:
    """Index in ``arms`` of the point's arm (built once per distinct parameter values)."""
    from ..models.arms import arm_from_dict
    from ..engine.armbatch import sampled_arm

    key = repr([float(row[a.column]) for a in sw.axes if a.role == "parameter"])
    if key not in cache:
        if _fast_path(sw):
            arm = sampled_arm(nominal, {a.path[1]: float(row[a.column]) for a in sw.axes if a.role == "parameter"})
        else:
            arm = arm_from_dict(arm_data_at(sw, row), f"{sw.arm_file} (sweep {sw.name}, point {row['point_id']})")
        arms.append(arm)
        cache[key] = len(arms) - 1
    return cache[key]


def reference_gains(sw: Sweep) -> dict:
    """The sweep's reference gain set: the design's reference, else the fastest search's, else the evaluated
    gains, else the geometric centre of the first gain box."""
    an = sw.analyses
    for key, sub in (("design", "reference"), ("fastest", "reference"), ("evaluate", "gains")):
        if key in an and sub in an[key]:
            return dict(an[key][sub])
    box = next(a["box"] for a in an.values() if "box" in a)
    return {g: math.sqrt(lo * hi) for g, (lo, hi) in box.items()}


def _fastest(engine, idx, spec, extra_starts=None):
    """The smallest |rho|max in the box per point: the best ``starts`` of the reference, the design and
    ``candidates`` Sobol points (one batched value call), then BFGS with the exact gradient of ln|rho|max in
    ln k from each (:func:`flexstudy.design.fastest.bfgs_box`), every (point, start) pair in one batch."""
    from scipy.stats import qmc

    from ..design.fastest import bfgs_box, check_moduli, check_points, min_norm_hull, result_note

    names = engine.names
    s = {**FASTEST_DEFAULTS, **spec}
    g = len(names)
    lo = np.log([float(spec["box"][n][0]) for n in names])
    hi = np.log([float(spec["box"][n][1]) for n in names])
    p = len(idx)
    fixed = []
    if "reference" in spec:
        fixed.append(np.clip(np.log([float(spec["reference"][n]) for n in names]), lo, hi))
    cand = int(s["candidates"])
    sob = lo + qmc.Sobol(d=g, scramble=True, seed=int(s["seed"])).random(cand) * (hi - lo) if cand else np.zeros((0, g))
    base = np.vstack(fixed + [sob]) if (fixed or cand) else np.zeros((0, g))
    starts = [base[None].repeat(p, 0)]
    if extra_starts is not None:
        starts.insert(0, np.clip(extra_starts, lo, hi)[:, None, :])
    S0 = np.concatenate(starts, axis=1)  # (p, s0, g)
    s0 = S0.shape[1]
    if s0 == 0:
        raise ConfigError("analyses.fastest: no start point (give `reference` or `candidates` > 0)")
    rho0, _, _ = engine(np.repeat(idx, s0), S0.reshape(-1, g))
    floor = _RESOLUTION * engine.tol  # |rho|max below this is not resolved: the objective is flat there
    with np.errstate(divide="ignore", invalid="ignore"):
        f0 = np.log(np.maximum(rho0, floor)).reshape(p, s0)
    f0 = np.where(np.isfinite(f0), f0, np.inf)
    nst = min(int(s["starts"]), s0)
    order = np.argsort(f0, axis=1, kind="stable")[:, :nst]
    X0 = np.take_along_axis(S0, order[:, :, None], axis=1).reshape(p * nst, g)
    owner = np.repeat(np.arange(p), nst)
    evals = np.full(p, s0)

    def evaluate(X, gradient, rows):
        at = idx[owner[rows]]
        np.add.at(evals, owner[rows], 1)
        if gradient:
            rho, gr, _, _, _ = engine.gradient(at, X)
        else:
            rho, _, _ = engine(at, X)
            gr = None
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.log(np.maximum(rho, floor))
        f = np.where(np.isfinite(f), f, np.inf)
        if gr is not None:  # flat below the resolution; a non-finite gradient stops that start
            gr = np.where((rho <= floor)[:, None], 0.0, gr)
            gr = np.where(np.isfinite(gr), gr, 0.0)
        return f, gr

    res = bfgs_box(evaluate, X0, lo, hi, maxiter=int(s["maxiter"]), xtol=float(s["xtol"]), indexed=True)
    Fm = np.where(np.isfinite(res["f"]), res["f"], np.inf).reshape(p, nst)
    bi = np.argmin(Fm, axis=1)
    Xb = res["X"].reshape(p, nst, g)[np.arange(p), bi]
    status = res["status"].reshape(p, nst)[np.arange(p), bi]
    # the multipliers and their gradients, each point in its own call: the sensitivity's refinement is batch-wide,
    # and a row must not depend on the other points of its block
    sens = [engine.sensitivity(idx[a:a + 1], Xb[a:a + 1]) for a in range(p)]
    rho = np.array([float(s_.rho_max[0]) for s_ in sens])
    liou = np.array([float(s_.liouville_residual[0]) for s_ in sens])
    steps = np.array([int(s_.extra["steps"][0]) for s_ in sens])
    bound = (Xb <= lo + 1e-12) | (Xb >= hi - 1e-12)
    at_bound = [",".join(n for i, n in enumerate(names) if bound[a, i]) for a in range(p)]
    # the result's checks (flexstudy.design.fastest.check_points: the probe, the tolerance and the needle checks),
    # every point's in one batched value call not counted in ``evaluations``
    P = np.stack([check_points(Xb[a], lo, hi, int(s["seed"])) for a in range(p)])  # (p, 3 PROBE_POINTS, g)
    rc, _, _ = engine(np.repeat(idx, P.shape[1]), P.reshape(-1, g))
    with np.errstate(divide="ignore", invalid="ignore"):
        fc = np.log(np.maximum(rc, floor)).reshape(p, -1)
    checks = [check_moduli(fc[a], rho[a]) for a in range(p)]
    active, moduli, stat = [], [], []
    for a in range(p):
        act = [complex(sens[a].multipliers[0, i]) for i in sens[a].active[0]]
        active.append(len(act))
        moduli.append(",".join(f"{abs(z):.10g}" for z in act))
        grads = np.asarray(sens[a].active_gradients[0]) * np.exp(Xb[a])[None, :] / rho[a]  # in ln k
        free = ~bound[a]
        stat.append(float(np.linalg.norm(min_norm_hull(grads[:, free]))) if free.any() else 0.0)
    note = [result_note(float(rho[a]), floor, str(status[a]), checks[a][0], checks[a][2]) for a in range(p)]
    return {"X": Xb, "rho": rho, "liou": liou, "steps": steps, "at_bound": at_bound, "evaluations": evals + 1,
            "iterations": res["iterations"].reshape(p, nst).max(axis=1), "note": note,
            "probe": np.array([c[0] for c in checks]), "tolerant": np.array([c[1] for c in checks]),
            "needle": np.array([c[2] for c in checks]), "active": active, "moduli": moduli, "stationarity": stat}


def _efforts(arm, omega, gains, spec):
    """Peaks of the periodic response's actuator forces, force errors and tip motion (dict), or a reason."""
    from ..response.inverse import inverse_dynamics
    from ..response.periodic import periodic_response

    s = {**EFFORT_DEFAULTS, **spec}
    try:
        resp = periodic_response(arm, omega, {k: float(v) for k, v in gains.items()}, points=int(s["points"]),
                                 substeps=int(s["substeps"]))
    except FlexStudyError as exc:
        return None, str(exc).split(": ")[-1][:200]
    inv = inverse_dynamics(arm, omega, resp)
    out = {}
    for j in range(arm.n_actuated):
        out[f"peak_force{j + 1}"] = float(np.max(np.abs(inv[f"tau{j + 1}"])))
        out[f"peak_force_error{j + 1}"] = float(np.max(np.abs(inv[f"tau{j + 1}"] - inv[f"tau{j + 1}_rigid"])))
    out["peak_tip_deflection"] = float(np.max(np.abs(inv["w_E"])))
    out["peak_tip_error"] = float(np.max(inv["d_e"]))
    out["periodicity_residual"] = float(resp.periodicity_residual)
    out["_elastic"] = resp.y[:, arm.n_actuated:]
    return out, ""


def compute_points(sw: Sweep, points: pd.DataFrame, logger: logging.Logger | None = None) -> dict:
    """Results of every analysis of the sweep at ``points`` (rows of :func:`flexstudy.sweeps.spec.sweep_points`).

    Returns
    -------
    dict
        ``{analysis: DataFrame}``, one row per point (columns: see the data contract in docs/sweeps.md).
    """
    logger = logger or log
    out = {an: [] for an in sw.analyses}
    rows = points.to_dict("records")
    for r in rows:
        r["_omega"] = point_omega(sw, r)
    by_omega = {}
    for r in rows:
        by_omega.setdefault(r["_omega"], []).append(r)
    eng_tol = float({**ENGINE_DEFAULTS, **sw.engine}["tol"])
    from ..models.arms import arm_from_dict

    nominal = arm_from_dict(sw.arm_data, sw.arm_file)
    gains0 = reference_gains(sw)
    for omega in sorted(by_omega):
        grp = by_omega[omega]
        arms, cache = [], {}
        idx = np.asarray([_arm_index(sw, r, arms, cache, nominal) for r in grp])
        names = list(arms[0].gain_names)
        eng = _Engine(arms, omega, names, eng_tol, nominal, gains0)
        targets = [point_target(sw, r) for r in grp]
        rho_d = np.array([resolve_target(t, omega, f"sweeps.{sw.name}.target")[0] if t else np.nan for t in targets])
        base = []
        for r, rd in zip(grp, rho_d):
            b = {"point_id": r["point_id"], "sample_index": int(r["sample_index"])}
            b.update({c: float(r[c]) for c in sw.columns})
            b.update(omega=float(omega), omega_over_pi=float(omega / math.pi),
                     rho_d=float(rd), decay_rate_d=float(decay_rate(rd, omega)) if np.isfinite(rd) else np.nan)
            base.append(b)
        des = fast = None
        if "design" in sw.analyses:
            rule = sw.analyses["design"].get("rule", "nearest")
            des = _RULES[rule](eng, idx, rho_d, sw.analyses["design"])
        if "fastest" in sw.analyses:
            fast = _fastest(eng, idx, sw.analyses["fastest"], extra_starts=None if des is None else des["X"])
            if des is not None:  # the reason of an unmet target uses rho_min
                for a in range(len(grp)):
                    if not des["converged"][a] and fast["rho"][a] > rho_d[a]:
                        des["reason"][a] = (f"rho_d = {rho_d[a]:.6g} is below the fastest decay of the box "
                                            f"(rho_min = {fast['rho'][a]:.6g})")
        for an in sw.analyses:
            for a, r in enumerate(grp):
                row = dict(base[a])
                if an == "design":
                    res, gains = des, dict(zip(names, np.exp(des["X"][a])))
                    row.update(gains)
                    row.update(rho_max=float(res["rho"][a]), converged=bool(res["converged"][a]),
                               reason=res["reason"][a], iterations=int(res["iterations"][a]),
                               evaluations=int(res["evaluations"][a]), steps=int(res["steps"][a]),
                               liouville_residual=float(res["liou"][a]), distance_ln=float(res["distance"][a]),
                               at_bound="")
                elif an == "fastest":
                    res, gains = fast, dict(zip(names, np.exp(fast["X"][a])))
                    row.update(gains)
                    row.update(rho_max=float(res["rho"][a]), converged=True, reason=res["note"][a],
                               iterations=int(res["iterations"][a]), evaluations=int(res["evaluations"][a]),
                               steps=int(res["steps"][a]), liouville_residual=float(res["liou"][a]),
                               distance_ln=np.nan, at_bound=res["at_bound"][a],
                               probe_decay_rate=float(decay_rate(res["probe"][a], omega)),
                               tolerant_decay_rate=float(decay_rate(res["tolerant"][a], omega)),
                               needle_decay_rate=float(decay_rate(res["needle"][a], omega)),
                               active_multipliers=int(res["active"][a]), active_moduli=res["moduli"][a],
                               stationarity=float(res["stationarity"][a]))
                else:
                    gains = {g: float(sw.analyses["evaluate"]["gains"][g]) for g in names}
                    row.update(gains)
                    row["_eval"] = True
                if an != "fastest":  # the fastest search's own columns
                    row.update(_NOT_FASTEST)
                row["_arm"] = arms[idx[a]]
                row["_gains"] = gains
                out[an].append(row)
        if "evaluate" in sw.analyses:
            ev = out["evaluate"][-len(grp):]
            X = np.log([[r["_gains"][g] for g in names] for r in ev])
            rho, liou, steps = eng(idx, X)
            for k, r in enumerate(ev):
                stable = bool(rho[k] < 1.0)
                r.update(rho_max=float(rho[k]), converged=stable,
                         reason="" if stable else f"unstable: |rho|max = {rho[k]:.6g} >= 1",
                         iterations=0, evaluations=1, steps=int(steps[k]), liouville_residual=float(liou[k]),
                         distance_ln=np.nan, at_bound="")
                del r["_eval"]
        rmin = None if fast is None else fast["rho"]
        for an in sw.analyses:
            for a, r in enumerate(out[an][-len(grp):]):
                r["decay_rate"] = float(decay_rate(r["rho_max"], omega))
                r["rho_min"] = float(rmin[a]) if rmin is not None else np.nan
                r["decay_rate_min"] = float(decay_rate(rmin[a], omega)) if rmin is not None else np.nan
        for an in sw.analyses:
            if wants_gradients(sw, an):
                add_gradients(sw, an, out[an][-len(grp):], nominal, omega, eng_tol)
        logger.info("Omega/pi = %.6g: %d points, %d engine calls", omega / math.pi, len(grp), eng.calls)
    eff = sw.efforts
    n_act = None
    thresholds = resolve_thresholds(sw.validity, f"sweeps.{sw.name}.validity")
    stiffness = {}  # K_ee(t) depends on the arm and Omega only
    for an, rows_an in out.items():
        for r in rows_an:
            arm, gains = r.pop("_arm"), r.pop("_gains")
            n_act = arm.n_actuated
            want = r["converged"] and eff.get("enabled", True)  # designed, fastest and stable evaluated gains
            vals, why = (_efforts(arm, r["omega"], gains, eff) if want else (None, ""))
            for j in range(arm.n_actuated):
                r[f"peak_force{j + 1}"] = np.nan
                r[f"peak_force_error{j + 1}"] = np.nan
            r.update(peak_tip_deflection=np.nan, peak_tip_error=np.nan, periodicity_residual=np.nan)
            elastic = vals.pop("_elastic") if vals else None
            if vals:
                r.update(vals)
            elif why:
                r["reason"] = (r["reason"] + "; " if r["reason"] else "") + f"no periodic response: {why}"
            skey = (id(arm), r["omega"])
            if skey not in stiffness:
                m = validity_measures(arm, r["omega"])
                stiffness[skey] = (arm, (m["k_ee_min"], m["k_ee_negative_fraction"]))  # the arm keeps its id
            v = validity_measures(arm, r["omega"], elastic, thresholds, stiffness[skey][1])
            r.update({k: (np.nan if v[k] is None else v[k]) for k in VALIDITY_COLUMNS})
    return {an: pd.DataFrame(rows_an) for an, rows_an in out.items()}


# -- the point store: results by point key, so that a block whose tile grew computes its new points only


def read_store(store: Path, keys) -> pd.DataFrame | None:
    """Rows of ``store`` (a folder of Parquet files with a ``point_key`` column) whose key is in ``keys``."""
    import pyarrow.parquet as pq

    store = Path(store)
    if not store.is_dir():
        return None
    keys = set(keys)
    parts = []
    for f in sorted(store.glob("*.parquet")):
        try:
            have = pq.read_table(f, columns=["point_key"]).column(0).to_pylist()
        except Exception:  # a damaged store file is ignored (its points are computed again)
            continue
        if keys & set(have):
            t = pq.read_table(f).to_pandas()
            parts.append(t[t["point_key"].isin(keys)])
    if not parts:
        return None
    df = pd.concat(parts, ignore_index=True)
    return df.drop_duplicates(["analysis", "point_key"], keep="first")


def write_store(store: Path, df: pd.DataFrame) -> None:
    """Add the rows ``df`` (with ``analysis`` and ``point_key``) to the store, atomically, under a content name."""
    import hashlib

    from ..io import write_parquet

    if df.empty:
        return
    name = hashlib.sha256("\n".join(sorted(df["analysis"] + ":" + df["point_key"])).encode()).hexdigest()[:20]
    path = Path(store) / f"{name}.parquet"
    if not path.exists():
        df = df.sort_values(["analysis", "point_key"], kind="stable")
        write_parquet(df, path, allow_null=NULLABLE, null_ok=gradient_null_ok(df))


def _order(df: pd.DataFrame, sw: Sweep) -> pd.DataFrame:
    return df.sort_values(sw.columns + ["sample_index", "point_id"], kind="stable").reset_index(drop=True)


def compute_block(sw: Sweep, point_ids, store: Path | None = None, logger: logging.Logger | None = None) -> dict:
    """Results of one block: ``{analysis: DataFrame}`` sorted by the axis values, with ``point_key``.

    Points whose key is in ``store`` are taken from it; the others are computed and added to it.
    """
    logger = logger or log
    pts = sweep_points(sw)
    pts = pts[pts["point_id"].isin(set(point_ids))].copy()
    if len(pts) != len(set(point_ids)):
        raise ConfigError(f"sweeps.{sw.name}: {len(set(point_ids)) - len(pts)} point id(s) of the block are not "
                          "points of the sweep")
    fp = code_fingerprint()
    pts["point_key"] = [point_key(sw, r, fp) for r in pts.to_dict("records")]
    stored = read_store(store, pts["point_key"]) if store is not None else None
    have = set()
    if stored is not None:
        full = stored.groupby("point_key")["analysis"].nunique()
        have = set(full.index[full == len(sw.analyses)])
    todo = pts[~pts["point_key"].isin(have)]
    logger.info("block of %d points: %d from the store, %d to compute", len(pts), len(pts) - len(todo), len(todo))
    results = {}
    if len(todo):
        fresh = compute_points(sw, todo.drop(columns=[c for c in todo.columns if c.startswith("tile_")]), logger)
        keymap = dict(zip(todo["point_id"], todo["point_key"]))
        new = []
        for an, df in fresh.items():
            df.insert(0, "point_key", df["point_id"].map(keymap))
            df.insert(0, "analysis", an)
            new.append(df)
        new = pd.concat(new, ignore_index=True)
        if store is not None:
            write_store(store, new)
    else:
        new = None
    parts = [p for p in (stored[stored["point_key"].isin(have)] if stored is not None else None, new) if p is not None]
    allrows = pd.concat(parts, ignore_index=True)
    for an in ANALYSES:
        if an in sw.analyses:
            df = finish_gradient_columns(sw, an, allrows[allrows["analysis"] == an].drop(columns=["analysis"]))
            df = df.dropna(axis=1, how="all") if df.empty else df
            results[an] = _order(df, sw)
    results["_computed"] = len(todo)
    return results
