"""Robustness of designed gains to what the arm file does not know exactly.

The papers tune the gains for one nominal arm.  Here the arm's numeric
parameters (Young's modulus, payload mass, joint drag, ... any key of
``arm.params``) are sampled from configured distributions and the *same* gains
are evaluated on every sampled arm:

* :func:`sample_parameters` draws the samples with a seeded
  :class:`numpy.random.Generator` (deterministic for a seed): ``relative: r``
  is uniform on nominal x [1 - r, 1 + r] (or, with ``distribution: normal``,
  normal with standard deviation r x nominal, truncated to the parameter's sign),
  ``range: [a, b]`` is uniform on [a, b];
* :class:`SampledArmsSystem` is the closed loop of many (arm, gains) pairs at one
  :math:`\\Omega` as one batch for the Floquet engine (the engine protocol of
  :class:`flexstudy.engine.floquet.FunctionSystem`: ``period``, ``batch``, ``P(t)``,
  ``trace(t)``, ``subset``): each sampled arm is ``dataclasses.replace(arm,
  params=...)`` (with the modal constants recomputed when ``length`` is sampled,
  the only parameter they depend on) and contributes its own
  :math:`M_L, C_L, K_L`; the batch is integrated by
  :func:`flexstudy.engine.floquet.solve_floquet` in chunks that fit a memory budget;
* :func:`robustness_samples` / :func:`robustness_summary` give |rho|max per sample
  and its statistics (probability of stability and of meeting the target,
  quantiles, the worst sample);
* :func:`robust_design` corrects the nominal design until the *worst* arm of a
  separate design sample meets the target (minimum-norm Newton in ln k, as the
  gain schedule, on :math:`\\ln\\max_s|\\rho|_{\\max,s} - \\ln\\rho_d`);
* :func:`parameter_sweep` / :func:`sweep_limits`: |rho|max versus one parameter and
  the values where the target and stability are lost (e.g. the payload a design
  tolerates).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from ..engine.armbatch import SampledArmsSystem, parameter_bounds, sampled_arm
from ..errors import ConfigError
from ..engine.floquet import solve_floquet
from .schedule import correct_gains
from .targets import decay_rate

__all__ = [
    "parameter_bounds",
    "sample_parameters",
    "sampled_arm",
    "SampledArmsSystem",
    "rho_on_arms",
    "robustness_samples",
    "robustness_summary",
    "robust_design",
    "parameter_sweep",
    "sweep_limits",
    "robustness_case",
    "engine_options",
    "clopper_pearson_upper",
    "uncertainty_box",
    "worst_case",
    "ENGINE_TOL",
]

log = logging.getLogger(__name__)

#: memory budget of the step stacks of one engine call, bytes
_MAX_BYTES = 384 * 2**20
_LIVE_STACKS = 12

#: requested accuracy of |rho|max on the sampled arms (the engine's ``tol``, as for maps and sweeps)
ENGINE_TOL = 1e-7



def engine_options(engine: dict | None, tol: float = ENGINE_TOL) -> dict:
    """Keyword arguments of :func:`flexstudy.engine.stability.floquet`: ``engine`` with ``tol`` defaulted.

    ``tol`` is dropped for an engine without an accuracy option (fixed step rule).
    """
    import inspect

    out = dict(engine or {})
    if "tol" in inspect.signature(solve_floquet).parameters:
        out.setdefault("tol", tol)
    else:
        out.pop("tol", None)
    return out


def sample_parameters(arm, parameters: dict, samples: int, seed: int, stream: int = 0) -> pd.DataFrame:
    """Draw ``samples`` parameter sets (deterministic for ``seed`` and ``stream``).

    Parameters
    ----------
    arm : ArmModel
        Supplies the nominal values.
    parameters : dict
        ``{name: {"relative": r} | {"range": [a, b]}, "distribution": "uniform" | "normal"}``.
    samples : int
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    stream : int
        Independent stream of the same seed (0: evaluation samples, 1: design samples of
        :func:`robust_design`).

    Returns
    -------
    DataFrame
        ``sample`` (0..samples-1) and one column per parameter (SI units), in sorted name order.

    Raises
    ------
    ConfigError
        For a name that is not a numeric parameter of the arm or an empty / sign-changing range.
    """
    from scipy.special import ndtr, ndtri

    rng = np.random.default_rng([int(seed), int(stream)])
    out = {"sample": np.arange(int(samples))}
    for name in sorted(parameters):
        u = dict(parameters[name])
        if name not in arm.params or isinstance(arm.params[name], bool):
            raise ConfigError(f"robustness.parameters.{name}: expected a numeric parameter of arm '{arm.name}' "
                              f"{sorted(arm.params)}; got {name!r}")
        nominal = float(arm.params[name])
        dist = u.get("distribution", "uniform")
        lo_b, strict = parameter_bounds(arm, name)
        if "range" in u:
            lo, hi = (float(v) for v in u["range"])
            if not lo < hi or lo < lo_b or (strict and lo <= lo_b):
                raise ConfigError(f"robustness.parameters.{name}.range: expected [low, high], low < high, "
                                  f"low {'>' if strict else '>='} {lo_b:g}; got {u['range']}")
            vals = rng.uniform(lo, hi, int(samples))
        elif dist == "uniform":
            r = float(u["relative"])
            if nominal == 0 or r <= 0 or (nominal * (1 - r) < lo_b or (strict and nominal * (1 - r) <= lo_b)):
                raise ConfigError(f"robustness.parameters.{name}.relative: expected r > 0 with nominal * (1 - r) "
                                  f"{'>' if strict else '>='} {lo_b:g} (nominal {nominal:g}); got {r}")
            vals = nominal * (1.0 + rng.uniform(-r, r, int(samples)))
        elif dist == "normal":
            sd = float(u["relative"]) * abs(nominal)
            if not sd > 0:
                raise ConfigError(f"robustness.parameters.{name}.relative: expected > 0 with a nonzero nominal; got {u}")
            # inverse-CDF sampling of the normal truncated to the parameter's sign
            p0 = float(ndtr((lo_b - nominal) / sd)) if math.isfinite(lo_b) else 0.0
            q = rng.uniform(0.0, 1.0, int(samples))
            vals = nominal + sd * ndtri(p0 + (1.0 - p0) * q)
            if strict:
                vals = np.maximum(vals, np.nextafter(0.0, 1.0))
        else:
            raise ConfigError(f"robustness.parameters.{name}.distribution: expected 'uniform' or 'normal'; got {dist!r}")
        out[name] = vals
    return pd.DataFrame(out)


def rho_on_arms(arm, omega: float, values: pd.DataFrame, gains, engine: dict | None = None) -> dict:
    """:math:`|\\rho|_{\\max}` of gain sets on sampled arms: every gain set on every arm.

    Parameters
    ----------
    arm : ArmModel
        The nominal arm.
    omega : float
        rad/s.
    values : DataFrame
        One row per arm, one column per sampled parameter (other columns ignored if not parameters).
    gains : dict
        ``{name: array (G,)}`` gain sets (or floats for one set).
    engine : dict, optional
        ``steps`` / ``method`` / ``tol`` overrides of the arm's numerics (``tol`` defaults to
        :data:`ENGINE_TOL`, see :func:`engine_options`).

    Returns
    -------
    dict
        ``rho_max``, ``liouville_residual``, ``steps``: arrays of shape (G, S) (gain set, arm).
    """
    engine = engine_options(engine)
    cols = [c for c in values.columns if c in arm.params]
    arms = [sampled_arm(arm, dict(zip(cols, row))) for row in values[cols].to_numpy()]
    s = len(arms)
    kp, kd = arm.gain_matrices({k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in gains.items()})
    g = kp.shape[0]
    num = arm.numerics
    m = 2 * arm.n
    # an engine with `tol` processes the batch in cache-sized chunks itself; the fixed-step engine needs
    # chunks whose (steps, B, m, m) stacks fit the memory budget
    steps_guess = int(engine.get("steps") or 2 * num["min_steps"])
    chunk = g * s if "tol" in engine else max(1, _MAX_BYTES // (_LIVE_STACKS * steps_guess * m * m * 8))
    idx_arm = np.tile(np.arange(s), g)
    idx_gain = np.repeat(np.arange(g), s)
    rho = np.empty(g * s)
    liou = np.empty(g * s)
    steps = np.empty(g * s, dtype=int)
    for lo in range(0, g * s, chunk):
        sl = slice(lo, min(lo + chunk, g * s))
        sys = SampledArmsSystem(arms, omega, idx_arm[sl], kp[idx_gain[sl]], kd[idx_gain[sl]])
        extra = {"tol": engine["tol"]} if "tol" in engine else {}
        r = solve_floquet(sys, min_steps=num["min_steps"], method=engine.get("method", num["method"]),
                          theta=num["stiffness_theta"], steps=engine.get("steps"),
                          context=f"arm '{arm.name}' (sampled parameters) at Omega = {omega:.6g} rad/s", **extra)
        rho[sl], liou[sl], steps[sl] = r.rho_max, r.liouville_residual, r.steps_used
    shape = (g, s)
    return {"rho_max": rho.reshape(shape), "liouville_residual": liou.reshape(shape), "steps": steps.reshape(shape)}


def robustness_samples(arm, omega: float, controllers: dict, values: pd.DataFrame, rho_d: float,
                       tol: float = 1e-6, engine: dict | None = None) -> pd.DataFrame:
    """|rho|max of every controller on every sampled arm.

    Parameters
    ----------
    controllers : dict
        ``{label: {gain: float}}``, e.g. ``{"designed": ..., "robust": ...}``.
    values : DataFrame
        From :func:`sample_parameters`.
    rho_d : float
        The case's target; ``meets_target`` means :math:`|\\rho|_{\\max} \\le \\rho_d +` ``tol``.

    Returns
    -------
    DataFrame
        controller, sample, the sampled parameters, rho_max, decay_rate (1/s), stable, meets_target,
        liouville_residual, steps.
    """
    labels = list(controllers)
    names = arm.gain_names
    gains = {g: np.array([float(controllers[c][g]) for c in labels]) for g in names}
    r = rho_on_arms(arm, omega, values, gains, engine)
    frames = []
    for i, label in enumerate(labels):
        df = values.copy()
        df.insert(0, "controller", label)
        rho = r["rho_max"][i]
        df["rho_max"] = rho
        df["decay_rate"] = decay_rate(rho, omega)
        df["stable"] = rho < 1.0
        df["meets_target"] = rho <= rho_d + tol
        df["liouville_residual"] = r["liouville_residual"][i]
        df["steps"] = r["steps"][i]
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def uncertainty_box(arm, parameters: dict) -> dict:
    """``{name: (low, high)}`` of a robustness block: ``range``, or nominal x [1 - r, 1 + r] (``relative``;
    for ``distribution: normal``, nominal x [1 - 3r, 1 + 3r] cut at the parameter's lower bound)."""
    out = {}
    for name in sorted(parameters):
        u = dict(parameters[name])
        nominal = float(arm.params[name])
        if "range" in u:
            out[name] = tuple(float(v) for v in u["range"])
            continue
        r = float(u["relative"]) * (3.0 if u.get("distribution", "uniform") == "normal" else 1.0)
        lo_b, strict = parameter_bounds(arm, name)
        lo, hi = sorted([nominal * (1 - r), nominal * (1 + r)])
        if lo <= lo_b:
            lo = lo_b + (abs(nominal) * 1e-6 if strict else 0.0)
        out[name] = (lo, hi)
    return out


def worst_case(arm, omega: float, gains: dict, parameters: dict, samples: pd.DataFrame, rho: np.ndarray,
               starts: int = 3, maxiter: int = 30, tol: float = ENGINE_TOL) -> dict:
    """The largest :math:`|\\rho|_{\\max}` over the uncertainty box, by gradient ascent from the worst samples.

    BFGS (:func:`flexstudy.design.fastest.bfgs_box`) on :math:`-\\ln|\\rho|_{\\max}` in the box scaled
    to [0, 1] per parameter, with the exact gradient w.r.t. the arm parameters
    (:func:`flexstudy.engine.sensitivity.rho_sensitivity`), from the ``starts`` samples of largest
    :math:`|\\rho|_{\\max}`.  The result is never below the worst sample (the ascent only accepts
    increase, and the worst sample is kept if nothing beats it).

    Parameters
    ----------
    gains : dict
        One gain set ``{gain: value}``.
    parameters : dict
        The robustness block's ``parameters`` (their box: :func:`uncertainty_box`).
    samples : DataFrame
        The sampled parameter values (:func:`sample_parameters`).
    rho : ndarray
        :math:`|\\rho|_{\\max}` of each sample with these gains.

    Returns
    -------
    dict
        ``rho_max_worst`` (>= the worst sample's), ``decay_rate_worst``, ``values`` (the parameters
        reaching it), ``at_bound`` (parameters on a bound of the box), ``worst_sample_rho``,
        ``evaluations``, ``improved`` (above the worst sample).
    """
    from ..engine.sensitivity import rho_sensitivity
    from .fastest import bfgs_box

    box = uncertainty_box(arm, parameters)
    names = sorted(box)
    lo = np.array([box[n][0] for n in names])
    hi = np.array([box[n][1] for n in names])
    rho = np.asarray(rho, dtype=float)
    order = np.argsort(-rho, kind="stable")[:max(1, int(starts))]
    U0 = np.clip((samples[names].to_numpy(dtype=float)[order] - lo) / (hi - lo), 0.0, 1.0)
    g1 = {k: float(v) for k, v in gains.items()}
    count = [0]

    def evaluate(U, gradient=True):
        P = lo + U * (hi - lo)
        s = rho_sensitivity(arm, omega, {k: np.full(U.shape[0], v) for k, v in g1.items()}, names,
                            values={n: P[:, j] for j, n in enumerate(names)}, tol=tol)
        count[0] += U.shape[0]
        f = -np.log(s.rho_max)
        g = -s.gradient * (hi - lo)[None, :] / s.rho_max[:, None]
        return f, g

    res = bfgs_box(evaluate, U0, np.zeros(len(names)), np.ones(len(names)), maxiter=maxiter, xtol=1e-6)
    b = int(np.argmin(res["f"]))
    best = float(np.exp(-res["f"][b]))
    worst_sample = float(rho[order[0]])
    if best > worst_sample:
        u = res["X"][b]
        vals = {n: float(lo[j] + u[j] * (hi[j] - lo[j])) for j, n in enumerate(names)}
    else:
        best, u = worst_sample, U0[0]
        vals = {n: float(samples[n].iloc[order[0]]) for n in names}
    at_bound = [n for j, n in enumerate(names) if u[j] <= 1e-9 or u[j] >= 1 - 1e-9]
    return {"rho_max_worst": best, "decay_rate_worst": float(decay_rate(best, omega)), "values": vals,
            "at_bound": at_bound, "worst_sample_rho": worst_sample, "evaluations": count[0] + 0,
            "improved": bool(best > worst_sample), "box": box}


def clopper_pearson_upper(failures: int, n: int, level: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper confidence bound on a probability from ``failures`` of ``n`` trials.

    :math:`p_u` solves :math:`P(\\mathrm{Bin}(n, p_u) \\le k) = 1 - \\text{level}`, i.e. the
    ``level`` quantile of :math:`\\mathrm{Beta}(k + 1, n - k)`; for :math:`k = 0`,
    :math:`1 - (1 - \\text{level})^{1/n}` (3.0e-3 for 0 of 1000 at 95 %).
    """
    from scipy.stats import beta

    k, n = int(failures), int(n)
    if n < 1 or not 0 <= k <= n or not 0 < level < 1:
        raise ConfigError(f"clopper_pearson_upper: expected 0 <= failures <= n, n >= 1, 0 < level < 1; "
                          f"got failures={failures}, n={n}, level={level}")
    return 1.0 if k == n else float(beta.ppf(level, k + 1, n - k))


def robustness_summary(samples: pd.DataFrame, parameters, rho_d: float, omega: float,
                       nominal: dict | None = None) -> pd.DataFrame:
    """One row per controller: samples, p_stable, p_meets_target, rho_max quantiles and the worst sample.

    Parameters
    ----------
    samples : DataFrame
        From :func:`robustness_samples`.
    parameters : list of str
        The sampled parameter names.
    nominal : dict, optional
        ``{controller: rho_max on the nominal arm}``.

    Returns
    -------
    DataFrame
        controller, omega, rho_d, samples, p_stable, p_meets_target, p_unstable_upper95 and
        p_misses_target_upper95 (one-sided 95 % Clopper-Pearson bounds, :func:`clopper_pearson_upper`),
        rho_max_nominal, rho_max_q05,
        rho_max_q50, rho_max_q95, rho_max_worst, decay_rate_worst, worst_sample, worst_<parameter>...
    """
    rows = []
    for label, d in samples.groupby("controller", sort=False):
        rho = d["rho_max"].to_numpy()
        w = int(np.argmax(rho))
        row = {"controller": label, "omega": float(omega), "rho_d": float(rho_d), "samples": int(len(d)),
               "p_stable": float(d["stable"].mean()), "p_meets_target": float(d["meets_target"].mean()),
               "p_unstable_upper95": clopper_pearson_upper(int((~d["stable"].astype(bool)).sum()), len(d)),
               "p_misses_target_upper95": clopper_pearson_upper(int((~d["meets_target"].astype(bool)).sum()), len(d)),
               "rho_max_nominal": float((nominal or {}).get(label, np.nan)),
               "rho_max_q05": float(np.quantile(rho, 0.05)), "rho_max_q50": float(np.quantile(rho, 0.5)),
               "rho_max_q95": float(np.quantile(rho, 0.95)), "rho_max_worst": float(rho[w]),
               "decay_rate_worst": float(decay_rate(rho[w], omega)), "worst_sample": int(d["sample"].iloc[w])}
        row.update({f"worst_{p}": float(d[p].iloc[w]) for p in parameters})
        rows.append(row)
    return pd.DataFrame(rows)


def robust_design(arm, omega: float, gains: dict, design_values: pd.DataFrame, rho_d: float, tol: float = 1e-6,
                  max_newton: int = 20, engine: dict | None = None) -> dict:
    """Gains whose worst :math:`|\\rho|_{\\max}` over the design arms equals :math:`\\rho_d`.

    Minimum-norm Newton steps in :math:`\\ln k` (:func:`flexstudy.design.schedule.correct_gains`) on
    :math:`\\ln\\max_s|\\rho|_{\\max}(k; \\text{arm}_s) - \\ln\\rho_d`, from the nominal design; every probe
    (the gain set and its forward differences on every design arm) is one batch.

    Returns
    -------
    dict
        As :func:`flexstudy.design.schedule.correct_gains`, ``rho_max`` being the worst over the design arms.
    """
    class _Worst:
        def __init__(self, r):
            self.rho_max = r["rho_max"].max(axis=1)
            self.liouville_residual = r["liouville_residual"].max(axis=1)

    return correct_gains(lambda g: _Worst(rho_on_arms(arm, omega, design_values, g, engine)), gains, rho_d,
                         tol=tol, max_newton=max_newton)


def parameter_sweep(arm, omega: float, controllers: dict, parameter: str, values, engine: dict | None = None) -> pd.DataFrame:
    """|rho|max of each controller versus one parameter (all other parameters nominal).

    Returns
    -------
    DataFrame
        controller, parameter, value, rho_max, decay_rate, liouville_residual.
    """
    vals = pd.DataFrame({parameter: np.asarray(values, dtype=float)})
    labels = list(controllers)
    gains = {g: np.array([float(controllers[c][g]) for c in labels]) for g in arm.gain_names}
    r = rho_on_arms(arm, omega, vals, gains, engine)
    frames = []
    for i, label in enumerate(labels):
        frames.append(pd.DataFrame({"controller": label, "parameter": parameter, "value": vals[parameter].to_numpy(),
                                    "rho_max": r["rho_max"][i], "decay_rate": decay_rate(r["rho_max"][i], omega),
                                    "liouville_residual": r["liouville_residual"][i]}))
    return pd.concat(frames, ignore_index=True)


def _crossing(arm, omega, gains, parameter, a, b, level, engine):
    """Parameter value in [a, b] where |rho|max crosses ``level`` (Brent on the engine)."""
    from scipy.optimize import brentq

    def f(v):
        r = rho_on_arms(arm, omega, pd.DataFrame({parameter: [v]}), gains, engine)
        return float(r["rho_max"][0, 0]) - level

    return float(brentq(f, a, b, xtol=1e-10 * max(1.0, abs(a), abs(b)), rtol=1e-10))


def sweep_limits(arm, omega: float, sweep: pd.DataFrame, controllers: dict, rho_d: float, tol: float = 1e-6,
                 engine: dict | None = None) -> pd.DataFrame:
    """The interval of a swept parameter around its nominal value where each controller keeps the target.

    For each controller: from the nominal value outward, the first sweep interval where
    :math:`|\\rho|_{\\max}` rises above ``rho_d + tol`` (resp. 1) is refined by Brent's method with the
    engine; that value is the end of the interval where the target is met (resp. the loop is stable).
    A null end means the target (stability) holds up to the end of the swept range.  If the nominal
    arm itself misses the target, both ends are the nominal value.

    Returns
    -------
    DataFrame
        controller, parameter, nominal, range_low, range_high, rho_max_nominal,
        target_met_low, target_met_high, stable_low, stable_high (SI units of the parameter).
    """
    rows = []
    param = str(sweep["parameter"].iloc[0])
    nominal = float(arm.params[param])
    for label, d in sweep.groupby("controller", sort=False):
        d = d.sort_values("value")
        v, rho = d["value"].to_numpy(), d["rho_max"].to_numpy()
        nom = rho_on_arms(arm, omega, pd.DataFrame({param: [nominal]}), controllers[label], engine)["rho_max"][0, 0]
        row = {"controller": label, "parameter": param, "nominal": nominal, "range_low": float(v.min()),
               "range_high": float(v.max()), "rho_max_nominal": float(nom)}
        vv = np.concatenate([v[v < nominal], [nominal], v[v > nominal]])
        for level, key in ((rho_d + tol, "target_met"), (1.0, "stable")):
            rr = np.concatenate([rho[v < nominal], [nom], rho[v > nominal]]) - level
            k0 = int(np.searchsorted(vv, nominal))
            if rr[k0] > 0:
                row[f"{key}_low"] = row[f"{key}_high"] = nominal
                continue
            low = high = None
            for k in range(k0, len(vv) - 1):
                if rr[k + 1] > 0:
                    high = _crossing(arm, omega, controllers[label], param, vv[k], vv[k + 1], level, engine)
                    break
            for k in range(k0, 0, -1):
                if rr[k - 1] > 0:
                    low = _crossing(arm, omega, controllers[label], param, vv[k - 1], vv[k], level, engine)
                    break
            row[f"{key}_low"], row[f"{key}_high"] = low, high
        rows.append(row)
    return pd.DataFrame(rows)


def robustness_case(arm, omega: float, rho_d: float, spec: dict, designed: dict, paper: dict | None = None,
                    tol: float = 1e-6, engine: dict | None = None, logger: logging.Logger | None = None) -> dict:
    """Every robustness output of one case (what the pipeline writes).

    Parameters
    ----------
    spec : dict
        Resolved robustness settings (:func:`flexstudy.config.resolve_robustness`): samples, seed,
        parameters, robust, design_samples, sweep, worst_case_starts (> 0: the summary also carries
        rho_max_worst_case, decay_rate_worst_case, worst_case_at_bound and worst_case_<parameter>
        from :func:`worst_case`).
    designed : dict
        The case's designed gains.
    paper : dict, optional
        The paper's gains at this Omega (evaluated in the sweep only).

    Returns
    -------
    dict
        ``samples`` (:func:`robustness_samples`), ``summary`` (:func:`robustness_summary`, with the
        gains of each controller), ``sweep`` and ``limits`` (None without a sweep), ``robust`` (the
        robust design's result or None).
    """
    logger = logger or log
    names = sorted(spec["parameters"])
    values = sample_parameters(arm, spec["parameters"], spec["samples"], spec["seed"])
    controllers = {"designed": dict(designed)}
    robust = None
    if spec["robust"]:
        dvals = sample_parameters(arm, spec["parameters"], spec["design_samples"], spec["seed"], stream=1)
        robust = robust_design(arm, omega, designed, dvals, rho_d, tol=tol, engine=engine)
        controllers["robust"] = robust["gains"]
        logger.info("robust design on %d design arms: %s, worst |rho|max = %.10g (converged %s, %d Newton steps)",
                    len(dvals), robust["gains"], robust["rho_max"], robust["converged"], robust["iterations"])
    samples = robustness_samples(arm, omega, controllers, values, rho_d, tol=tol, engine=engine)
    nom = rho_on_arms(arm, omega, pd.DataFrame({names[0]: [float(arm.params[names[0]])]}),
                      {g: [controllers[c][g] for c in controllers] for g in arm.gain_names}, engine)["rho_max"][:, 0]
    summary = robustness_summary(samples, names, rho_d, omega, nominal=dict(zip(controllers, nom)))
    for g in arm.gain_names:
        summary[g] = [float(controllers[c][g]) for c in summary["controller"]]
    if spec.get("worst_case_starts", 0):
        for col in ("rho_max_worst_case", "decay_rate_worst_case", "worst_case_at_bound"):
            summary[col] = None
        for i, c in enumerate(summary["controller"]):
            rho_c = samples.loc[samples["controller"] == c, "rho_max"].to_numpy()
            wc = worst_case(arm, omega, controllers[c], spec["parameters"], values, rho_c,
                            starts=int(spec["worst_case_starts"]))
            summary.loc[i, "rho_max_worst_case"] = wc["rho_max_worst"]
            summary.loc[i, "decay_rate_worst_case"] = wc["decay_rate_worst"]
            summary.loc[i, "worst_case_at_bound"] = ",".join(wc["at_bound"])
            for n, v in wc["values"].items():
                summary.loc[i, f"worst_case_{n}"] = v
            logger.info("%s: worst case over the box |rho|max = %.10g at %s (worst sample %.10g; %d points)", c,
                        wc["rho_max_worst"], wc["values"], wc["worst_sample_rho"], wc["evaluations"])
        summary["rho_max_worst_case"] = summary["rho_max_worst_case"].astype(float)
        summary["decay_rate_worst_case"] = summary["decay_rate_worst_case"].astype(float)
    if robust is not None:
        summary["robust_converged"] = [bool(robust["converged"]) if c == "robust" else None for c in summary["controller"]]
    for _, r in summary.iterrows():
        logger.info("%s: p_stable = %.3f, p_meets_target = %.3f, |rho|max nominal %.6g, q05/q50/q95 %.6g/%.6g/%.6g, "
                    "worst %.6g", r["controller"], r["p_stable"], r["p_meets_target"], r["rho_max_nominal"],
                    r["rho_max_q05"], r["rho_max_q50"], r["rho_max_q95"], r["rho_max_worst"])
    sweep = limits = None
    if spec.get("sweep"):
        sw = spec["sweep"]
        lo, hi = (float(v) for v in sw["range"])
        ctl = dict(controllers)
        if paper:
            ctl["paper"] = dict(paper)
        grid = np.linspace(lo, hi, int(sw.get("points", 41)))
        sweep = parameter_sweep(arm, omega, ctl, sw["parameter"], grid, engine)
        limits = sweep_limits(arm, omega, sweep, ctl, rho_d, tol=tol, engine=engine)
        for _, r in limits.iterrows():
            logger.info("%s: %s nominal %g, |rho|max %.6g; rho_d met for %s .. %s; stable for %s .. %s (swept %g .. %g)",
                        r["controller"], r["parameter"], r["nominal"], r["rho_max_nominal"], r["target_met_low"],
                        r["target_met_high"], r["stable_low"], r["stable_high"], r["range_low"], r["range_high"])
    return {"samples": samples, "summary": summary, "sweep": sweep, "limits": limits, "robust": robust}
