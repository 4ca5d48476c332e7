"""Mode-count convergence with the closed loop's boundary condition: the hub free with its inertia, the joint PD on it.

A clamped-free assumed mode is the link's mode with the hub held.  Under PD control the hub
is neither held nor free: with a light hub (the single-link paper's :math:`J_1 = 5.9\\cdot10^{-5}`
kg m², against the link's :math:`\\rho A l^3/3 = 0.26` kg m²) the closed loop's elastic motion is
close to that of a link on a free hub, which clamped-free modes represent slowly.  This module
measures, for :math:`N = 1, 2, \\dots` assumed modes and fixed gains:

* the elastic natural frequencies of the arm at rest with its joints free (hub inertia only)
  and on the PD springs (:math:`K_P`), from the arm's mass matrix at the motion's offsets and the
  Hessian of its potential (no gravity), beside an independent reference, the Euler-Bernoulli FE
  model of :func:`flexstudy.models.fe_beam.free_hub_reference` (200 elements);
* the closed loop's Floquet multipliers (all of them, periodic Schur): :math:`|\\rho|_{\\max}` and
  the slowest elastic multiplier.

The slowest elastic multiplier
    Each multiplier's eigenvector :math:`v = (v_q, v_{\\dot q})` of the monodromy matrix is split
    by the mass matrix :math:`M` at the offsets into its joint and elastic parts: the elastic
    participation is :math:`p_e = v_e^H M_{ee} v_e / (v_a^H M_{aa} v_a + v_e^H M_{ee} v_e)` (both
    terms kg m², so joints and modal coordinates compare); a multiplier with :math:`p_e \\ge 1/2` is
    elastic, the slowest the largest of them.  Where every elastic multiplier lies below what the
    explicit product resolves (about :math:`10^{-10}|\\rho|_{\\max}`), the elastic modes are taken
    from the period-averaged state matrix instead and matched to a multiplier by their decay rate
    (:func:`_slowest_elastic`).  On the single-link arm with N >= 2 the fast hub pole
    (:math:`-K_D/J_1 \\approx -5\\cdot10^5` 1/s) makes every step map singular in floating point, the
    decomposition cannot separate the elastic multipliers, and the table gives the averaged
    system's estimate, flagged (``rho_elastic_is_floquet = False``).
"""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd

from ..engine.linsys import closed_loop
from ..engine.stability import floquet
from ..errors import ConfigError
from ..models.arms import arm_from_dict
from ..models.fe_beam import free_hub_reference
from ..models.modes import clamped_free_roots

__all__ = ["with_mode_count", "free_hub_frequencies", "elastic_participation", "closed_loop_mode_convergence",
           "CLOSED_LOOP_NOTE"]

#: The note of the closed-loop mode-convergence table.
CLOSED_LOOP_NOTE = (
    "paper's model with N clamped-free assumed modes (the file's beta_1 l, exact roots for added modes), the "
    "designed N = 1 gains fixed; omega_free_e*: elastic frequencies (rad/s) with the joints free (hub inertia "
    "only), omega_pd_e*: on the PD springs K_P, both at rest without gravity, *_fe: Euler-Bernoulli FE beam "
    "(200 elements); rho_elastic: slowest elastic Floquet multiplier (periodic Schur; rho_elastic_is_floquet "
    "false: the period-averaged system's estimate where the decomposition cannot separate it)")


def with_mode_count(data: dict, n: int) -> dict:
    """A copy of arm-file content with ``n`` clamped-free modes on its flexible link(s): the file's
    ``beta_l`` for its first modes, the exact roots for the added ones."""
    d = copy.deepcopy(data)

    def change(modes):
        modes = dict(modes or {})
        roots = clamped_free_roots(int(n))
        given = modes.get("beta_l")
        if given is not None:
            k = min(int(n), len(given))
            roots[:k] = np.asarray(given[:k], dtype=float)
        return {"count": int(n), "beta_l": [float(b) for b in roots]}

    if d.get("model") == "chain":
        for link in d["chain"]:
            if link["body"].get("kind") == "flexible":
                link["body"]["modes"] = change(link["body"].get("modes"))
    else:
        d["modes"] = change(d.get("modes"))
    return d


def _without_gravity(data: dict) -> dict:
    d = copy.deepcopy(data)
    if "gravity" in (d.get("parameters") or {}):
        d["parameters"]["gravity"] = 0.0
    if isinstance(d.get("gravity"), dict):
        d["gravity"] = {**d["gravity"], "magnitude": 0.0}
    return d


def _rest_matrices(arm_data: dict, source: str):
    """Mass matrix and potential Hessian (no gravity) at the motion's offsets, and the arm."""
    arm = arm_from_dict(_without_gravity(arm_data), source)
    q0 = np.zeros(arm.n)
    q0[: arm.n_actuated] = [law.offset for law in arm.laws]
    M = arm.mass(q0[None])[0]
    # the potential is quadratic in the elastic coordinates and, without gravity, does not depend on
    # the joints: central differences are exact up to rounding
    h = 1e-3
    K = np.zeros((arm.n, arm.n))
    e = np.eye(arm.n) * h
    V = lambda q: float(arm.potential(q[None])[0])  # noqa: E731
    for i in range(arm.n):
        for j in range(i, arm.n):
            K[i, j] = K[j, i] = (V(q0 + e[i] + e[j]) - V(q0 + e[i] - e[j]) - V(q0 - e[i] + e[j])
                                 + V(q0 - e[i] - e[j])) / (4 * h * h)
    return arm, M, K


def free_hub_frequencies(arm_data: dict, gains: dict | None = None, source: str = "<arm>") -> np.ndarray:
    """Elastic natural frequencies (rad/s) of the assumed-mode model at rest with its joints free (hub inertia
    only) or, with ``gains``, on the PD springs :math:`K_P`: :math:`\\sqrt{\\mathrm{eig}(K, M)}` above the
    joints' modes, ascending, shape (N,).  No gravity (as the FE reference).  The joints' modes are taken
    to be the lowest (PD springs soft against the link, as the papers' gains: about 10 rad/s against
    490 rad/s on the single-link arm)."""
    from scipy.linalg import eigh

    arm, M, K = _rest_matrices(arm_data, source)
    na = arm.n_actuated
    for i in range(na):
        K[i, i] += float(np.atleast_1d((gains or {}).get(f"kp{i + 1}", 0.0))[0])
    lam = eigh(K, M, eigvals_only=True)
    return np.sqrt(np.abs(lam[na:]))


def elastic_participation(vectors: np.ndarray, M: np.ndarray, n_actuated: int) -> np.ndarray:
    """Elastic participation :math:`p_e` (module notes) of state eigenvectors, ``vectors`` (2n, k) -> (k,)."""
    n = M.shape[0]
    vq = vectors[:n]
    a, e = slice(0, n_actuated), slice(n_actuated, n)
    ja = np.einsum("ik,ij,jk->k", vq[a].conj(), M[a, a], vq[a]).real
    je = np.einsum("ik,ij,jk->k", vq[e].conj(), M[e, e], vq[e]).real
    return je / (ja + je)


#: Eigenvectors of the explicit monodromy product are used only for multipliers above this fraction of
#: |rho|max (below, ``eig`` of the product is round-off).
_RESOLVED = 1e-10


def _slowest_elastic(r, M, n_actuated, averaged):
    """The slowest elastic multiplier of a one-entry FloquetResult (module notes): its value, its
    log-modulus, whether it is the periodic Schur multiplier (else an estimate), its participation,
    how it was identified and the participation of |rho|max's eigenvector.

    ``participation``: the largest multiplier with :math:`p_e \\ge 1/2` among those whose eigenvectors
    the explicit product resolves.  Otherwise (every elastic multiplier far below |rho|max, where
    ``eig`` of the product is round-off) the elastic modes are found in the period-averaged state
    matrix ``averaged`` (its eigenvectors are accurate): ``averaged``, the periodic Schur multiplier
    whose exponent :math:`\\ln|\\rho|/T` is within 1 % of the real part of the slowest of them; or,
    where the decomposition left those multipliers unresolved, ``averaged_estimate``,
    :math:`e^{\\sigma T}` of the averaged system (an estimate, not a Floquet value)."""
    lam, vec = np.linalg.eig(r.monodromy[0])
    p_e = elastic_participation(vec, M, n_actuated)
    mod = np.abs(lam)
    top = int(np.argmax(mod))
    resolved = mod > _RESOLVED * mod[top]
    schur = r.multipliers[0]
    elastic = np.flatnonzero(resolved & (p_e >= 0.5))
    if elastic.size:
        k = elastic[np.argmax(mod[elastic])]
        j = int(np.argmin(np.abs(schur - lam[k])))
        return schur[j], float(r.log_moduli[0][j]), True, float(p_e[k]), "participation", float(p_e[top])
    mu, w = np.linalg.eig(averaged)
    p_avg = elastic_participation(w, M, n_actuated)
    el = np.argsort(-p_avg, kind="stable")[: M.shape[0] * 2 - 2 * n_actuated]
    slow = el[np.argmax(mu[el].real)]
    sigma = float(mu[slow].real)
    ok = ~r.schur_unresolved[0]
    with np.errstate(divide="ignore"):
        expo = np.where(ok, np.log(np.abs(schur)) / r.period, np.inf)
    k = int(np.argmin(np.abs(expo - sigma)))
    if abs(expo[k] - sigma) <= 0.01 * abs(sigma):
        return schur[k], float(r.log_moduli[0][k]), True, float(p_avg[slow]), "averaged", float(p_e[top])
    return (complex(np.exp(mu[slow] * r.period)), float(mu[slow].real * r.period), False, float(p_avg[slow]),
            "averaged_estimate", float(p_e[top]))


def closed_loop_mode_convergence(data: dict, case: str, omega: float, gains: dict, modes=(1, 2, 3, 4, 5, 6),
                                 source: str = "<arm>", study: str = "", elements: int = 200,
                                 count: int = 3) -> pd.DataFrame:
    """Closed-loop mode convergence of one case: one row per N assumed modes, the gains fixed.

    Parameters
    ----------
    data : dict
        Arm-file content whose model takes any number of modes (a single-link arm, or a chain).
    omega : float
        :math:`\\Omega`, rad/s.
    gains : dict
        ``{"kp1": float, "kd1": float, ...}`` (e.g. the designed N = 1 gains).
    modes : sequence of int
        The mode counts N.
    elements : int
        Elements of the FE reference.
    count : int
        Elastic frequencies reported.

    Returns
    -------
    DataFrame
        study, case, omega, n_modes, the gains, rho_max, rho_max_error_estimate,
        rho_max_elastic_participation, rho_elastic (modulus of the slowest elastic multiplier),
        rho_elastic_re, rho_elastic_im, rho_elastic_decay_rate (:math:`\\ln|\\rho|/T`, 1/s),
        rho_elastic_participation (:math:`p_e` of its mode), rho_elastic_by (``participation``,
        ``averaged`` or ``averaged_estimate``, see :func:`_slowest_elastic`), rho_elastic_is_floquet
        (False for an estimate), schur_unresolved, log_moduli_residual
        (:math:`|\\sum\\ln|\\rho_k| - \\int\\mathrm{tr}P|`),
        liouville_residual, steps, then ``omega_free_e<k>`` / ``omega_pd_e<k>`` (rad/s, the
        assumed-mode model with the joints free / on the PD springs; NaN above N) and their FE
        values ``omega_free_e<k>_fe`` / ``omega_pd_e<k>_fe``, ``rel_error_free_e1`` and
        ``rel_error_pd_e1`` (assumed modes against FE), and ``rel_change_rho_max`` /
        ``rel_change_rho_elastic`` from N - 1 to N.
    """
    if not modes or any(int(n) != n or n < 1 for n in modes):
        raise ConfigError(f"`modes` must be whole numbers >= 1; got {list(modes)!r}")
    g = {k: np.array([float(v)]) for k, v in gains.items()}
    fe_free = free_hub_reference(data, None, elements, count)
    fe_pd = free_hub_reference(data, gains, elements, count)
    rows = []
    for n in modes:
        d = with_mode_count(data, n)
        src = f"{source} [N={n}]"
        arm = arm_from_dict(d, src)
        r = floquet(arm, omega, g, all_multipliers=True)
        _, M, _ = _rest_matrices(d, src)
        sysm = closed_loop(arm, omega, g)
        tt = (np.arange(256) + 0.5) * r.period / 256
        averaged = np.asarray(sysm.P(tt), dtype=float)[:, 0].mean(axis=0)
        rho_e, log_e, exact, part, by, top_pe = _slowest_elastic(r, M, arm.n_actuated, averaged)
        wf = free_hub_frequencies(d, None, src)
        wp = free_hub_frequencies(d, gains, src)
        row = {"study": study, "case": case, "omega": float(omega), "n_modes": int(n),
               **{k: float(v) for k, v in gains.items()},
               "rho_max": float(r.rho_max[0]), "rho_max_error_estimate": float(r.error_estimate[0]),
               "rho_max_elastic_participation": top_pe,
               "rho_elastic": float(abs(rho_e)), "rho_elastic_re": float(rho_e.real), "rho_elastic_im": float(rho_e.imag),
               "rho_elastic_decay_rate": log_e / r.period,
               "rho_elastic_participation": part, "rho_elastic_by": by, "rho_elastic_is_floquet": bool(exact),
               "schur_unresolved": int(r.schur_unresolved[0].sum()),
               # |log prod|rho| - int tr P| (the log form: finite where unresolved multipliers put it far off)
               "log_moduli_residual": float(abs(r.log_moduli[0].sum() - r.trace_integral[0])),
               "liouville_residual": float(r.liouville_residual[0]),
               "steps": int(r.steps)}
        for k in range(count):
            row[f"omega_free_e{k + 1}"] = float(wf[k]) if k < wf.size else np.nan
            row[f"omega_free_e{k + 1}_fe"] = float(fe_free[k])
        for k in range(count):
            row[f"omega_pd_e{k + 1}"] = float(wp[k]) if k < wp.size else np.nan
            row[f"omega_pd_e{k + 1}_fe"] = float(fe_pd[k])
        row["rel_error_free_e1"] = row["omega_free_e1"] / row["omega_free_e1_fe"] - 1.0
        row["rel_error_pd_e1"] = row["omega_pd_e1"] / row["omega_pd_e1_fe"] - 1.0
        rows.append(row)
    df = pd.DataFrame(rows)
    for q in ("rho_max", "rho_elastic"):
        df[f"rel_change_{q}"] = (df[q] / df[q].shift(1) - 1.0).astype(float)
    return df

