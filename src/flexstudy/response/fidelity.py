"""Model-fidelity and mode-convergence studies of the single-link arm.

Model levels (built from the arm file's content, so the paper's arm file needs no new keys):

``paper``
    The arm as configured (N modes of the file, the paper's 1.875 for mode 1), no options:
    eqs. (13)-(14) and the linearization (31)-(35).
``gs``
    The same modes plus the geometric stiffness of the axial force of the rigid motion
    (option ``geometric_stiffness``, see :mod:`flexstudy.models.single_link`).
``best``
    N = 4 assumed modes, geometric stiffness and the second-order foreshortening in the
    tip position (option ``foreshortening``).

Added modes: the configured :math:`\\beta_i l` are kept for the modes the file lists and the
exact roots of :math:`\\cos\\beta\\cosh\\beta = -1` are used for every added mode (so N = 1 is
exactly the paper's model and each level only adds).

Each level's periodic response is that of the paper's method: the linearized closed loop
about the rigid fundamental motion (eq. 56), the tip from eqs. (62)-(63) (plus the
foreshortening where the option is on) and two hub torques:

``tau1``
    the paper's inverse-dynamics reconstruction (eq. 65): the nonlinear hub row (eq. 16
    generalized, :mod:`flexstudy.response.inverse`) evaluated on the linear solution with its linear
    accelerations;
``tau1_law``
    the torque the controller applies, :math:`\\tau^R(t) - k_{p1}y_1 - k_{d1}\\dot y_1`
    (eq. 37) on the same response (:func:`flexstudy.response.inverse.applied_actuator_forces`).

In the closed loop the applied torque *is* the law, so ``tau1_law`` is wrong only by the
error of :math:`y_1, \\dot y_1` times the gains, while ``tau1`` adds the second-order terms
the linearization drops (an inconsistency that grows with :math:`\\Omega`);
:func:`fidelity_table` compares both with the reference's applied torque.
"""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd

from ..models.arms import arm_from_dict
from ..errors import ConfigError
from .inverse import applied_actuator_forces, inverse_dynamics
from ..models.modes import clamped_free_roots
from .periodic import periodic_response

__all__ = [
    "MODEL_LEVELS",
    "RESPONSE_COLUMNS",
    "variant_data",
    "arm_variant",
    "level_arms",
    "response_frame",
    "fidelity_frame",
    "fidelity_table",
    "elastic_frequencies",
    "mode_convergence_rows",
]

#: model level -> (number of modes or None for the file's, options)
MODEL_LEVELS = {
    "paper": (None, {"geometric_stiffness": False, "foreshortening": False}),
    "gs": (None, {"geometric_stiffness": True, "foreshortening": False}),
    "best": (4, {"geometric_stiffness": True, "foreshortening": True}),
}
RESPONSE_COLUMNS = ["t", "y1", "w_E", "x_E", "y_E", "tau1", "tau1_law"]
UNITS = {"t": "s", "y1": "rad", "w_E": "m", "x_E": "m", "y_E": "m", "tau1": "N m", "tau1_law": "N m"}


def variant_data(data: dict, n_modes: int | None = None, options: dict | None = None) -> dict:
    """A copy of an arm file's content with ``n_modes`` assumed modes and the given ``options``.

    The file's ``beta_l`` are kept for its first modes; added modes use the exact roots
    (``modes.shape: loaded``: only the count changes, the loaded roots are computed).
    """
    d = copy.deepcopy(data)
    modes = d.get("modes", {}) or {}
    count = int(modes.get("count", 1))
    if n_modes is not None and int(n_modes) != count and modes.get("shape", "clamped_free") == "loaded":
        d["modes"] = {**modes, "count": int(n_modes)}  # loaded shapes: the roots are computed, no beta_l
    elif n_modes is not None and int(n_modes) != count:
        n = int(n_modes)
        roots = clamped_free_roots(n)
        given = modes.get("beta_l")
        if given is not None:
            k = min(n, len(given))
            roots[:k] = np.asarray(given[:k], dtype=float)
        d["modes"] = {"count": n, "beta_l": [float(b) for b in roots]}
    if options is not None:
        d["options"] = dict(options)
    return d


def arm_variant(data: dict, n_modes: int | None = None, options: dict | None = None, source: str = "<variant>"):
    """Build the arm of :func:`variant_data` (validated like an arm file)."""
    return arm_from_dict(variant_data(data, n_modes, options), source)


def level_arms(data: dict, source: str = "<arm>", levels=None) -> dict:
    """``{level: arm}`` for the model levels of :data:`MODEL_LEVELS` (or ``levels``)."""
    levels = MODEL_LEVELS if levels is None else levels
    return {name: arm_variant(data, n, opts, f"{source} [{name}]") for name, (n, opts) in levels.items()}


def response_frame(arm, omega: float, gains: dict):
    """Periodic response of one model level: columns of :data:`RESPONSE_COLUMNS` and diagnostics.

    ``tau1`` is the eq.-65 reconstruction, ``tau1_law`` the applied closed-loop law (N m).
    """
    r = periodic_response(arm, omega, gains)
    inv = inverse_dynamics(arm, omega, r)
    law = applied_actuator_forces(arm, omega, gains, r.t, r.y, r.dy)[:, 0]
    df = pd.DataFrame({"t": r.t, "y1": r.y[:, 0], "w_E": inv["w_E"], "x_E": inv["x_E"], "y_E": inv["y_E"],
                       "tau1": inv["tau1"], "tau1_law": law})
    meta = {"rho_max": r.rho_max, "periodicity_residual": r.periodicity_residual, "steps": r.steps,
            "n_modes": arm.n_modes, "options": dict(arm.options)}
    return df, meta


def fidelity_frame(data: dict, omega: float, gains: dict, source: str = "<arm>", levels=None):
    """The periodic responses of every model level, stacked with a ``model`` column.

    Returns
    -------
    df : DataFrame
        model, t, y1 (rad), w_E (m), x_E, y_E (m), tau1 (N m, eq.-65 reconstruction),
        tau1_law (N m, applied law) on the periodic grid.
    meta : dict
        Per level: |rho|max, periodicity residual, Magnus steps, modes and options.
    """
    frames, meta = [], {}
    for name, arm in level_arms(data, source, levels).items():
        df, m = response_frame(arm, omega, gains)
        df.insert(0, "model", name)
        frames.append(df)
        meta[name] = m
    return pd.concat(frames, ignore_index=True), meta


def _on_grid(ref: pd.DataFrame, t: np.ndarray, col: str, period: float) -> np.ndarray:
    tr = ref["t"].to_numpy()
    v = ref[col].to_numpy()
    if tr.shape == t.shape and np.allclose(tr, t, rtol=0, atol=1e-12 * period):
        return v
    return np.interp(np.mod(t, period), tr, v, period=period)


def fidelity_table(frames: dict, omegas: dict, hifi: dict | None = None) -> pd.DataFrame:
    """How far each model level is from the reference, per case.

    Parameters
    ----------
    frames : dict
        ``{case: fidelity frame}`` (:func:`fidelity_frame`).
    omegas : dict
        ``{case: Omega}``.
    hifi : dict, optional
        ``{case: high-fidelity frame}`` (columns t, y1, w_E, x_E, y_E, tau1, with tau1 the
        law applied in the high-fidelity simulation); when given the reference is ``hifi``
        and every level is compared with it, otherwise the reference is the ``best`` level
        and the others are compared with it.

    Returns
    -------
    DataFrame
        case, omega, reference, model, max_abs_diff_y1 (rad), max_abs_diff_tau1 and
        max_abs_diff_tau1_law (N m), max_abs_diff_w_E (m), max_tip_distance (m), rel_diff_y1 /
        rel_diff_tau1 / rel_diff_tau1_law / rel_diff_w_E (each divided by the reference's
        largest |value| over the period; for the torques by the largest
        |tau - mean tau|), ref_max_abs_y1, ref_max_abs_w_E, ref_max_abs_tau1.  Both torques
        of a level, the reconstruction ``tau1`` and the applied law ``tau1_law``, are
        compared with the same reference torque: the torque applied in the reference,
        i.e. hifi's ``tau1`` (its law) or best's ``tau1_law``.
    """
    rows = []
    for case, df in frames.items():
        missing = [c for c in ["model"] + RESPONSE_COLUMNS if c not in df.columns]
        if missing:
            raise ConfigError(f"fidelity frame of case {case!r}: missing columns {missing} "
                              f"(expected those of fidelity_frame: {['model'] + RESPONSE_COLUMNS})")
        omega = float(omegas[case])
        period = 2.0 * np.pi / omega
        if hifi is not None:
            ref, ref_name = hifi[case], "hifi"
        else:
            ref, ref_name = df[df["model"] == "best"], "best"
        for model, sub in df.groupby("model", sort=False):
            if model == ref_name:
                continue
            t = sub["t"].to_numpy()
            r = {c: _on_grid(ref, t, c, period) for c in ("y1", "w_E", "x_E", "y_E")}
            # the reference torque is the one applied in the reference (hifi: its law)
            r["tau1"] = _on_grid(ref, t, "tau1_law" if "tau1_law" in ref else "tau1", period)
            d = {c: np.abs(sub[c].to_numpy() - r[c]) for c in ("y1", "w_E", "tau1")}
            d["tau1_law"] = np.abs(sub["tau1_law"].to_numpy() - r["tau1"])
            tau_swing = float(np.max(np.abs(r["tau1"] - r["tau1"].mean())))
            rows.append({
                "case": case, "omega": omega, "reference": ref_name, "model": model,
                "max_abs_diff_y1": float(d["y1"].max()),
                "max_abs_diff_tau1": float(d["tau1"].max()),
                "max_abs_diff_tau1_law": float(d["tau1_law"].max()),
                "max_abs_diff_w_E": float(d["w_E"].max()),
                "max_tip_distance": float(np.hypot(sub["x_E"].to_numpy() - r["x_E"], sub["y_E"].to_numpy() - r["y_E"]).max()),
                "rel_diff_y1": float(d["y1"].max() / np.max(np.abs(r["y1"]))),
                "rel_diff_tau1": float(d["tau1"].max() / tau_swing),
                "rel_diff_tau1_law": float(d["tau1_law"].max() / tau_swing),
                "rel_diff_w_E": float(d["w_E"].max() / np.max(np.abs(r["w_E"]))),
                "ref_max_abs_y1": float(np.max(np.abs(r["y1"]))),
                "ref_max_abs_w_E": float(np.max(np.abs(r["w_E"]))),
                "ref_max_abs_tau1": float(np.max(np.abs(r["tau1"]))),
            })
    return pd.DataFrame(rows)


def elastic_frequencies(arm) -> np.ndarray:
    """Elastic natural frequencies (rad/s) with the hub held still: :math:`\\sqrt{\\mathrm{eig}(M_{ee}^{-1}EI k^*)}`.

    The hub angle fixed and :math:`\\dot q_a = 0`: the clamped-free link with its tip
    payload, no gravity (the geometric stiffness of the options vanishes at rest in the
    horizontal), ascending, shape (N,).
    """
    from scipy.linalg import eigh

    p = arm.params
    m_ee = arm.linear_matrices(np.array([0.0]), 1.0)[0][0, 1:, 1:]
    k_ee = p["youngs_modulus"] * p["second_moment"] * arm.modes.k_star
    return np.sqrt(eigh(k_ee, m_ee, eigvals_only=True))


def mode_convergence_rows(data: dict, case: str, omega: float, gains: dict, modes=(1, 2, 3, 4),
                          source: str = "<arm>", study: str = "") -> pd.DataFrame:
    """Frequencies, |rho|max, tip-deflection and torque amplitudes for N assumed modes.

    The gains are held at the given (N = 1 designed) values; the paper's model (no options).

    Returns
    -------
    DataFrame
        One row per N: study, case, omega, n_modes, kp1, kd1, rho_max, omega_e1..omega_eK
        (rad/s, hub held, NaN above N), y1_amplitude (rad), w_E_amplitude (m, max |w_E|),
        tau1_amplitude (N m, max |tau1|), dtau1_amplitude (N m, max |tau1 - tau1^R|),
        and the relative change of each amplitude and of |rho|max from N - 1 to N.
    """
    kmax = max(modes)
    rows = []
    for n in modes:
        arm = arm_variant(data, n, {"geometric_stiffness": False, "foreshortening": False}, f"{source} [N={n}]")
        r = periodic_response(arm, omega, gains)
        inv = inverse_dynamics(arm, omega, r)
        freqs = elastic_frequencies(arm)
        row = {"study": study, "case": case, "omega": float(omega), "n_modes": int(n),
               **{k: float(v) for k, v in gains.items()}, "rho_max": float(r.rho_max)}
        for i in range(kmax):
            row[f"omega_e{i + 1}"] = float(freqs[i]) if i < n else np.nan
        row.update(y1_amplitude=float(np.max(np.abs(r.y[:, 0]))),
                   w_E_amplitude=float(np.max(np.abs(inv["w_E"]))),
                   tau1_amplitude=float(np.max(np.abs(inv["tau1"]))),
                   dtau1_amplitude=float(np.max(np.abs(inv["tau1"] - inv["tau1_rigid"]))),
                   steps=int(r.steps))
        rows.append(row)
    df = pd.DataFrame(rows)
    for q in ("rho_max", "y1_amplitude", "w_E_amplitude", "dtau1_amplitude"):
        prev = df[q].shift(1)
        df[f"rel_change_{q}"] = (df[q] / prev - 1.0).astype(float)
    return df
