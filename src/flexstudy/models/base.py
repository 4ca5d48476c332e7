"""The interface every arm model implements."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import ConfigError
from .modes import ModalConstants
from .motion import HarmonicLaw

__all__ = ["ArmModel"]


@dataclass
class ArmModel:
    """Base class of the arm models.

    An arm has ``n`` generalized coordinates :math:`q` (the actuated joints
    first, then the elastic modal coordinates), a fundamental motion
    :math:`q^R(t)` of the actuated joints with :math:`q_e^R = 0`, and PD gains
    ``kp1..`` / ``kd1..`` on the actuated joints (single-link eq. 37, T-R eq. 12).

    Subclasses implement :meth:`mass`, :meth:`bias`, :meth:`linear_matrices`
    and :meth:`tip`; everything else is shared.

    Attributes
    ----------
    name : str
        Arm name (from the arm file).
    params : dict
        Physical parameters, SI units.
    modes : ModalConstants
        Modal constants of the flexible link.
    laws : list of HarmonicLaw
        One motion law per actuated joint.
    numerics : dict
        Floquet engine settings (``method``, ``steps``) and periodic-solver settings.
    source : str
        The file the arm was read from (for error messages).
    """

    name: str
    params: dict
    modes: ModalConstants
    laws: list
    numerics: dict = field(default_factory=dict)
    source: str = "<memory>"
    options: dict = field(default_factory=dict)

    kind: ClassVar[str] = "base"
    # The labels below are class-level for the fixed kinds; a model whose joints come from its
    # arm file (``ChainArm``) sets them per instance in ``__post_init__``, before calling
    # ``super().__post_init__()``.  Read them from the instance (``arm.force_units``), never the class.
    #: names of the actuated coordinates, for tables and messages
    actuated_names: ClassVar[tuple] = ()
    #: units of the actuator forces, one per actuated joint
    force_units: ClassVar[tuple] = ()
    #: names of the actuator forces
    force_names: ClassVar[tuple] = ()
    #: units of the actuated coordinates
    joint_units: ClassVar[tuple] = ()

    def __post_init__(self):
        """Model-specific checks of the parameters (subclasses extend this)."""
        if len(self.laws) != self.n_actuated:
            raise ConfigError(
                f"{self.source}: motion: expected {self.n_actuated} law(s), one per actuated joint "
                f"{list(self.actuated_names)}; got {len(self.laws)}"
            )

    # -- sizes ---------------------------------------------------------------
    @property
    def n_actuated(self) -> int:
        return len(self.actuated_names)

    @property
    def n_modes(self) -> int:
        return self.modes.n_modes

    @property
    def n(self) -> int:
        """Number of generalized coordinates."""
        return self.n_actuated + self.n_modes

    @property
    def gain_names(self) -> list:
        """PD gain names in factor order: ``kp1.. kpA, kd1.. kdA``."""
        a = self.n_actuated
        return [f"kp{i + 1}" for i in range(a)] + [f"kd{i + 1}" for i in range(a)]

    @property
    def coordinate_labels(self) -> list:
        """Labels of the perturbations y1..yn for tables and figures."""
        act = [f"Δ{a}" for a in self.actuated_names]
        el = ["q_e"] if self.n_modes == 1 else [f"q_e{i + 1}" for i in range(self.n_modes)]
        return act + el

    @property
    def coordinate_units(self) -> list:
        """Units of y1..yn (the modal coordinates are dimensionless amplitudes of X_i, in m)."""
        return list(self.joint_units) + ["m"] * self.n_modes

    # -- fundamental motion --------------------------------------------------
    def fundamental(self, t, omega: float):
        """Return :math:`q^R, \\dot q^R, \\ddot q^R`, each of shape (nt, n), elastic entries 0."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.zeros((t.size, self.n))
        qd = np.zeros_like(q)
        qdd = np.zeros_like(q)
        for j, law in enumerate(self.laws):
            q[:, j], qd[:, j], qdd[:, j] = law(t, omega)
        return q, qd, qdd

    # -- gains ---------------------------------------------------------------
    def gain_matrices(self, gains: dict):
        """Build the batch of PD matrices :math:`K_P, K_D` (eq. 39 / T-R eq. 14).

        Parameters
        ----------
        gains : dict
            ``{"kp1": array_like, ...}``, every name of :attr:`gain_names`; the
            values broadcast to one batch shape (B,).

        Returns
        -------
        kp, kd : ndarray, shape (B, n, n)
        """
        names = self.gain_names
        missing = [g for g in names if g not in gains]
        extra = [g for g in gains if g not in names]
        if missing or extra:
            raise ConfigError(
                f"arm '{self.name}': gains must be exactly {names}; "
                f"missing {missing}, unexpected {extra}"
            )
        vals = np.broadcast_arrays(*[np.atleast_1d(np.asarray(gains[g], dtype=float)) for g in names])
        vals = [v.ravel() for v in vals]
        for g, v in zip(names, vals):
            if not np.all(np.isfinite(v)):
                raise ConfigError(f"arm '{self.name}': gain `{g}` must be finite; got {v.tolist()!r}")
        b = vals[0].size
        a = self.n_actuated
        kp = np.zeros((b, self.n, self.n))
        kd = np.zeros((b, self.n, self.n))
        for j in range(a):
            kp[:, j, j] = vals[j]
            kd[:, j, j] = vals[a + j]
        return kp, kd

    # -- to be supplied by each model ---------------------------------------
    def mass(self, q):  # pragma: no cover - interface
        """Mass matrix :math:`M(q)`, shape (nt, n, n)."""
        raise NotImplementedError

    def bias(self, q, qd):  # pragma: no cover - interface
        """Bias forces :math:`C(q,\\dot q)\\dot q + g(q) + ` drag + elastic forces, shape (nt, n)."""
        raise NotImplementedError

    def linear_matrices(self, t, omega: float):  # pragma: no cover - interface
        """Linearized :math:`M_L, C_L, K_L` (nt, n, n) and :math:`h_L` (nt, n) about the fundamental motion."""
        raise NotImplementedError

    def tip(self, q):  # pragma: no cover - interface
        """Tip position :math:`x_E, y_E` (m), each shape (nt,)."""
        raise NotImplementedError

    # -- shared --------------------------------------------------------------
    def generalized_forces(self, q, qd, qdd):
        """Forces :math:`M(q)\\ddot q + b(q, \\dot q)` the joints must supply, shape (nt, n)."""
        return np.einsum("tij,tj->ti", self.mass(q), qdd) + self.bias(q, qd)

    def actuator_forces(self, q, qd, qdd):
        """Actuator torques/forces (the actuated rows of the equations of motion), shape (nt, A)."""
        return self.generalized_forces(q, qd, qdd)[:, : self.n_actuated]

    def rigid_actuator_forces(self, t, omega: float):
        """Actuator forces of the fundamental (rigid) motion, :math:`q_e = 0` (single-link eq. 20)."""
        q, qd, qdd = self.fundamental(t, omega)
        return self.actuator_forces(q, qd, qdd)

    def mode_tip_deflection(self, q):
        """Tip deflection :math:`w_E = \\sum_i X_i(l) q_{ei}` (m), shape (nt,)."""
        return np.asarray(q)[:, self.n_actuated :] @ self.modes.X_tip

    def locked_frequencies(self, configuration=None) -> np.ndarray:
        """Natural frequencies (rad/s) of the elastic coordinates with every joint locked, ascending.

        :math:`\\sqrt{\\mathrm{eig}(K_{ee}, M_{ee})}` at :math:`q = (q_a, 0)`, :math:`\\dot q = 0`:
        :math:`M_{ee}` the elastic block of :math:`M(q)`, :math:`K_{ee} = \\partial b_e/\\partial q_e`
        the Hessian of the potential (central differences of :meth:`bias`, exact for the models'
        potentials, which are at most quadratic in :math:`q_e`).  With gravity it includes the
        second-order gravity terms; :mod:`flexstudy.models.fe_beam`, the reference, has none.

        Parameters
        ----------
        configuration : sequence of float, optional
            The joint coordinates (rad or m); default the motion offsets (the mean configuration).

        Returns
        -------
        ndarray, shape (N,)
        """
        from scipy.linalg import eigh

        a, n = self.n_actuated, self.n
        qa = [law.offset for law in self.laws] if configuration is None else configuration
        qa = np.asarray(qa, dtype=float).ravel()
        if qa.size != a:
            raise ConfigError(f"arm '{self.name}': `configuration`: expected {a} joint coordinate(s); got {qa.size}")
        q = np.concatenate([qa, np.zeros(self.n_modes)])
        h = 1e-6
        steps = np.concatenate([q + h * e for e in np.eye(n)[a:]] + [q - h * e for e in np.eye(n)[a:]]).reshape(-1, n)
        b = self.bias(steps, np.zeros_like(steps))[:, a:]
        k = (b[: self.n_modes] - b[self.n_modes:]) / (2.0 * h)
        m = self.mass(q[None])[0][a:, a:]
        return np.sqrt(eigh(0.5 * (k + k.T), m, eigvals_only=True))
