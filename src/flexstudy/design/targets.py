"""Design targets: the largest Floquet multiplier modulus rho_d or the decay rate sigma_d.

A closed loop with largest multiplier modulus :math:`|\\rho|_{\\max}` over the
period :math:`T = 2\\pi/\\Omega` shrinks the slowest perturbation by
:math:`|\\rho|_{\\max}` per period, i.e. like :math:`e^{\\sigma t}` with the
Floquet decay rate

.. math::
    \\sigma = \\frac{\\ln|\\rho|_{\\max}}{T} = \\frac{\\Omega\\ln|\\rho|_{\\max}}{2\\pi}\\quad(1/s).

A fixed :math:`\\rho_d` is therefore a different decay rate at every
:math:`\\Omega` (the T-R paper raises :math:`\\rho_d` from 0.4 at :math:`\\pi` to 0.9 at
:math:`9\\pi` for this reason).  Wherever a case or a gain schedule takes a target it
accepts either ``rho_d`` in (0, 1) or ``decay_rate`` :math:`\\sigma_d < 0`; the latter is
converted at each :math:`\\Omega` to :math:`\\rho_d = e^{\\sigma_d T}`, so the Taguchi SNR
(eq. 49) and every design step see one :math:`\\rho_d`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError

__all__ = ["decay_rate", "rho_from_decay_rate", "resolve_target"]


def decay_rate(rho_max, omega):
    """Floquet decay rate :math:`\\sigma = \\Omega\\ln|\\rho|_{\\max}/(2\\pi)`, 1/s (negative when stable).

    Parameters
    ----------
    rho_max : float or array_like
        :math:`|\\rho|_{\\max}` > 0.
    omega : float or array_like
        :math:`\\Omega` > 0, rad/s.
    """
    return np.log(np.asarray(rho_max, dtype=float)) * np.asarray(omega, dtype=float) / (2.0 * math.pi)


def rho_from_decay_rate(sigma, omega):
    """:math:`\\rho_d = e^{\\sigma T}`, :math:`T = 2\\pi/\\Omega`, the multiplier modulus of decay rate ``sigma`` (1/s)."""
    return np.exp(np.asarray(sigma, dtype=float) * 2.0 * math.pi / np.asarray(omega, dtype=float))


def resolve_target(spec: dict, omega: float, where: str = "target") -> tuple[float, float]:
    """The target of a case or schedule at one :math:`\\Omega` as ``(rho_d, decay_rate_d)``.

    Parameters
    ----------
    spec : dict
        Holds exactly one of ``rho_d`` (in (0, 1)) and ``decay_rate`` (< 0, 1/s).
    omega : float
        :math:`\\Omega`, rad/s.
    where : str
        Key path for messages.

    Raises
    ------
    ConfigError
        If neither or both are given, or a value is out of range.
    """
    has_rho, has_sigma = "rho_d" in spec, "decay_rate" in spec
    if has_rho == has_sigma:
        raise ConfigError(f"{where}: expected exactly one of `rho_d` and `decay_rate`; got "
                          f"{sorted(k for k in ('rho_d', 'decay_rate') if k in spec) or 'neither'}")
    if has_rho:
        rho = float(spec["rho_d"])
        if not 0.0 < rho < 1.0:
            raise ConfigError(f"{where}.rho_d: expected a number in (0, 1); got {spec['rho_d']!r}")
        return rho, float(decay_rate(rho, omega))
    sigma = float(spec["decay_rate"])
    if not (math.isfinite(sigma) and sigma < 0.0):
        raise ConfigError(f"{where}.decay_rate: expected a finite number < 0 (1/s); got {spec['decay_rate']!r}")
    rho = float(rho_from_decay_rate(sigma, omega))
    if not 0.0 < rho < 1.0:
        raise ConfigError(f"{where}.decay_rate: {sigma} 1/s at Omega = {omega:.6g} rad/s gives rho_d = {rho!r}, "
                          "outside (0, 1) in double precision")
    return rho, sigma
