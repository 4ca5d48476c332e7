"""Fundamental (rigid) motion laws of the actuated joints.

Each actuated joint follows a harmonic law

.. math:: q^R(t) = q_0 + a\\,w(\\Omega t),\\qquad w \\in \\{\\sin, \\cos\\},

single-link eq. (21) (:math:`q_0 = a = \\pi/2`, sine) and T-R eq. (31)
(:math:`q_0 = 0`, :math:`a = 0.025` m and :math:`\\pi/4`, cosine).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HarmonicLaw"]


@dataclass(frozen=True)
class HarmonicLaw:
    """A harmonic joint law :math:`q_0 + a\\,w(\\Omega t)`.

    Attributes
    ----------
    offset : float
        :math:`q_0` (rad or m).
    amplitude : float
        :math:`a` (rad or m).
    waveform : {"sin", "cos"}
        The function :math:`w`.
    """

    offset: float
    amplitude: float
    waveform: str = "sin"

    def __call__(self, t, omega: float):
        """Return position, velocity and acceleration at times ``t`` (s) for frequency ``omega`` (rad/s)."""
        ph = omega * np.asarray(t, dtype=float)
        a = self.amplitude
        if self.waveform == "sin":
            s, c = np.sin(ph), np.cos(ph)
            return self.offset + a * s, a * omega * c, -a * omega**2 * s
        c, s = np.cos(ph), np.sin(ph)
        return self.offset + a * c, -a * omega * s, -a * omega**2 * c
