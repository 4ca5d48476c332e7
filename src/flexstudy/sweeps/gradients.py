"""Local sensitivities of a sweep's rows: :math:`\\partial\\sigma/\\partial p` along the arm-parameter axes.

With ``analyses.<analysis>.gradients: true`` every row of that analysis gets, for each axis of
the sweep over an arm parameter :math:`p` (column ``<c>``),

* ``dsigma_d<c>``: :math:`\\partial\\sigma/\\partial p` (1/s per unit of the axis), with
  :math:`\\sigma = \\ln|\\rho|_{\\max}/T`, :math:`T = 2\\pi/\\Omega`, so
  :math:`\\partial\\sigma/\\partial p = (\\partial|\\rho|_{\\max}/\\partial p)/(|\\rho|_{\\max}T)`;
* ``drho_max_d<c>``: :math:`\\partial|\\rho|_{\\max}/\\partial p` (1 per unit of the axis);

and ``gradient_simple``, ``gradient_error``, ``gradient_reason``.  The derivative is the partial
one at the row's final gains held fixed (the designed gains of ``design``, the fastest gains of
``fastest``, the fixed gains of ``evaluate``): how a change of the arm detunes that controller.
It is :func:`flexstudy.engine.sensitivity.rho_sensitivity` (the exact derivative of the
engine's discrete monodromy matrix, Richardson-controlled to ``rtol = 1e-7``), at the sweep's
engine ``tol``, computed for each row on its own (one call per row), so a row's gradient is a
function of its point alone, like the rest of the row.

``gradient_simple`` is true where the largest multiplier (or complex pair) is simple, so the
columns are the gradient of :math:`\\sigma`; where several distinct multipliers share
:math:`|\\rho|_{\\max}` (within :data:`flexstudy.engine.sensitivity.ACTIVE_RTOL`), :math:`\\sigma`
is not differentiable and the columns hold the gradient of one of them (one element of the
active set).  ``gradient_error`` is the largest over the axes of the Richardson error estimate
of :math:`\\partial|\\rho|_{\\max}/\\partial p` relative to the derivative itself (the same relative
error as that of :math:`\\partial\\sigma/\\partial p`; 0 where the estimate is 0).

Where no gradient is computed the numeric columns are null, ``gradient_simple`` is false and
``gradient_reason`` says why (a design that did not converge, a fastest decay below the engine's
resolution, a non-finite :math:`|\\rho|_{\\max}`, an engine error); where the derivatives missed
``rtol`` the values are kept and ``gradient_reason`` says so.  An empty ``gradient_reason`` is a
gradient to ``gradient_error``.  Omega axes get no column: a change of :math:`\\Omega` changes the
period and the reference motion :math:`q(t)` of the closed loop, which
:func:`~flexstudy.engine.sensitivity.rho_sensitivity` does not differentiate (its parameters are
gains and arm-file values).  Target axes get none either: they do not enter the closed loop.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..errors import ConfigError, FlexStudyError

__all__ = ["GRADIENT_PREFIX", "gradient_axes", "gradient_columns", "wants_gradients", "row_gradients",
           "add_gradients", "gradient_null_ok", "finish_gradient_columns", "check_gradient_spec", "dgsm_derivatives"]

#: column prefix of the derivative of each output (``<prefix><axis column>``)
GRADIENT_PREFIX = {"decay_rate": "dsigma_d", "rho_max": "drho_max_d"}
#: the outputs whose derivatives the gradient columns hold (DGSM needs one of these)
GRADIENT_OUTPUTS = tuple(GRADIENT_PREFIX)
_FLAGS = ("gradient_simple", "gradient_error", "gradient_reason")
#: |rho|max below this multiple of the engine's tol is not resolved (the fastest search's floor)
_RESOLUTION = 100.0


def gradient_axes(sw) -> list:
    """The axes of ``sw`` with a derivative column: those over an arm parameter, in the sweep's order."""
    return [a for a in sw.axes if a.role == "parameter"]


def wants_gradients(sw, analysis: str) -> bool:
    """Whether ``analyses.<analysis>.gradients`` is on."""
    return bool((sw.analyses.get(analysis) or {}).get("gradients", False))


def gradient_columns(sw, analysis: str | None = None) -> list:
    """The gradient columns of a sweep's rows (of ``analysis``: [] when its gradients are off), in their order."""
    if analysis is not None and not wants_gradients(sw, analysis):
        return []
    cols = [f"{GRADIENT_PREFIX[o]}{a.column}" for o in ("decay_rate", "rho_max") for a in gradient_axes(sw)]
    return cols + list(_FLAGS)


def check_gradient_spec(sw, where: str, source: str) -> None:
    """``analyses.<a>.gradients`` is a boolean; ``sensitivity.dgsm`` is a boolean and, when true, has what it needs.

    Raises
    ------
    ConfigError
        Naming the file and the key.
    """
    for an, spec in sw.analyses.items():
        if "gradients" in spec and not isinstance(spec["gradients"], bool):
            raise ConfigError(f"{source}: {where}.analyses.{an}.gradients: expected true or false; got "
                              f"{spec['gradients']!r}")
    sens = sw.sensitivity
    if not sens or "dgsm" not in sens:
        return
    w = f"{source}: {where}.sensitivity.dgsm"
    if not isinstance(sens["dgsm"], bool):
        raise ConfigError(f"{w}: expected true or false; got {sens['dgsm']!r}")
    if not sens["dgsm"]:
        return
    an = sens.get("analysis")
    if an != "evaluate":
        raise ConfigError(f"{w}: DGSM needs `sensitivity.analysis: evaluate` (fixed gains: the gradient columns are "
                          f"then the outputs' derivatives; a design's or fastest decay's gains move with the point); "
                          f"got {an!r}")
    if an not in sw.analyses or not wants_gradients(sw, an):
        raise ConfigError(f"{w}: DGSM needs the gradients of its analysis; set `{where}.analyses.{an}.gradients: true`")
    bad = [o for o in sens.get("outputs", []) if o not in GRADIENT_OUTPUTS]
    if bad:
        raise ConfigError(f"{w}: DGSM is defined for the outputs {list(GRADIENT_OUTPUTS)} (their derivatives are "
                          f"columns); got {bad}")
    other = [a.name for a in sw.sampled_axes if a.role != "parameter"]
    if other:
        raise ConfigError(f"{w}: every sampled axis needs a derivative column, and only arm-parameter axes have one; "
                          f"got {other}")


def dgsm_derivatives(sw, outputs) -> dict:
    """``{output: {axis column: derivative column}}`` of the sampled axes
    (:func:`flexstudy.sweeps.dataset.dgsm_indices`)."""
    return {o: {a.column: f"{GRADIENT_PREFIX[o]}{a.column}" for a in sw.sampled_axes} for o in outputs}


def row_gradients(arm, arm_data: dict, omega: float, gains: dict, axes, values: dict, tol: float) -> dict:
    """The gradient columns of one row (module notes): one :func:`~flexstudy.engine.sensitivity.rho_sensitivity` call.

    Parameters
    ----------
    arm : ArmModel
        The sweep's nominal arm (its file unchanged).
    arm_data : dict
        The arm file's content.
    omega : float
        rad/s.
    gains : dict
        ``{gain: value}`` of the row.
    axes : list of Axis
        The arm-parameter axes (:func:`gradient_axes`).
    values : dict
        ``{axis column: value}`` at the row.
    tol : float
        The sweep engine's accuracy of :math:`|\\rho|_{\\max}`.

    Returns
    -------
    dict
        ``dsigma_d<c>``, ``drho_max_d<c>`` per axis, ``gradient_simple``, ``gradient_error``, ``gradient_reason``.
    """
    from ..engine.sensitivity import DERIVATIVE_RTOL, rho_sensitivity

    names = [a.name for a in axes]
    try:
        s = rho_sensitivity(arm, float(omega), {g: [float(v)] for g, v in gains.items()}, names,
                            values={a.name: [float(values[a.column])] for a in axes}, arm_data=arm_data, tol=tol)
    except FlexStudyError as exc:
        return empty_gradients(axes, f"no gradient: {str(exc)[-200:]}")
    rho = float(s.rho_max[0])
    grad = np.asarray(s.gradient[0], dtype=float)
    err = np.asarray(s.gradient_error[0], dtype=float)
    if not (np.isfinite(rho) and rho > 0 and np.all(np.isfinite(grad))):
        return empty_gradients(axes, f"no gradient: |rho|max = {rho:.6g} or its derivatives are not finite")
    period = 2.0 * math.pi / float(omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(err > 0, err / np.maximum(np.abs(grad), np.finfo(float).tiny), 0.0)
    rel = float(np.max(np.minimum(rel, np.finfo(float).max)))
    out = {}
    for a, d in zip(axes, grad):
        out[f"{GRADIENT_PREFIX['decay_rate']}{a.column}"] = float(d / (rho * period))
    for a, d in zip(axes, grad):
        out[f"{GRADIENT_PREFIX['rho_max']}{a.column}"] = float(d)
    reason = "" if bool(s.converged[0]) else (f"the derivatives missed rtol = {DERIVATIVE_RTOL:g} after the "
                                               f"refinements (gradient_error {rel:.2g})")
    out.update(gradient_simple=bool(s.simple[0]), gradient_error=rel, gradient_reason=reason)
    return out


def empty_gradients(axes, reason: str) -> dict:
    """The gradient columns of a row without a gradient: nulls, ``gradient_simple`` false and the reason."""
    out = {f"{GRADIENT_PREFIX[o]}{a.column}": np.nan for o in ("decay_rate", "rho_max") for a in axes}
    out.update(gradient_simple=False, gradient_error=np.nan, gradient_reason=reason)
    return out


def add_gradients(sw, analysis: str, rows: list, nominal, omega: float, tol: float) -> None:
    """Add the gradient columns to the ``rows`` (dicts of :func:`flexstudy.sweeps.compute.compute_points` with
    their ``_gains``, ``rho_max`` and ``converged``) of ``analysis`` at one Omega, each row on its own."""
    axes = gradient_axes(sw)
    for r in rows:
        rho = r["rho_max"]
        if not axes:
            r.update(empty_gradients(axes, "the sweep has no arm-parameter axis"))
        elif analysis == "design" and not r["converged"]:
            r.update(empty_gradients(axes, "no designed gains: the design did not converge"))
        elif not (np.isfinite(rho) and rho > 0):
            r.update(empty_gradients(axes, f"no gradient: |rho|max = {rho!r} is not finite and > 0"))
        elif analysis == "fastest" and rho < _RESOLUTION * tol:
            r.update(empty_gradients(axes, f"|rho|max below the engine's resolution ({_RESOLUTION * tol:.0e}): "
                                           "the gradient is not resolved"))
        else:
            r.update(row_gradients(nominal, sw.arm_data, omega, r["_gains"], axes, r, tol))


def gradient_null_ok(df: pd.DataFrame) -> pd.DataFrame | None:
    """Cells of ``df`` allowed to be null (:func:`flexstudy.io.write_parquet`'s ``null_ok``): the gradient columns
    of rows with a ``gradient_reason`` (or without the column: an analysis without gradients in a mixed table)."""
    if "gradient_reason" not in df.columns:
        return None
    why = df["gradient_reason"]
    ok = why.isna() | (why.astype(str) != "")
    cols = [c for c in df.columns if c.startswith(tuple(GRADIENT_PREFIX.values())) or c == "gradient_error"]
    return pd.DataFrame({c: ok for c in cols}, index=df.index)


def finish_gradient_columns(sw, analysis: str, df: pd.DataFrame) -> pd.DataFrame:
    """The rows of one analysis from a table of several: without the gradient columns where the analysis has none,
    with ``gradient_simple`` a bool column where it has them."""
    if not wants_gradients(sw, analysis):
        return df.drop(columns=[c for c in gradient_columns(sw) if c in df.columns])
    if "gradient_simple" in df.columns:
        df = df.assign(gradient_simple=df["gradient_simple"].astype(bool))
    return df

