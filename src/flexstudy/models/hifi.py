"""High-fidelity reference of the single-link arm: a geometrically exact ANCF cable model in Exudyn.

The link OE is discretized by ``elements`` ANCF cable elements (``ObjectANCFCable2D``,
Gerstmayr's absolute nodal coordinate formulation: nodal positions and slopes, the
exact nonlinear axial strain :math:`|r'| - 1` and the curvature of the deformed
centerline, so large rotation, foreshortening and the stiffening by the axial force
are all in it, with no assumed modes and no linearization).  The hub is a rigid
body of inertia :math:`J_1` pinned at O, the link is clamped to it, the payload
:math:`m_E` is a point mass at E and gravity acts along -y.  The hub is driven by the
closed-loop law of the paper (eq. 37) applied to the true hub angle,

.. math::
    \\tau = \\tau^R(t) - k_{p1}(q_a - q_a^R) - k_{d1}(\\dot q_a - \\dot q_a^R),

with :math:`\\tau^R` the rigid torque of eq. (20), plus the drag :math:`-\\alpha\\dot q_a`.
Starting from the rigid fundamental state at t = 0, the motion is integrated
(implicit generalized-alpha) until one period repeats the previous one; the last
period is returned on the uniform grid of :func:`flexstudy.response.periodic.periodic_response`.

Exudyn (``pip install exudyn``) is an optional dependency: nothing else in flexstudy
imports this module.  Axial stiffness EA is that of the Table I section (E A).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from ..errors import ConfigError, NumericalError

__all__ = ["exudyn_version", "hifi_response"]


def exudyn_version() -> str:
    """Version of the installed Exudyn, or raise ImportError."""
    import exudyn

    return str(getattr(getattr(exudyn, "config", None), "Version", lambda: exudyn.__version__)())


def _build(arm, omega: float, gains: dict, elements: int):
    import exudyn as exu
    import exudyn.itemInterface as eii

    p = arm.params
    l, mu = p["length"], p["density"] * p["area"]
    ei, ea = p["youngs_modulus"] * p["second_moment"], p["youngs_modulus"] * p["area"]
    g, me = p["gravity"], p["payload_mass"]
    kp, kd, alpha = float(gains["kp1"]), float(gains["kd1"]), p["drag"]
    law = arm.laws[0]
    q0, qd0, _ = (float(v[0]) for v in law(np.array([0.0]), omega))
    j_o = arm.rigid_inertia
    m_oe = mu * l

    def tau_rigid(t):
        # eq. (20): the rigid torque, drag compensation alpha qa^R' included
        qa, qad, qadd = law(np.array([t]), omega)
        return alpha * qad[0] + j_o * qadd[0] + g * l * (0.5 * m_oe + me) * np.cos(qa[0])

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground_node = mbs.AddNode(eii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m_ground = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
    c, s = np.cos(q0), np.sin(q0)
    # hub: reference angle 0, so its coordinate is the hub angle q_a itself
    hub = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, 0.0], initialCoordinates=[0.0, 0.0, q0],
                                          initialVelocities=[0.0, 0.0, qd0]))
    hub_body = mbs.AddObject(eii.ObjectRigidBody2D(mass=m_oe, inertia=p["hub_inertia"], nodeNumber=hub))
    for k in (0, 1):
        mk = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=hub, coordinate=k))
        mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[m_ground, mk]))
    m_hub_rigid = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=hub_body, localPosition=[0.0, 0.0, 0.0]))
    m_hub_angle = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=hub, coordinate=2))

    # straight link along q_a(0), moving rigidly with the hub
    h = l / elements
    nodes = []
    for k in range(elements + 1):
        x = k * h
        nodes.append(mbs.AddNode(eii.NodePoint2DSlope1(
            referenceCoordinates=[x * c, x * s, c, s],
            initialVelocities=[-qd0 * x * s, qd0 * x * c, -qd0 * s, qd0 * c])))
    cables = []
    for k in range(elements):
        cab = mbs.AddObject(eii.ObjectANCFCable2D(length=h, massPerLength=mu, bendingStiffness=ei, axialStiffness=ea,
                                                  nodeNumbers=[nodes[k], nodes[k + 1]]))
        cables.append(cab)
        if g:
            mm = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=cab))
            mbs.AddLoad(eii.LoadMassProportional(markerNumber=mm, loadVector=[0.0, -g, 0.0]))
    m_root = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=cables[0], localPosition=[0.0, 0.0, 0.0]))
    mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[m_hub_rigid, m_root], constrainedAxes=[1, 1, 0, 0, 0, 1]))

    if me > 0:
        pay = mbs.AddNode(eii.NodePoint2D(referenceCoordinates=[l * c, l * s],
                                          initialVelocities=[-qd0 * l * s, qd0 * l * c]))
        mbs.AddObject(eii.ObjectMassPoint2D(mass=me, nodeNumber=pay))
        for k in (0, 1):
            ma = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=nodes[-1], coordinate=k))
            mb = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=pay, coordinate=k))
            mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[ma, mb]))
        if g:
            mp = mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=pay))
            mbs.AddLoad(eii.LoadForceVector(markerNumber=mp, loadVector=[0.0, -me * g, 0.0]))

    def control_force(mbs_, t, item, u, v, k_, d_, offset):
        # the connector applies -f to the hub angle u: f = -(tau - alpha qa')
        qa, qad, _ = law(np.array([t]), omega)
        tau = tau_rigid(t) - kp * (u - qa[0]) - kd * (v - qad[0])
        return -(tau - alpha * v)

    mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(markerNumbers=[m_ground, m_hub_angle], stiffness=0.0,
                                                            damping=0.0, springForceUserFunction=control_force))
    sensors = {
        "hub": mbs.AddSensor(eii.SensorNode(nodeNumber=hub, storeInternal=True,
                                            outputVariableType=exu.OutputVariableType.Coordinates)),
        "hub_t": mbs.AddSensor(eii.SensorNode(nodeNumber=hub, storeInternal=True,
                                              outputVariableType=exu.OutputVariableType.Coordinates_t)),
        "tip": mbs.AddSensor(eii.SensorNode(nodeNumber=nodes[-1], storeInternal=True,
                                            outputVariableType=exu.OutputVariableType.Position)),
    }
    mbs.Assemble()
    return SC, mbs, sensors, tau_rigid


def hifi_response(arm, omega: float, gains: dict, elements: int = 16, steps_per_period: int = 4000,
                  max_periods: int = 60, min_periods: int = 6, tol: float = 1e-6, points: int | None = None,
                  spectral_radius: float = 0.8, logger=None):
    """Periodic closed-loop response of the ANCF model of a single-link arm.

    Parameters
    ----------
    arm : SingleLinkArm
        Parameters, motion law and rigid inertia (its modal data are not used).
    omega : float
        :math:`\\Omega`, rad/s.
    gains : dict
        ``{"kp1": float, "kd1": float}``.
    elements : int
        ANCF cable elements of the link.
    steps_per_period : int
        Time steps per period; rounded up to a multiple of ``points - 1``.
    max_periods, min_periods : int
        The integration stops after the first period (>= ``min_periods``) whose
        :math:`\\max|\\Delta q_a|` and :math:`\\max|w_E|` differ from those of the previous
        period by less than ``tol`` relative; a ``NumericalError`` if none by ``max_periods``.
    points : int, optional
        Output points over [0, T] inclusive (default ``arm.numerics.periodic_points``).
    spectral_radius : float
        :math:`\\rho_\\infty` of the generalized-alpha integrator (damps the unresolved
        axial and high bending modes of the mesh).

    Returns
    -------
    df : DataFrame
        t, y1 (= q_a - q_a^R, rad), dy1 (rad/s), w_E (tip deflection normal to the hub
        axis, m), u_E (tip displacement along it, m), x_E, y_E (m), tau1 (N m) over the last period.
    meta : dict
        exudyn version, elements, steps per period, periods, periodicity residuals, runtime.
    """
    import exudyn as exu

    if arm.kind != "single_link":
        raise ConfigError(f"hifi_response: a single-link arm is needed; got model kind {arm.kind!r}")
    points = int(points or arm.numerics["periodic_points"])
    intervals = points - 1
    sub = max(1, int(np.ceil(steps_per_period / intervals)))
    steps = intervals * sub
    period = 2.0 * np.pi / omega
    h = period / steps
    t0 = time.perf_counter()
    SC, mbs, sensors, tau_rigid = _build(arm, omega, gains, elements)
    settings = exu.SimulationSettings()
    settings.timeIntegration.verboseMode = 0
    settings.timeIntegration.generalizedAlpha.spectralRadius = spectral_radius
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = 0.5 * h
    settings.show.statistics = False
    settings.show.computationTime = False
    law = arm.laws[0]
    l = arm.params["length"]

    history = []
    r_y = r_w = float("inf")  # periodicity residuals, known from the second period on
    periods_done = 0
    while True:
        batch = min_periods if periods_done == 0 else 1
        settings.timeIntegration.startTime = periods_done * period
        settings.timeIntegration.endTime = (periods_done + batch) * period
        settings.timeIntegration.numberOfSteps = batch * steps
        ok = exu.SolveDynamic(mbs, settings, updateInitialValues=True)
        if not ok:
            raise NumericalError(f"hifi: Exudyn's time integration failed at Omega = {omega:.6g} rad/s")
        periods_done += batch
        hub = np.asarray(mbs.GetSensorStoredData(sensors["hub"]))
        hub_t = np.asarray(mbs.GetSensorStoredData(sensors["hub_t"]))
        tip = np.asarray(mbs.GetSensorStoredData(sensors["tip"]))
        tl = hub[:, 0] - (periods_done - 1) * period
        keep = tl > -0.25 * h
        tgrid = np.linspace(0.0, period, points)
        idx = np.array([np.argmin(np.abs(tl - tg)) for tg in tgrid])
        if np.max(np.abs(tl[idx] - tgrid)) > 0.25 * h or not keep.any():
            raise NumericalError("hifi: sensor samples do not fall on the output grid")
        qa, qad, xe, ye = hub[idx, 3], hub_t[idx, 3], tip[idx, 1], tip[idx, 2]
        qR, qdR, _ = law(tgrid, omega)
        y1, dy1 = qa - qR, qad - qdR
        w = -xe * np.sin(qa) + ye * np.cos(qa)
        u = xe * np.cos(qa) + ye * np.sin(qa) - l
        kp, kd = float(gains["kp1"]), float(gains["kd1"])
        tau = np.array([tau_rigid(tt + (periods_done - 1) * period) for tt in tgrid]) - kp * y1 - kd * dy1
        history.append((y1, w))
        frame = pd.DataFrame({"t": tgrid, "y1": y1, "dy1": dy1, "w_E": w, "u_E": u, "x_E": xe, "y_E": ye, "tau1": tau})
        if len(history) >= 2:
            (ya, wa), (yb, wb) = history[-2], history[-1]
            r_y = float(np.max(np.abs(yb - ya)) / max(np.max(np.abs(yb)), 1e-300))
            r_w = float(np.max(np.abs(wb - wa)) / max(np.max(np.abs(wb)), 1e-300))
            if logger:
                logger.info("hifi Omega = %.6g: period %d, periodicity residual y1 %.3g, w_E %.3g",
                            omega, periods_done, r_y, r_w)
            if max(r_y, r_w) < tol:
                break
        if periods_done >= max_periods:
            raise NumericalError(f"hifi: no periodic state within {max_periods} periods at Omega = {omega:.6g} rad/s "
                                 f"(last residuals {r_y:.3g}, {r_w:.3g})")
    meta = {"exudyn": exudyn_version(), "elements": int(elements), "steps_per_period": int(steps),
            "periods": int(periods_done), "periodicity_residual_y1": r_y, "periodicity_residual_w_E": r_w,
            "spectral_radius": float(spectral_radius), "runtime_s": time.perf_counter() - t0,
            "omega": float(omega), "gains": {k: float(v) for k, v in gains.items()}}
    return frame, meta
