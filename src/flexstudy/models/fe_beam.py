"""Finite-element reference for planar chains with locked joints (a verification tool).

Independent of the assumed-mode code (:mod:`flexstudy.models.modes`, :mod:`flexstudy.models`): it
reads the same chain description (the ``chain`` list of an arm file, :ref:`model: chain`) and
builds

- each flexible body from Euler-Bernoulli frame elements: Hermite cubics for the bending
  (consistent mass :math:`\\mu l_e/420\\,[156, 22l_e, \\dots]`, stiffness
  :math:`EI/l_e^3\\,[12, 6l_e, \\dots]`) and linear axial elements (:math:`EA/l_e`, consistent
  mass), nodes with (u, v, theta) in the base frame; no shear deformation, no rotary inertia of
  the cross-section (as the assumed-mode model);
- each rigid body, hub, payload and hub radius as a rigid body or a rigid offset slaved to the
  node it is attached to (:math:`u_s = u_m - \\theta_m r_y`, :math:`v_s = v_m + \\theta_m r_x`,
  :math:`\\theta_s = \\theta_m`);
- each joint locked at its coordinate in the given configuration: the two bodies share the
  node (revolute) or are joined by a rigid offset (prismatic); the base node is clamped.

The natural frequencies are the square roots of the generalized eigenvalues of (K, M)
(:meth:`LockedChainFE.frequencies`).  Gravity plays no part (a locked chain under gravity is not at
equilibrium about its undeformed shape).

Examples
--------
>>> fe = locked_chain_fe(chain, [0.0, 0.5], elements=100)   # doctest: +SKIP
>>> fe.frequencies(3)                                         # rad/s  # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["beam_element", "LockedChainFE", "locked_chain_fe", "single_link_as_chain", "with_modes",
           "locked_reference", "hub_beam_fe", "free_hub_reference"]


def beam_element(EI: float, EA: float, mu: float, le: float):
    """Stiffness and consistent mass of one planar frame element in its own axes.

    Parameters
    ----------
    EI : float
        Bending stiffness, N m^2.
    EA : float
        Axial stiffness, N.
    mu : float
        Mass per length :math:`\\rho A`, kg/m.
    le : float
        Element length, m.

    Returns
    -------
    K, M : ndarray, shape (6, 6)
        For the degrees of freedom (u1, v1, theta1, u2, v2, theta2): axial, transverse, slope.
    """
    K, M = np.zeros((6, 6)), np.zeros((6, 6))
    ax, bd = [0, 3], [1, 2, 4, 5]
    K[np.ix_(ax, ax)] = EA / le * np.array([[1.0, -1.0], [-1.0, 1.0]])
    M[np.ix_(ax, ax)] = mu * le / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    L = le
    K[np.ix_(bd, bd)] = EI / L**3 * np.array([
        [12.0, 6 * L, -12.0, 6 * L],
        [6 * L, 4 * L**2, -6 * L, 2 * L**2],
        [-12.0, -6 * L, 12.0, -6 * L],
        [6 * L, 2 * L**2, -6 * L, 4 * L**2],
    ])
    M[np.ix_(bd, bd)] = mu * L / 420.0 * np.array([
        [156.0, 22 * L, 54.0, -13 * L],
        [22 * L, 4 * L**2, 13 * L, -3 * L**2],
        [54.0, 13 * L, 156.0, -22 * L],
        [-13 * L, -3 * L**2, -22 * L, 4 * L**2],
    ])
    return K, M


def _rot(phi: float) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


@dataclass
class LockedChainFE:
    """Assembled stiffness and mass of a locked chain (independent degrees of freedom only).

    Attributes
    ----------
    K, M : ndarray, shape (n, n)
        N/m-type and kg-type matrices of the free node degrees of freedom (u, v in m; theta in rad).
    nodes : ndarray, shape (p, 2)
        Positions of every node in the base frame, m (slaved ones included).
    """

    K: np.ndarray
    M: np.ndarray
    nodes: np.ndarray

    def frequencies(self, n: int = 3) -> np.ndarray:
        """The ``n`` lowest natural frequencies, rad/s, ascending.

        Shift-invert Lanczos about 0 (:func:`scipy.sparse.linalg.eigsh`, ``sigma=0``: the largest
        :math:`1/\\omega^2` of :math:`K^{-1}M`, the clamped chain's K being positive definite), dense
        :func:`scipy.linalg.eigh` for a model too small for it.  Solving :math:`Kx = \\omega^2Mx`
        directly would give the lowest :math:`\\omega^2` an absolute error of rounding times the
        highest (element-level) one, 1e-4 relative at 200 elements.
        """
        n = int(n)
        if n + 1 >= self.K.shape[0]:
            from scipy.linalg import eigh

            return np.sqrt(eigh(self.K, self.M, eigvals_only=True)[:n])
        from scipy.sparse import csc_matrix
        from scipy.sparse.linalg import eigsh

        lam = eigsh(csc_matrix(self.K), k=n, M=csc_matrix(self.M), sigma=0.0, which="LM",
                    return_eigenvectors=False, tol=0)
        return np.sqrt(np.sort(lam))


class _Assembly:
    """Nodes, each either clamped, free (3 new dofs) or slaved to a free node by a rigid offset."""

    def __init__(self):
        self.pos: list = []      # node positions
        self.master: list = []   # index of the free node whose dofs it follows (None: clamped)
        self.A: list = []        # 3x3 map from the master's dofs to this node's
        self.dof: dict = {}      # free node -> first dof index
        self.entries_K: list = []
        self.entries_M: list = []

    def clamped(self, x) -> int:
        self.pos.append(np.asarray(x, dtype=float))
        self.master.append(None)
        self.A.append(np.zeros((3, 3)))
        return len(self.pos) - 1

    def free(self, x) -> int:
        i = self.clamped(x)
        self.master[i] = i
        self.A[i] = np.eye(3)
        self.dof[i] = 3 * len(self.dof)
        return i

    def slave(self, of: int, x) -> int:
        """A node rigidly attached to node ``of`` at position ``x``."""
        x = np.asarray(x, dtype=float)
        r = x - self.pos[of]
        R = np.array([[1.0, 0.0, -r[1]], [0.0, 1.0, r[0]], [0.0, 0.0, 1.0]])
        i = self.clamped(x)
        self.master[i] = self.master[of]
        self.A[i] = R @ self.A[of]
        return i

    def add(self, nodes, K, M):
        """Add matrices given in the dofs (u, v, theta) of ``nodes`` (in the base frame)."""
        self.entries_K.append((tuple(nodes), K))
        self.entries_M.append((tuple(nodes), M))

    def point(self, node: int, mass: float, inertia: float):
        if mass or inertia:
            self.add([node], np.zeros((3, 3)), np.diag([mass, mass, inertia]))

    def matrices(self):
        n = 3 * len(self.dof)
        K, M = np.zeros((n, n)), np.zeros((n, n))
        for entries, out in ((self.entries_K, K), (self.entries_M, M)):
            for nodes, a in entries:
                idx, maps = [], []
                for nd in nodes:
                    m = self.master[nd]
                    if m is None:
                        idx.append(None)
                        maps.append(None)
                    else:
                        idx.append(self.dof[m])
                        maps.append(self.A[nd])
                for p, (ip, Ap) in enumerate(zip(idx, maps)):
                    if ip is None:
                        continue
                    for q, (iq, Aq) in enumerate(zip(idx, maps)):
                        if iq is None:
                            continue
                        out[ip:ip + 3, iq:iq + 3] += Ap.T @ a[3 * p:3 * p + 3, 3 * q:3 * q + 3] @ Aq
        return K, M


def locked_chain_fe(chain: list, configuration, elements: int = 100) -> LockedChainFE:
    """Assemble the finite-element model of a chain with its joints locked.

    Parameters
    ----------
    chain : list of dict
        The ``chain`` entries of an arm file (``model: chain``), validated or of that form.
    configuration : sequence of float
        One joint coordinate per link (rad or m), e.g. the motion offsets (the mean configuration).
    elements : int
        Elements per flexible body (>= 1).

    Returns
    -------
    LockedChainFE

    Raises
    ------
    ConfigError
        If ``configuration`` does not have one entry per link or ``elements`` < 1.
    """
    q = np.asarray(configuration, dtype=float).ravel()
    if q.size != len(chain):
        raise ConfigError(f"`configuration`: expected {len(chain)} joint coordinate(s), one per link; got {q.size}")
    if int(elements) != elements or elements < 1:
        raise ConfigError(f"`elements`: expected a whole number >= 1; got {elements!r}")
    asm = _Assembly()
    p, phi = np.zeros(2), 0.0
    node = asm.clamped(p)
    for k, link in enumerate(chain):
        j, b = link["joint"], link["body"]
        if j["type"] == "revolute":
            phi += q[k]
        else:
            d = np.asarray(j["direction"], dtype=float)
            p = p + _rot(phi) @ (d / np.hypot(*d)) * q[k]
            node = asm.slave(node, p)
        R = _rot(phi)
        hub = b.get("hub", {})
        asm.point(node, float(hub.get("mass", 0.0)), float(hub.get("inertia", 0.0)))
        if b["kind"] == "rigid":
            length = float(b["length"])
            com = np.asarray(b.get("com", [0.5 * length, 0.0]), dtype=float)
            asm.point(asm.slave(node, p + R @ com), float(b["mass"]), float(b.get("inertia", 0.0)))
            p = p + R @ np.array([length, 0.0])
            node = asm.slave(node, p)
        else:
            length, r = float(b["length"]), float(hub.get("radius", 0.0))
            ei = float(b["youngs_modulus"]) * float(b["second_moment"])
            ea = float(b["youngs_modulus"]) * float(b["area"])
            mu = float(b["density"]) * float(b["area"])
            le = length / int(elements)
            Ke, Me = beam_element(ei, ea, mu, le)
            T = np.zeros((6, 6))  # local = T global, per node [[c, s, 0], [-s, c, 0], [0, 0, 1]]
            for o in (0, 3):
                T[o:o + 2, o:o + 2] = R.T
                T[o + 2, o + 2] = 1.0
            Kg, Mg = T.T @ Ke @ T, T.T @ Me @ T
            root = p + R @ np.array([r, 0.0])
            prev = asm.slave(node, root)
            for e in range(1, int(elements) + 1):
                nxt = asm.free(root + R @ np.array([e * le, 0.0]))
                asm.add([prev, nxt], Kg, Mg)
                prev = nxt
            p, node = root + R @ np.array([length, 0.0]), prev
        pay = b.get("payload", {})
        asm.point(node, float(pay.get("mass", 0.0)), float(pay.get("inertia", 0.0)))
    K, M = asm.matrices()
    return LockedChainFE(K=K, M=M, nodes=np.array(asm.pos))


def single_link_as_chain(params: dict) -> list:
    """The single-link arm's parameters (``model: single_link``) as a one-link ``chain`` list."""
    return [{
        "joint": {"type": "revolute"},
        "body": {
            "kind": "flexible", "length": params["length"], "area": params["area"], "density": params["density"],
            "youngs_modulus": params["youngs_modulus"], "second_moment": params["second_moment"],
            "hub": {"inertia": params.get("hub_inertia", 0.0)},
            "payload": {"mass": params.get("payload_mass", 0.0)},
        },
    }]


def with_modes(data: dict, shape: str, n: int) -> dict:
    """A copy of arm-file content with ``n`` modes of ``shape`` on every flexible body (no pinned beta_l)."""
    import copy

    d = copy.deepcopy(data)
    if d["model"] == "chain":
        for link in d["chain"]:
            if link["body"]["kind"] == "flexible":
                link["body"]["modes"] = {"count": n, "shape": shape}
    else:
        d["modes"] = {"count": n, "shape": shape}
    return d


def locked_reference(data: dict, elements: int = 100, count: int = 3) -> np.ndarray:
    """The first ``count`` frequencies (rad/s) of an arm file's FE model with its joints locked at the motion's
    offsets (a single-link arm as a one-link chain)."""
    conf = [m["offset"] for m in data["motion"]]
    chain = data["chain"] if data["model"] == "chain" else single_link_as_chain(data["parameters"])
    return locked_chain_fe(chain, conf, elements=elements).frequencies(count)


def hub_beam_fe(length: float, EI: float, mu: float, elements: int = 200, hub_inertia: float = 0.0,
                hub_radius: float = 0.0, carriage_mass: float | None = None, payload_mass: float = 0.0,
                hub_stiffness: float = 0.0, carriage_stiffness: float = 0.0):
    """Bending FE model of a link clamped to a hub that turns (and, optionally, translates) freely.

    The hub turns by :math:`\\theta` about its axis, with inertia ``hub_inertia`` and a torsional
    spring ``hub_stiffness`` (a PD joint's :math:`K_P`); the link is clamped on its rim at radius
    ``hub_radius``: its root node has :math:`v_0 = y + r\\theta`, :math:`\\theta_0 = \\theta`.  With a
    ``carriage_mass`` the hub axis also translates by :math:`y`, transversely to the link (a prismatic
    joint at right angles to it), carrying that mass on a spring ``carriage_stiffness``; without one
    the axis is pinned.  A point ``payload_mass`` sits at the tip.  Euler-Bernoulli elements
    (:func:`beam_element`, bending degrees of freedom only: the axial ones decouple), no gravity.

    Returns
    -------
    K, M : ndarray
        Stiffness and mass over (theta, [y], v_1, theta_1, ..., v_E, theta_E).
    hub : int
        Number of hub coordinates (1 or 2): the lowest ``hub`` modes are the hub's (rigid-body
        modes where it has no spring), the rest are elastic.
    """
    if int(elements) != elements or elements < 1:
        raise ConfigError(f"`elements` must be a whole number >= 1; got {elements!r}")
    for key, val in (("length", length), ("EI", EI), ("mu", mu)):
        if not (np.isfinite(val) and val > 0):
            raise ConfigError(f"`{key}` must be a finite number > 0; got {val!r}")
    le = length / elements
    Ke, Me = beam_element(EI, 1.0, mu, le)
    bd = [1, 2, 4, 5]
    Ke, Me = Ke[np.ix_(bd, bd)], Me[np.ix_(bd, bd)]
    nh = 1 if carriage_mass is None else 2
    n = nh + 2 * elements
    K, M = np.zeros((n, n)), np.zeros((n, n))
    # the first element's root node (v, theta) from the hub coordinates (theta, [y]): v = y + r theta
    idx0 = list(range(nh)) + [nh, nh + 1]
    T0 = np.zeros((4, nh + 2))
    T0[0, 0], T0[1, 0] = hub_radius, 1.0
    if nh == 2:
        T0[0, 1] = 1.0
    T0[2, nh], T0[3, nh + 1] = 1.0, 1.0
    K[np.ix_(idx0, idx0)] += T0.T @ Ke @ T0
    M[np.ix_(idx0, idx0)] += T0.T @ Me @ T0
    for e in range(1, elements):
        i = nh + 2 * (e - 1)
        K[i:i + 4, i:i + 4] += Ke
        M[i:i + 4, i:i + 4] += Me
    M[0, 0] += hub_inertia
    K[0, 0] += hub_stiffness
    if nh == 2:
        M[1, 1] += carriage_mass
        K[1, 1] += carriage_stiffness
    M[n - 2, n - 2] += payload_mass
    return K, M, nh


def free_hub_reference(data: dict, gains: dict | None = None, elements: int = 200, count: int = 3) -> np.ndarray:
    """The first ``count`` elastic frequencies (rad/s) of an arm file's flexible link with its joints free.

    The arm as a chain (a single-link arm as a one-link chain): the last body is flexible, on a
    revolute joint (its hub: inertia and rim radius); an optional prismatic joint before it moves
    the hub axis transversely to the link at the motion's offsets, carrying the masses of the
    bodies between.  ``gains`` (``kp1``, ``kp2``, ... of the actuated joints in order) become the
    joints' springs (the PD loop at rest; its damping does not change the undamped frequencies);
    omitted: the hub free with its inertia.  No gravity.  See :func:`hub_beam_fe`.

    Raises
    ------
    ConfigError
        For a chain this reference does not cover (another joint layout, a prismatic joint not
        transverse to the link).
    """
    chain = data["chain"] if data["model"] == "chain" else single_link_as_chain(data["parameters"])
    gains = gains or {}
    kp = [float(np.atleast_1d(gains.get(f"kp{i + 1}", 0.0))[0]) for i in range(len(chain))]
    link = chain[-1]
    body, joint = link["body"], link["joint"]
    if body.get("kind") != "flexible" or joint.get("type") != "revolute":
        raise ConfigError(f"arm '{data.get('name')}': the free-hub reference needs a flexible last body on a "
                          f"revolute joint; got {body.get('kind')!r} on {joint.get('type')!r}")
    hub = body.get("hub") or {}
    carriage, k_car = None, 0.0
    if len(chain) == 2:
        first = chain[0]
        if first["joint"].get("type") != "prismatic" or first["body"].get("kind") != "rigid":
            raise ConfigError(f"arm '{data.get('name')}': the free-hub reference needs a rigid body on a prismatic "
                              f"joint before the flexible link; got {first['body'].get('kind')!r} on "
                              f"{first['joint'].get('type')!r}")
        offsets = [m["offset"] for m in data["motion"]]
        d = np.asarray(first["joint"].get("direction", [1.0, 0.0]), dtype=float)
        ang = offsets[1]
        transverse = abs(-d[0] * np.sin(ang) + d[1] * np.cos(ang)) / np.linalg.norm(d)  # |d x link axis|
        if transverse < 1.0 - 1e-9:
            raise ConfigError(f"arm '{data.get('name')}': the free-hub reference needs the prismatic joint "
                              f"transverse to the link at the motion's offsets; |sin| = {transverse:.6g}")
        carriage = float(first["body"].get("mass", 0.0)) + float(hub.get("mass", 0.0))
        k_car = kp[0]
    elif len(chain) != 1:
        raise ConfigError(f"arm '{data.get('name')}': the free-hub reference covers one or two joints; "
                          f"got {len(chain)}")
    L = float(body["length"])
    EI = float(body["youngs_modulus"]) * float(body["second_moment"])
    mu = float(body["density"]) * float(body["area"])
    # in units of the link (L, mu L, EI): the eigenproblem is then well scaled
    K, M, nh = hub_beam_fe(1.0, 1.0, 1.0, elements, hub_inertia=float(hub.get("inertia", 0.0)) / (mu * L**3),
                           hub_radius=float(hub.get("radius", 0.0)) / L,
                           carriage_mass=None if carriage is None else carriage / (mu * L),
                           payload_mass=float((body.get("payload") or {}).get("mass", 0.0)) / (mu * L),
                           hub_stiffness=kp[-1] * L / EI, carriage_stiffness=k_car * L**3 / EI)
    from scipy.linalg import eigh

    lam = eigh(K, M, eigvals_only=True) * (EI / (mu * L**4))
    return np.sqrt(np.abs(lam[nh:nh + count]))  # above the hub modes (zero where the hub is free)
