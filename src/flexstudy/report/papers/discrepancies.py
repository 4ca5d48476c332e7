"""Evidence for where flexstudy and the T-R paper (Khang & Dat, 2022) disagree, and why.

The evidence functions return tidy :class:`pandas.DataFrame` s computed by the library's
own engine (:func:`flexstudy.floquet`), with the paper's printed numbers beside ours in
``paper_*`` columns. The printed numbers come from :mod:`flexstudy.papers.reference` (plus the
printed rho_d of Table 7) and are used as reference columns only, never as results of ours. ``docs/tr_discrepancies.md``
discusses the numbers.

* :func:`tr_model_variants`: Table 4 (first L9 iteration at :math:`\\Omega = \\pi`) for
  variants of the linearized model (drag, motion law, :math:`\\beta_1 l`, gyroscopic and
  centrifugal terms, link modulus).
* :func:`mode_attribution`: which subsystem sets :math:`|\\rho|_{\\max}` in each Table 4 trial.
* :func:`table4_snr_targets`, :func:`table4_anom`: which :math:`\\rho_d` the printed SNRs,
  Table 5 and Table 6 belong to.
* :func:`uncontrolled_liouville`: the uncontrolled multipliers (Table 2) against
  Liouville's formula :math:`|\\det\\Phi(T)| = \\exp\\int_0^T \\mathrm{tr}P\\,dt`.
* :func:`paper_gains_rho`: :math:`|\\rho|_{\\max}` of the Table 7 gains.
* :func:`fit_link_stiffness`: the link modulus and revolute drag that reproduce the
  Table 4 trials 7 and 9 and the Table 7 row at :math:`4\\pi`.
* :func:`taguchi_stall`: the iterated Taguchi design from Table 3 and why it stalls.
* :func:`integrator_check`: the Table 4 values by several integrators.

References
----------
N. V. Khang, D. C. Dat, "Vibration control and calculating inverse dynamics of the
rigid-flexible two-link manipulator T-R", Vietnam Journal of Mechanics (2022).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from ...errors import ConfigError, NumericalError
from ...engine.linsys import closed_loop
from ...models.tr_manipulator import TRManipulatorArm
from ...models.modes import modal_constants
from ...models.motion import HarmonicLaw
from ...engine.stability import floquet
from ...design.taguchi import l9_array, level_means, run_taguchi, snr
from ...papers.reference import PAPERS

__all__ = [
    "TABLE3_LEVELS",
    "PAPER_TABLE2",
    "PAPER_TABLE4",
    "PAPER_TABLE5",
    "PAPER_TABLE6_FIRST_ROW",
    "PAPER_TABLE7",
    "SOFT_LINK_MODULUS",
    "VARIANTS",
    "DEFAULT_VARIANTS",
    "variant_arm",
    "prismatic_rho",
    "tr_model_variants",
    "mode_attribution",
    "table4_snr_targets",
    "table4_anom",
    "uncontrolled_liouville",
    "paper_gains_rho",
    "fit_link_stiffness",
    "taguchi_stall",
    "integrator_check",
]

_REF = PAPERS["tr_2022"]
FACTORS = ("kp1", "kp2", "kd1", "kd2")

#: Table 3 (an input of the design, not a result): three initial levels per gain
TABLE3_LEVELS = {"kp1": (0.1, 3.0, 10.0), "kp2": (0.01, 0.2, 25.0),
                 "kd1": (0.01, 5.0, 30.0), "kd2": (0.01, 0.1, 35.0)}

#: PAPER VALUES (reference only). Table 2: moduli of the uncontrolled multipliers, by Omega/pi
PAPER_TABLE2 = {int(k.removesuffix("pi")): tuple(v) for k, v in _REF["uncontrolled"].items()}

#: PAPER VALUES (reference only). Table 4: |rho|max and SNR of the 9 trials at Omega = pi
PAPER_TABLE4 = {"rho_max": tuple(_REF["first_iteration"]["rho_max"]),
                "snr": tuple(_REF["first_iteration"]["snr"])}

#: PAPER VALUES (reference only). Table 5: the levels after the first iteration
PAPER_TABLE5 = {f: tuple(v) for f, v in _REF["levels_after_first"].items()}

#: PAPER VALUES (reference only). Table 6, row 1: best mean SNR per factor (kp1, kp2, kd1, kd2)
PAPER_TABLE6_FIRST_ROW = tuple(_REF["snr_history"]["rows"][1][:4])

#: PAPER VALUES (reference only). Table 7: Omega/pi -> rho_d and the designed gains
PAPER_TABLE7 = {
    int(k.removesuffix("pi")): {"rho_d": rd, **_REF["gains"][k]}
    for k, rd in (("1pi", 0.4), ("2pi", 0.4), ("4pi", 0.5), ("8pi", 0.75), ("9pi", 0.9))
}

#: Young's modulus (Pa) of the "soft link" hypothesis: about 0.28 x the printed 7.11e10, see
#: :func:`fit_link_stiffness` (only E I k11* matters, so this is equally a smaller I or k11*)
SOFT_LINK_MODULUS = 2.0e10


# --------------------------------------------------------------------- variants
class _LinearizationVariant(TRManipulatorArm):
    """The T-R arm with altered linearized matrices (Floquet analysis only).

    ``options``: ``gyroscopic`` in {"as_is", "none", "flipped", "transposed"} acts on the
    entries :math:`C_L[0,1], C_L[0,2]` of eq. (7); ``centrifugal_sign`` (+1 or -1)
    multiplies :math:`\\nu\\dot q_{a2}^2` in :math:`K_L[2,2] = EIk^*_{11} - \\nu\\dot q_{a2}^2`.
    The nonlinear equations (mass, bias) are those of the base model.
    """

    def linear_matrices(self, t, omega: float):
        M, C, K, h = super().linear_matrices(t, omega)
        mode = self.options.get("gyroscopic", "as_is")
        gyro = C[:, 0, 1:].copy()
        if mode == "none":
            C[:, 0, 1:] = 0.0
        elif mode == "flipped":
            C[:, 0, 1:] = -gyro
        elif mode == "transposed":
            C[:, 0, 1:] = 0.0
            C[:, 1:, 0] = gyro
        elif mode != "as_is":
            raise ConfigError(f"option `gyroscopic` must be as_is, none, flipped or transposed; got {mode!r}")
        sign = float(self.options.get("centrifugal_sign", -1.0))
        if sign != -1.0:
            nu = self.constants()[4]
            q2d = self.fundamental(t, omega)[1][:, 1]
            K[:, 2, 2] += (sign + 1.0) * nu * q2d**2
        return M, C, K, h


def _params(arm, **changes):
    return dataclasses.replace(arm, params={**arm.params, **changes})


def _structural(arm, **options):
    fields = {f.name: getattr(arm, f.name) for f in dataclasses.fields(arm)}
    fields["options"] = {**arm.options, **options}
    return _LinearizationVariant(**fields)


#: variant name -> (description, builder(arm) -> arm)
VARIANTS = {
    "as_implemented": ("eqs. (6)-(9) with C_L + diag(alpha1, alpha2, 0) (the library's model)",
                       lambda a: a),
    "no_joint_drag": ("alpha1 = alpha2 = 0: C_L exactly as printed in eq. (7)",
                      lambda a: _params(a, drag_1=0.0, drag_2=0.0)),
    "no_revolute_drag": ("alpha2 = 0, alpha1 kept", lambda a: _params(a, drag_2=0.0)),
    "drags_swapped": ("alpha1 = 0.01, alpha2 = 0.02 (Table 1 gives alpha1 in N m s/rad)",
                      lambda a: _params(a, drag_1=a.params["drag_2"], drag_2=a.params["drag_1"])),
    "sine_law": ("q_a1, q_a2 with sin instead of cos in eq. (31)",
                 lambda a: dataclasses.replace(a, laws=[HarmonicLaw(w.offset, w.amplitude, "sin") for w in a.laws])),
    "exact_beta_l": ("beta_1 l = 1.8751040687 (exact root) instead of 1.875",
                     lambda a: dataclasses.replace(a, modes=modal_constants(a.params["length"], a.n_modes))),
    "no_gyroscopic": ("C_L[0,1] = C_L[0,2] = 0", lambda a: _structural(a, gyroscopic="none")),
    "gyroscopic_sign_flipped": ("C_L[0,1], C_L[0,2] with the opposite sign",
                                lambda a: _structural(a, gyroscopic="flipped")),
    "gyroscopic_transposed": ("the C_L entries in column 1 (rows 2, 3) instead of row 1",
                              lambda a: _structural(a, gyroscopic="transposed")),
    "centrifugal_sign_flipped": ("K_L[2,2] = EI k11* + nu (dq_a2/dt)^2",
                                 lambda a: _structural(a, centrifugal_sign=1.0)),
    "gravity_sign_flipped": ("g -> -g in K_L (and h_L)", lambda a: _params(a, gravity=-a.params["gravity"])),
    "steel_modulus": ("E = 2.1e11 Pa (the density 7850 kg/m^3 is steel's)",
                      lambda a: _params(a, youngs_modulus=2.1e11)),
    "soft_link": (f"E = {SOFT_LINK_MODULUS:.3g} Pa, drags as printed",
                  lambda a: _params(a, youngs_modulus=SOFT_LINK_MODULUS)),
    "soft_link_no_revolute_drag": (f"E = {SOFT_LINK_MODULUS:.3g} Pa and alpha2 = 0 (the fitted hypothesis)",
                                   lambda a: _params(a, youngs_modulus=SOFT_LINK_MODULUS, drag_2=0.0)),
}


#: the variants :func:`tr_model_variants` computes by default (about 1.5 s each; all of
#: :data:`VARIANTS` take about 20-30 s)
DEFAULT_VARIANTS = ("as_implemented", "no_joint_drag", "no_revolute_drag", "sine_law", "exact_beta_l",
                    "no_gyroscopic", "steel_modulus", "soft_link_no_revolute_drag")


def variant_arm(arm, name: str):
    """Return a variant of the T-R arm (see :data:`VARIANTS`).

    Parameters
    ----------
    arm : TRManipulatorArm
        The T-R arm, e.g. ``flexstudy.load_arm("config/arms/tr_manipulator.yaml")``.
    name : str
        A key of :data:`VARIANTS`.

    Returns
    -------
    ArmModel

    Raises
    ------
    ConfigError
        If ``arm`` is not a T-R arm or ``name`` is unknown.
    """
    if not isinstance(arm, TRManipulatorArm):
        raise ConfigError(f"`arm` must be a T-R manipulator arm; got kind {getattr(arm, 'kind', type(arm).__name__)!r}")
    if name not in VARIANTS:
        raise ConfigError(f"unknown variant {name!r}; expected one of {sorted(VARIANTS)}")
    return VARIANTS[name][1](arm)


# ----------------------------------------------------------------- helpers
def _l9_gains(levels=None) -> dict:
    levels = levels or TABLE3_LEVELS
    design = l9_array(len(FACTORS))
    return {f: np.asarray(levels[f], dtype=float)[design[:, i]] for i, f in enumerate(FACTORS)}


def _is_pi(omega: float) -> bool:
    return bool(np.isclose(omega, np.pi))


def prismatic_rho(arm, omega: float, kp1, kd1) -> np.ndarray:
    """|rho|max of the prismatic joint alone, :math:`m_t\\ddot y_1 + (\\alpha_1 + k_{d1})\\dot y_1 + k_{p1}y_1 = 0`.

    The prismatic joint is nearly decoupled from the rest (:math:`M_L[0,1] = S\\cos q_{a2} \\ll m_t`),
    so this is the multiplier the PD gains :math:`k_{p1}, k_{d1}` set:
    :math:`\\max_i |e^{s_i T}|` with :math:`m_t s^2 + (\\alpha_1 + k_{d1}) s + k_{p1} = 0`, :math:`T = 2\\pi/\\Omega`.

    Parameters
    ----------
    arm : TRManipulatorArm
    omega : float
        rad/s.
    kp1, kd1 : array_like
        N/m and N s/m; broadcast together.

    Returns
    -------
    ndarray
    """
    m = float(arm.linear_matrices(np.array([0.0]), omega)[0][0, 0, 0])
    k, c = np.broadcast_arrays(np.asarray(kp1, dtype=float), np.asarray(kd1, dtype=float) + arm.params["drag_1"])
    disc = np.sqrt((c * c - 4.0 * m * k).astype(complex))
    re = np.maximum(((-c + disc) / (2.0 * m)).real, ((-c - disc) / (2.0 * m)).real)
    return np.exp(re * 2.0 * np.pi / omega)


def _revolute_overdamped_rho(arm, omega, kp2, kd2):
    """Slow root of the revolute joint in the overdamped limit, :math:`\\exp(-k_{p2}T/(k_{d2}+\\alpha_2))`."""
    return np.exp(-np.asarray(kp2) * (2.0 * np.pi / omega) / (np.asarray(kd2) + arm.params["drag_2"]))


# ------------------------------------------------------------------ (a) variants
def tr_model_variants(arm, omega: float = np.pi, variants=None, levels=None) -> pd.DataFrame:
    """Table 4 (first L9 iteration) for variants of the linearized T-R model.

    Each variant's 9 trials of the L9 array on the Table 3 levels are integrated with
    the arm's Floquet settings.

    Parameters
    ----------
    arm : TRManipulatorArm
        The arm of ``config/arms/tr_manipulator.yaml``.
    omega : float
        :math:`\\Omega`, rad/s. The paper's values (Table 4) are for :math:`\\Omega = \\pi`
        and are NaN otherwise.
    variants : sequence of str, optional
        Keys of :data:`VARIANTS` (default :data:`DEFAULT_VARIANTS`; ``VARIANTS`` for all).
    levels : dict, optional
        Initial levels (default :data:`TABLE3_LEVELS`).

    Returns
    -------
    DataFrame
        Columns ``variant, trial, rho_max, paper_rho_max, rel_dev`` (``rho_max / paper - 1``).
    """
    names = list(variants) if variants is not None else list(DEFAULT_VARIANTS)
    gains = _l9_gains(levels)
    paper = np.array(PAPER_TABLE4["rho_max"]) if _is_pi(omega) else np.full(9, np.nan)
    frames = []
    for name in names:
        rho = floquet(variant_arm(arm, name), omega, gains).rho_max
        frames.append(pd.DataFrame({"variant": name, "trial": np.arange(1, 10), "rho_max": rho,
                                    "paper_rho_max": paper, "rel_dev": rho / paper - 1.0}))
    return pd.concat(frames, ignore_index=True)


def mode_attribution(arm, omega: float = np.pi, levels=None) -> pd.DataFrame:
    """Which subsystem sets :math:`|\\rho|_{\\max}` in each Table 4 trial.

    Compares the full :math:`|\\rho|_{\\max}` with two one-line estimates that do not
    involve the revolute-flexible dynamics: the prismatic joint alone
    (:func:`prismatic_rho`) and the overdamped limit of the revolute joint,
    :math:`\\exp(-k_{p2}T/(k_{d2}+\\alpha_2))`. A trial whose value matches either to
    0.1 % says nothing about the flexible link.

    Parameters
    ----------
    arm : TRManipulatorArm
    omega : float
        rad/s (Table 4: :math:`\\pi`).
    levels : dict, optional
        Default :data:`TABLE3_LEVELS`.

    Returns
    -------
    DataFrame
        ``trial``, the gains, ``rho_max``, ``rho_prismatic``, ``rho_revolute_overdamped``,
        ``dominated_by`` (``prismatic``, ``revolute_overdamped`` or ``revolute_flexible``),
        ``paper_rho_max``.
    """
    gains = _l9_gains(levels)
    rho = floquet(arm, omega, gains).rho_max
    rp = prismatic_rho(arm, omega, gains["kp1"], gains["kd1"])
    rr = _revolute_overdamped_rho(arm, omega, gains["kp2"], gains["kd2"])
    dom = np.where(np.abs(rho - rp) < 1e-3 * rho, "prismatic",
                   np.where(np.abs(rho - rr) < 1e-3 * rho, "revolute_overdamped", "revolute_flexible"))
    df = pd.DataFrame({"trial": np.arange(1, 10), **gains, "rho_max": rho, "rho_prismatic": rp,
                       "rho_revolute_overdamped": rr, "dominated_by": dom})
    df["paper_rho_max"] = PAPER_TABLE4["rho_max"] if _is_pi(omega) else np.nan
    return df


# ------------------------------------------------------------------ (b) SNR / rho_d
def table4_snr_targets(rho_max_paper=None, rho_d=(0.4, 0.9)) -> pd.DataFrame:
    """SNR (eq. 24) of the printed Table 4 :math:`|\\rho|_{\\max}` for candidate :math:`\\rho_d`.

    :math:`\\eta = -10\\log_{10}(|\\rho|_{\\max} - \\rho_d)^2`; the printed ``rho_max`` carry 4
    decimals, so the recomputed SNR can differ from the printed one by up to
    :math:`8.69\\cdot 5\\times10^{-5}/|\\rho - \\rho_d|` dB.

    Parameters
    ----------
    rho_max_paper : array_like, shape (9,), optional
        Default: the printed Table 4 values.
    rho_d : sequence of float
        Targets to try.

    Returns
    -------
    DataFrame
        ``rho_d, trial, rho_max, snr, paper_snr, diff_db`` (``snr - paper_snr``),
        ``rounding_bound_db``.
    """
    rho = np.asarray(PAPER_TABLE4["rho_max"] if rho_max_paper is None else rho_max_paper, dtype=float)
    frames = []
    for rd in rho_d:
        eta = snr(rho, rd)
        frames.append(pd.DataFrame({
            "rho_d": float(rd), "trial": np.arange(1, rho.size + 1), "rho_max": rho, "snr": eta,
            "paper_snr": PAPER_TABLE4["snr"], "diff_db": eta - np.array(PAPER_TABLE4["snr"]),
            "rounding_bound_db": 20.0 / np.log(10.0) * 5e-5 / np.abs(rho - rd),
        }))
    return pd.concat(frames, ignore_index=True)


def table4_anom(rho_max=None, rho_d=(0.4, 0.9)) -> pd.DataFrame:
    """ANOM of Table 4 (mean SNR per level) for candidate :math:`\\rho_d`, against Tables 5 and 6.

    Parameters
    ----------
    rho_max : array_like, shape (9,), optional
        The 9 trial values (default: the printed Table 4 values; pass ours to compare).
    rho_d : sequence of float

    Returns
    -------
    DataFrame
        One row per (``rho_d``, ``factor``): ``mean_snr_1..3``, ``best_level`` (1-3),
        ``best_mean_snr``, ``paper_table5_level`` (the level whose value became Table 5's
        middle level), ``paper_table6_row1`` (printed best mean SNR of iteration 1).
    """
    rho = np.asarray(PAPER_TABLE4["rho_max"] if rho_max is None else rho_max, dtype=float)
    design = l9_array(len(FACTORS))
    rows = []
    for rd in rho_d:
        means = level_means(snr(rho, rd), design)
        for i, f in enumerate(FACTORS):
            t5 = int(np.argmin(np.abs(np.array(TABLE3_LEVELS[f]) - PAPER_TABLE5[f][1]))) + 1
            rows.append({"rho_d": float(rd), "factor": f, "mean_snr_1": means[i, 0], "mean_snr_2": means[i, 1],
                         "mean_snr_3": means[i, 2], "best_level": int(means[i].argmax()) + 1,
                         "best_mean_snr": float(means[i].max()), "paper_table5_level": t5,
                         "paper_table6_row1": PAPER_TABLE6_FIRST_ROW[i]})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ (c) Liouville
def _trace_parts(arm, omega, panels=64, nodes=16, with_inverse_mass=False):
    """:math:`\\int_0^T -\\mathrm{tr}(M_L^{-1}C)` split into the diagonal (drag) and off-diagonal (gyroscopic) parts of C_L.

    With ``with_inverse_mass`` also :math:`\\int_0^T (M_L^{-1})_{ii}\\,dt` for every i.
    """
    u, w = np.polynomial.legendre.leggauss(nodes)
    T = 2.0 * np.pi / omega
    h = T / panels
    t = (h * np.arange(panels)[:, None] + 0.5 * h * (u[None, :] + 1.0)).ravel()
    wt = np.tile(0.5 * h * w, panels)
    M, C, _, _ = arm.linear_matrices(t, omega)
    Minv = np.linalg.inv(M)
    diag = C * np.eye(C.shape[-1])
    drag = -np.einsum("tij,tji->t", Minv, diag) @ wt
    gyro = -np.einsum("tij,tji->t", Minv, C - diag) @ wt
    if with_inverse_mass:
        return float(drag), float(gyro), np.einsum("tii->ti", Minv).T @ wt
    return float(drag), float(gyro)


def uncontrolled_liouville(arm, omegas=(np.pi, 2 * np.pi, 4 * np.pi, 8 * np.pi)) -> pd.DataFrame:
    """Uncontrolled multipliers (:math:`K_P = K_D = 0`, Table 2) and Liouville's formula.

    :math:`|\\det\\Phi(T)| = \\prod_k|\\rho_k| = \\exp\\int_0^T\\mathrm{tr}P\\,dt` with
    :math:`\\mathrm{tr}P = -\\mathrm{tr}(M_L^{-1}C_L)`. The gyroscopic entries of eq. (7) are
    :math:`2S\\,\\tfrac{d}{dt}\\cos q_{a2}` and :math:`2c\\,\\tfrac{d}{dt}\\cos q_{a2}` and
    :math:`M_L^{-1}` depends on t only through :math:`\\cos q_{a2}`, so their trace
    contribution is an exact derivative and integrates to zero over a period; the drag
    part :math:`-\\alpha_1(M_L^{-1})_{11} - \\alpha_2(M_L^{-1})_{22} \\le 0` because
    :math:`M_L` is positive definite. Hence :math:`|\\det\\Phi| \\le 1` for any
    non-negative drag.

    Parameters
    ----------
    arm : TRManipulatorArm
    omegas : sequence of float
        rad/s.

    Returns
    -------
    DataFrame
        One row per Omega: ``omega, omega_over_pi``, our moduli ``rho_1..rho_6`` (decreasing),
        ``product_moduli`` (periodic Schur decomposition of the step maps, every modulus to
        relative accuracy), ``moduli_residual`` (``product_moduli`` against
        ``exp_trace_integral``), ``abs_det_phi``
        (product of the step determinants, exact to the integrator's accuracy),
        ``exp_trace_integral``, ``log_abs_det_phi``, ``trace_integral``,
        ``trace_integral_drag``, ``trace_integral_gyroscopic``, ``liouville_residual``,
        the paper's moduli ``paper_rho_1..6`` (decreasing), ``paper_product``,
        ``paper_log_product`` and ``paper_implied_drag_2``, the revolute drag
        :math:`\\alpha_2` for which :math:`\\exp\\int\\mathrm{tr}P` equals the paper's product
        with the arm's :math:`\\alpha_1` (negative means no drag can give it; NaN where
        Table 2 has no row).
    """
    rows = []
    for om in omegas:
        r = floquet(arm, om, all_multipliers=True)
        mods = np.abs(r.multipliers[0])  # decreasing
        drag, gyro, minv = _trace_parts(arm, om, with_inverse_mass=True)
        k = om / np.pi
        paper = PAPER_TABLE2.get(int(round(k))) if np.isclose(k, round(k)) else None
        pm = np.sort(np.array(paper))[::-1] if paper is not None else np.full(mods.size, np.nan)
        row = {"omega": float(om), "omega_over_pi": float(k)}
        row.update({f"rho_{i + 1}": float(v) for i, v in enumerate(mods)})
        row.update(product_moduli=float(np.exp(r.log_moduli[0].sum())), moduli_residual=float(r.moduli_residual[0]),
                   abs_det_phi=float(np.exp(r.log_det[0])),
                   exp_trace_integral=float(np.exp(r.trace_integral[0])), log_abs_det_phi=float(r.log_det[0]),
                   trace_integral=float(r.trace_integral[0]), trace_integral_drag=drag,
                   trace_integral_gyroscopic=gyro, liouville_residual=float(r.liouville_residual[0]))
        row.update({f"paper_rho_{i + 1}": float(v) for i, v in enumerate(pm)})
        row.update(paper_product=float(np.prod(pm)), paper_log_product=float(np.log(np.prod(pm))))
        # the alpha2 that Liouville's formula needs for the paper's product, alpha1 and C_L otherwise as ours
        row["paper_implied_drag_2"] = float(-(row["paper_log_product"] + arm.params["drag_1"] * minv[0]) / minv[1])
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ (d) Table 7
def paper_gains_rho(arm, cases=None) -> pd.DataFrame:
    """:math:`|\\rho|_{\\max}` of the paper's designed gains (Table 7) in our model.

    Parameters
    ----------
    arm : TRManipulatorArm
    cases : sequence of int, optional
        Omega/pi values of Table 7 (default: all five, 1, 2, 4, 8, 9).

    Returns
    -------
    DataFrame
        ``omega_over_pi, omega, kp1, kp2, kd1, kd2`` (paper's gains), ``rho_max`` (ours),
        ``rho_prismatic`` (:func:`prismatic_rho`), ``paper_rho_d``, ``deviation``
        (``rho_max - paper_rho_d``), ``rel_dev``.
    """
    rows = []
    for k in (cases or sorted(PAPER_TABLE7)):
        ref = PAPER_TABLE7[k]
        om = k * np.pi
        g = {f: [ref[f]] for f in FACTORS}
        rho = float(floquet(arm, om, g).rho_max[0])
        rows.append({"omega_over_pi": k, "omega": om, **{f: ref[f] for f in FACTORS}, "rho_max": rho,
                     "rho_prismatic": float(prismatic_rho(arm, om, ref["kp1"], ref["kd1"])),
                     "paper_rho_d": ref["rho_d"], "deviation": rho - ref["rho_d"],
                     "rel_dev": rho / ref["rho_d"] - 1.0})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ fit
def fit_link_stiffness(arm, x0=(0.3, 0.1)) -> pd.DataFrame:
    """Fit the link modulus E and the revolute drag :math:`\\alpha_2 \\ge 0` to the paper.

    Least squares on three numbers that depend on the revolute-flexible dynamics: Table 4
    trials 7 and 9 (printed 0.8405, 0.9473) and :math:`|\\rho|_{\\max}` of the Table 7
    gains at :math:`4\\pi` (:math:`\\rho_d = 0.5`). Only :math:`EIk^*_{11}` enters the
    model, so the fitted E stands equally for a smaller I or :math:`k^*_{11}`.

    Parameters
    ----------
    arm : TRManipulatorArm
    x0 : (float, float)
        Start: E as a fraction of the arm's E, and :math:`\\alpha_2` as a fraction of the arm's.

    Returns
    -------
    DataFrame
        One row: ``youngs_modulus`` (Pa), ``modulus_ratio`` (to the arm's), ``drag_2`` (N m s/rad),
        ``ei`` (N m^2), the three residuals ``res_trial7, res_trial9, res_4pi``, ``nfev`` and the
        optimizer's ``success`` and ``message``.
    """
    e0, a0 = arm.params["youngs_modulus"], arm.params["drag_2"]
    t4 = _l9_gains()
    g79 = {f: t4[f][[6, 8]] for f in FACTORS}
    g4 = {f: [PAPER_TABLE7[4][f]] for f in FACTORS}
    target = np.array([PAPER_TABLE4["rho_max"][6], PAPER_TABLE4["rho_max"][8], PAPER_TABLE7[4]["rho_d"]])

    def resid(x):
        a = _params(arm, youngs_modulus=e0 * x[0], drag_2=a0 * x[1])
        return np.r_[floquet(a, np.pi, g79).rho_max, floquet(a, 4 * np.pi, g4).rho_max] - target

    sol = least_squares(resid, np.asarray(x0, dtype=float), bounds=([0.01, 0.0], [10.0, 10.0]),
                        x_scale=[0.1, 0.1], diff_step=1e-4)
    e = e0 * sol.x[0]
    return pd.DataFrame([{"youngs_modulus": e, "modulus_ratio": sol.x[0], "drag_2": a0 * sol.x[1],
                          "ei": e * arm.params["second_moment"], "res_trial7": sol.fun[0],
                          "res_trial9": sol.fun[1], "res_4pi": sol.fun[2], "nfev": int(sol.nfev),
                          "success": bool(sol.success), "message": str(sol.message)}])


# ------------------------------------------------------------------ Taguchi stall
def taguchi_stall(arm, omega: float, rho_d: float, iterations: int = 60, levels=None):
    """Run the iterated Taguchi design (:func:`flexstudy.design.taguchi.run_taguchi`) and diagnose a stall.

    The refinement rule (T-R Section 3.3, step 5) halves the level spacing whatever level
    is chosen, so from levels :math:`(l_1, l_2, l_3)` every later middle level lies in the
    *reach* :math:`(2l_1 - l_2,\\; 2l_3 - l_2)`: each factor's reach shrinks by half per
    iteration and freezes after ~50 iterations. A factor whose final value sits on the
    reach bound of an earlier iteration (while that reach was still wider than 0.1 % of the
    value) was still moving when its reach ran out: it is *pinned*. ``prismatic_floor`` is
    the smallest |rho| of the prismatic joint alone (:func:`prismatic_rho`) over the reach
    of (kp1, kd1), attained at the largest kp1 and the kd1 nearest critical damping; once
    it exceeds :math:`\\rho_d` the target can no longer be reached (up to the weak coupling
    of the prismatic joint), whatever the other factors do.

    Parameters
    ----------
    arm : ArmModel
        A T-R arm (factors kp1, kp2, kd1, kd2).
    omega : float
        rad/s.
    rho_d : float
        Target.
    iterations : int
        L9 iterations (60 in the paper).
    levels : dict, optional
        Initial levels (default :data:`TABLE3_LEVELS`).

    Returns
    -------
    final : DataFrame
        One row per factor: ``factor, gain, pinned`` ("upper", "lower" or ""),
        ``pinned_since`` (iteration, or 0), and the case ``omega, rho_d, rho_max,
        distance`` (``|rho_max - rho_d|``), ``converged``.
    history : DataFrame
        One row per (iteration, factor): ``level_1..3``, ``chosen_level``, ``chosen_mean_snr``,
        ``reach_low``, ``reach_high``, ``best_trial``, ``best_trial_rho_max``,
        ``chosen_is_best_trial_level``, ``prismatic_floor``.
    """
    levels = {f: list((levels or TABLE3_LEVELS)[f]) for f in FACTORS}
    res = run_taguchi(lambda g: floquet(arm, omega, g), levels, rho_d, iterations)
    design = l9_array(len(FACTORS)) + 1
    trials = pd.DataFrame(res.trials)
    m = float(arm.linear_matrices(np.array([0.0]), omega)[0][0, 0, 0])
    rows = []
    for it in res.iterations:
        k = it["iteration"]
        tk = trials[trials["iteration"] == k]
        best = int(tk["trial"].to_numpy()[np.argmax(tk["snr"].to_numpy())])
        reach = {}
        for f in FACTORS:
            l1, l2, l3 = it["levels"][f]
            reach[f] = (2 * l1 - l2, 2 * l3 - l2)
        kp_hi = max(reach["kp1"][1], 0.0)
        kd_opt = np.clip(2.0 * np.sqrt(m * kp_hi) - arm.params["drag_1"], max(reach["kd1"][0], 0.0), reach["kd1"][1])
        floor = float(prismatic_rho(arm, omega, kp_hi, kd_opt))
        for i, f in enumerate(FACTORS):
            l1, l2, l3 = it["levels"][f]
            rows.append({"iteration": k, "factor": f, "level_1": l1, "level_2": l2, "level_3": l3,
                         "chosen_level": it["best_level"][f], "chosen_mean_snr": it["best_snr"][f],
                         "reach_low": reach[f][0], "reach_high": reach[f][1], "best_trial": best,
                         "best_trial_rho_max": it["best_trial_rho_max"],
                         "chosen_is_best_trial_level": bool(it["best_level"][f] == design[best - 1, i]),
                         "prismatic_floor": floor})
    hist = pd.DataFrame(rows)
    final = []
    for f in FACTORS:
        v = res.gains[f]
        hf = hist[hist["factor"] == f]
        scale = max(abs(v), 1e-12)
        pinned, since = "", 0
        for _, r in hf.iterrows():
            # a bound only counts while the reach is still wide (0.1 % of the value)
            if r["reach_high"] - r["reach_low"] <= 1e-3 * scale:
                break
            tol = 1e-7 * scale
            if abs(v - r["reach_high"]) <= tol:
                pinned, since = "upper", int(r["iteration"])
                break
            if abs(v - r["reach_low"]) <= tol:
                pinned, since = "lower", int(r["iteration"])
                break
        final.append({"factor": f, "gain": v, "pinned": pinned, "pinned_since": since, "omega": float(omega),
                      "rho_d": float(rho_d), "rho_max": res.rho_max, "distance": abs(res.rho_max - rho_d),
                      "converged": res.converged})
    return pd.DataFrame(final), hist


# ------------------------------------------------------------------ integrators
def integrator_check(arm, omega: float = np.pi, trials=(7, 9), levels=None, radau_rtol: float = 1e-8) -> pd.DataFrame:
    """|rho|max of Table 4 trials by the Magnus engine at several settings and by scipy's Radau.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    trials : sequence of int
        Table 4 trial numbers (1-9).
    levels : dict, optional
        Default :data:`TABLE3_LEVELS`.
    radau_rtol : float
        Relative tolerance of :func:`scipy.integrate.solve_ivp` (Radau) on
        :math:`\\dot\\Phi = P\\Phi`; ``atol = radau_rtol / 100``. ``0`` skips Radau.

    Returns
    -------
    DataFrame
        ``trial, method, steps, rho_max, diff`` (against magnus6 with 16384 steps).
    """
    gains = _l9_gains(levels)
    idx = np.asarray(trials) - 1
    g = {f: gains[f][idx] for f in FACTORS}
    settings = [("magnus4 (arm default)", None, None), ("magnus4", 1024, "magnus4"), ("magnus4", 4096, "magnus4"),
                ("magnus6", 1024, "magnus6"), ("magnus6", 4096, "magnus6"), ("magnus6", 16384, "magnus6")]
    out = {}
    for label, steps, method in settings:
        r = floquet(arm, omega, g, steps=steps, method=method)
        used = getattr(r, "steps_used", np.full(len(idx), r.steps))
        out[(label, steps)] = (r.rho_max, used)
    ref = out[("magnus6", 16384)][0]
    rows = []
    for (label, _), (rho, used) in out.items():
        for j, tr in enumerate(trials):
            rows.append({"trial": int(tr), "method": label, "steps": int(used[j]), "rho_max": float(rho[j]),
                         "diff": float(rho[j] - ref[j])})
    if radau_rtol:
        sys_ = closed_loop(arm, omega, g)
        n = 2 * arm.n
        for j, tr in enumerate(trials):
            sub = sys_.subset([j])
            sol = solve_ivp(lambda t, x: (sub.P(np.array([t]))[0, 0] @ x.reshape(n, n)).ravel(), (0.0, sys_.period),
                            np.eye(n).ravel(), method="Radau", rtol=radau_rtol, atol=radau_rtol / 100)
            if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
                raise NumericalError(f"integrator_check: scipy Radau (rtol {radau_rtol:g}) failed for Table 4 trial "
                                     f"{int(tr)} at Omega = {omega:.6g} rad/s: {sol.message}")
            rho = float(np.abs(np.linalg.eigvals(sol.y[:, -1].reshape(n, n))).max())
            rows.append({"trial": int(tr), "method": f"scipy Radau rtol={radau_rtol:g}", "steps": int(sol.t.size - 1),
                         "rho_max": rho, "diff": rho - float(ref[j])})
    return pd.DataFrame(rows)
