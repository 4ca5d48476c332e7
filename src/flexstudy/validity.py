"""Whether a result lies inside its model's validity: the model's own measures over the period.

The linear periodic models of both papers assume a small elastic deflection about the
fundamental (rigid) motion and a stable elastic stiffness.  Every result that carries a
periodic response or a design reports, over one period :math:`T = 2\\pi/\\Omega`:

``k_ee_min`` (N/m)
    :math:`\\min_t \\lambda_{\\min}(K_{ee}(t))`, the smallest eigenvalue of the elastic block of
    the linearized stiffness :math:`K_L(t)` as the arm's model computes it: for the single
    link without geometric stiffening :math:`EI\\,k^* - \\dot q_a^2 m_{ee}` (eq. 34; spin
    softening), with it :math:`EI\\,k^* - \\dot q_a^2 m_{ee} + K_g(t)` (the centrifugal and
    tangential-gravity axial force).  It depends on the arm and :math:`\\Omega` only, not on
    the gains.
``k_ee_negative_fraction``
    The share of the period in which :math:`K_{ee}(t)` is not positive definite.
``peak_deflection_ratio``
    :math:`\\max_t |w(l, t)|/l` of the periodic response, the largest over the flexible links.
``peak_root_stress`` (Pa)
    :math:`\\max_t E\\,c\\,|w''(0, t)|`, :math:`w''(0,t) = \\sum_i X_i''(0)\\,q_{ei}(t)`: the
    bending stress at the clamped root (the largest bending moment of a clamped-free beam
    under its inertia load), with :math:`c` the outer-fibre distance ``section_height``/2 of
    the arm file, by default that of a solid rectangular section of the file's A and I,
    :math:`c = \\sqrt{3I/A}` (from :math:`I = bh^3/12`, :math:`A = bh`).
``stress_ratio``
    ``peak_root_stress`` / ``yield_strength`` where the arm file gives ``yield_strength``
    (Pa), else null.
``valid``, ``invalid_reason``
    ``valid`` is true when :math:`K_{ee}` is positive definite throughout the period,
    ``peak_deflection_ratio <= deflection_ratio`` and ``stress_ratio <= stress_ratio`` (when
    known); ``invalid_reason`` names every failed check with its value ("" when valid).  A row
    without a periodic response (no stable loop, or an analysis that computes none) is judged
    on :math:`K_{ee}` alone, its deflection and stress columns null.

The thresholds are stated once, in :data:`THRESHOLDS`; a config overrides them with a
``validity`` block (:func:`resolve_thresholds`).

References
----------
Kane, T. R., Ryan, R. R., Banerjee, A. K. (1987). Dynamics of a cantilever beam attached to a
moving base. J. Guidance, Control, and Dynamics 10(2), 139-151.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ["THRESHOLDS", "COLUMNS", "NULLABLE", "STIFFNESS_POINTS", "RESPONSE_DEFAULTS", "Section",
           "resolve_thresholds", "sections", "stiffness_history", "validity_measures", "validity_of_response",
           "validity_of_table", "judge", "as_row", "with_stiffness_validity"]

#: the validity thresholds (dimensionless, each in (0, 1]): the largest peak tip deflection over the
#: link length, and the largest peak root bending stress over the yield strength (where known)
THRESHOLDS = {"deflection_ratio": 0.1, "stress_ratio": 1.0}
#: the columns every result with a periodic response or a design carries, in order
COLUMNS = ("k_ee_min", "k_ee_negative_fraction", "peak_deflection_ratio", "peak_root_stress", "stress_ratio",
           "valid", "invalid_reason")
#: the validity columns that may hold nulls (no periodic response; no yield strength)
NULLABLE = ("peak_deflection_ratio", "peak_root_stress", "stress_ratio")
#: uniform time nodes over [0, T) on which K_ee(t) is evaluated
STIFFNESS_POINTS = 4096
#: the periodic response of a design row's validity (:func:`flexstudy.response.periodic.with_validity`): output points over [0, T]
#: and Magnus steps between them (raised by the engine's stiffness rule), as the sweeps' efforts
RESPONSE_DEFAULTS = {"points": 201, "substeps": 8}


def resolve_thresholds(spec: dict | None = None, where: str = "validity") -> dict:
    """The validity thresholds: :data:`THRESHOLDS` updated by ``spec``.

    Parameters
    ----------
    spec : dict, optional
        ``{"deflection_ratio": float, "stress_ratio": float}``, any subset.
    where : str
        The key path of ``spec``, for messages.

    Raises
    ------
    ConfigError
        For an unknown key or a threshold that is not a number in (0, 1].
    """
    spec = dict(spec or {})
    out = dict(THRESHOLDS)
    for k, v in spec.items():
        if k not in THRESHOLDS:
            raise ConfigError(f"{where}: expected keys among {sorted(THRESHOLDS)}; got {k!r}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < float(v) <= 1.0:
            raise ConfigError(f"{where}.{k}: expected a number in (0, 1]; got {v!r}")
        out[k] = float(v)
    return out


@dataclass(frozen=True)
class Section:
    """One flexible link's data for the validity measures.

    Attributes
    ----------
    name : str
        ``link`` (the fixed kinds) or ``link<k>`` (a chain's body k).
    length : float
        l, m.
    youngs_modulus : float
        E, Pa.
    outer_fibre : float
        c, m.
    yield_strength : float or None
        Pa.
    columns : ndarray of int
        Positions of the link's modal coordinates among the elastic coordinates.
    X_tip, X_root_curvature : ndarray
        :math:`X_i(l)` and :math:`X_i''(0)` (1/m^2) of the link's modes.
    """

    name: str
    length: float
    youngs_modulus: float
    outer_fibre: float
    yield_strength: float | None
    columns: np.ndarray
    X_tip: np.ndarray
    X_root_curvature: np.ndarray


def _outer_fibre(data: dict, where: str) -> float:
    h = data.get("section_height")
    if h is None:
        return math.sqrt(3.0 * float(data["second_moment"]) / float(data["area"]))
    if not float(h) > 0:
        raise ConfigError(f"{where}.section_height: expected a height > 0 m; got {h!r}")
    return 0.5 * float(h)


def _yield(data: dict, where: str):
    y = data.get("yield_strength")
    if y is None:
        return None
    if isinstance(y, bool) or not isinstance(y, (int, float)) or not float(y) > 0:
        raise ConfigError(f"{where}.yield_strength: expected a strength > 0 Pa; got {y!r}")
    return float(y)


def sections(arm) -> list:
    """The :class:`Section` of every flexible link of ``arm``.

    Raises
    ------
    ConfigError
        For a ``section_height`` <= 0 or a ``yield_strength`` <= 0 (direct callers; the arm
        schema rejects both first).
    """
    if arm.kind == "chain":
        out = []
        for k, mc in arm.body_modes.items():
            body = arm.chain[k - 1]["body"]
            where = f"{arm.source}: chain[{k - 1}].body"
            cols = np.flatnonzero(arm.modes.body == k)
            out.append(Section(f"link{k}", float(body["length"]), float(body["youngs_modulus"]),
                               _outer_fibre(body, where), _yield(body, where), cols, np.asarray(mc.X_tip),
                               np.asarray(mc.shape_values(np.array([0.0]), 2))[:, 0]))
        return out
    p = arm.params
    where = f"{arm.source}: parameters"
    md = arm.modes
    return [Section("link", float(p["length"]), float(p["youngs_modulus"]), _outer_fibre(p, where), _yield(p, where),
                    np.arange(md.n_modes), np.asarray(md.X_tip),
                    np.asarray(md.shape_values(np.array([0.0]), 2))[:, 0])]


def stiffness_history(arm, omega: float, points: int = STIFFNESS_POINTS):
    """:math:`\\lambda_{\\min}(K_{ee}(t))` on ``points`` uniform nodes of [0, T).

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s.
    points : int

    Returns
    -------
    t : ndarray (points,)
        s.
    lam : ndarray (points,)
        N/m (the modal coordinates are in m).
    """
    t = np.arange(points) * (2.0 * math.pi / float(omega) / points)
    K = arm.linear_matrices(t, float(omega))[2]
    a = arm.n_actuated
    kee = K[:, a:, a:]
    lam = np.linalg.eigvalsh(0.5 * (kee + np.swapaxes(kee, 1, 2)))[:, 0]
    return t, lam


def judge(measures: dict, thresholds: dict | None = None) -> tuple:
    """``(valid, invalid_reason)`` of the measures (:data:`COLUMNS` but the last two)."""
    th = {**THRESHOLDS, **(thresholds or {})}
    why = []
    if not measures["k_ee_min"] > 0:
        why.append(f"K_ee not positive definite for {100.0 * measures['k_ee_negative_fraction']:.3g} % of the period "
                   f"(min eigenvalue {measures['k_ee_min']:.4g} N/m)")
    d = measures.get("peak_deflection_ratio")
    if d is not None and np.isfinite(d) and d > th["deflection_ratio"]:
        why.append(f"peak tip deflection {d:.4g} x the link length > {th['deflection_ratio']:g}")
    s = measures.get("stress_ratio")
    if s is not None and np.isfinite(s) and s > th["stress_ratio"]:
        why.append(f"peak root stress {s:.4g} x the yield strength > {th['stress_ratio']:g}")
    return (not why), "; ".join(why)


def validity_measures(arm, omega: float, elastic=None, thresholds: dict | None = None, stiffness=None) -> dict:
    """The validity columns (:data:`COLUMNS`) of one result.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s.
    elastic : array_like, shape (nt, N), optional
        The elastic coordinates :math:`q_e(t)` (m) of the periodic response over one period
        (:math:`q_e^R = 0`, so the perturbations ``y[:, n_actuated:]``); None: no response
        (deflection and stress null).
    thresholds : dict, optional
        Resolved thresholds (:func:`resolve_thresholds`); default :data:`THRESHOLDS`.
    stiffness : tuple, optional
        ``(k_ee_min, k_ee_negative_fraction)`` already computed for (arm, Omega) (they do not
        depend on the gains).

    Returns
    -------
    dict
        ``{column: value}`` for every column of :data:`COLUMNS`.
    """
    if stiffness is None:
        _, lam = stiffness_history(arm, omega)
        stiffness = (float(lam.min()), float(np.mean(lam <= 0.0)))
    out = {"k_ee_min": float(stiffness[0]), "k_ee_negative_fraction": float(stiffness[1]),
           "peak_deflection_ratio": None, "peak_root_stress": None, "stress_ratio": None}
    if elastic is not None:
        qe = np.atleast_2d(np.asarray(elastic, dtype=float))
        defl, stress, ratio = [], [], []
        for s in sections(arm):
            q = qe[:, s.columns]
            defl.append(float(np.max(np.abs(q @ s.X_tip))) / s.length)
            sig = s.youngs_modulus * s.outer_fibre * float(np.max(np.abs(q @ s.X_root_curvature)))
            stress.append(sig)
            if s.yield_strength is not None:
                ratio.append(sig / s.yield_strength)
        out.update(peak_deflection_ratio=max(defl), peak_root_stress=max(stress),
                   stress_ratio=max(ratio) if ratio else None)
    out["valid"], out["invalid_reason"] = judge(out, thresholds)
    return out


def validity_of_response(arm, omega: float, response, thresholds: dict | None = None, stiffness=None) -> dict:
    """:func:`validity_measures` of a :class:`~flexstudy.response.periodic.PeriodicResponse`."""
    return validity_measures(arm, omega, np.asarray(response.y)[:, arm.n_actuated:], thresholds, stiffness)


def validity_of_table(arm, omega: float, periodic, thresholds: dict | None = None) -> dict:
    """:func:`validity_measures` of a periodic table (:func:`flexstudy.design.study.periodic_table`: columns
    ``y<i>``, the elastic coordinates after the actuated ones)."""
    cols = [f"y{i + 1}" for i in range(arm.n_actuated, arm.n)]
    return as_row(validity_measures(arm, omega, periodic[cols].to_numpy(dtype=float), resolve_thresholds(thresholds)))


def as_row(v: dict) -> dict:
    """The validity columns (:data:`COLUMNS`) of :func:`validity_measures`' result, None as NaN (a table row)."""
    return {k: (np.nan if v[k] is None else v[k]) for k in COLUMNS}


def with_stiffness_validity(df, arm, omega: float, thresholds: dict | None = None, points: int = 1024):
    """``df`` (one sampled arm per row: columns of ``arm.params``, as :func:`flexstudy.design.robustness.robustness_samples`)
    with the validity columns judged on :math:`K_{ee}` alone, each row's arm the nominal one with the row's
    parameters (:func:`flexstudy.engine.armbatch.sampled_arm`); deflection and stress null (no periodic
    response per sample).  ``points`` nodes over the period (the minimum of the single link's
    :math:`K_{ee}` lies on the node t = 0)."""
    import pandas as pd

    from .engine.armbatch import sampled_arm

    th = resolve_thresholds(thresholds)
    cols = [c for c in df.columns if c in arm.params]
    cache, rows = {}, []
    for vals in df[cols].to_numpy(dtype=float).tolist():
        key = tuple(vals)
        if key not in cache:
            _, lam = stiffness_history(sampled_arm(arm, dict(zip(cols, vals))), omega, points)
            cache[key] = as_row(validity_measures(arm, omega, None, th, (float(lam.min()), float(np.mean(lam <= 0.0)))))
        rows.append(cache[key])
    extra = pd.DataFrame(rows, index=df.index, columns=list(COLUMNS))
    extra["valid"] = extra["valid"].astype(bool)
    return pd.concat([df, extra], axis=1)
