# A revolute-revolute arm with both links flexible (two assumed modes each), moving in the
# horizontal plane (gravity normal to the plane of motion: magnitude 0 here), the classic
# two-flexible-link benchmark of flexible robotics (e.g. De Luca & Siciliano's planar two-link
# lightweight arm).  We could not check a published data set, so the data are realistic values
# for a laboratory arm of aluminium flat bars, reasoned below.  No hand-written model expresses
# this arm; its equations are derived by flexstudy.models.symbolic.
name: rr_two_flexible
description: RR arm in the horizontal plane, two flexible aluminium links (0.5 m and 0.4 m, 2 modes each)
# First locked-joint frequencies 26, 69, 405, 543 rad/s (4.2 Hz for link 1 carrying the elbow motor).
model: chain
gravity: {magnitude: 0.0, direction: [0.0, -1.0]}   # horizontal plane: gravity does no work
chain:
  - joint: {name: q_a1, type: revolute, drag: 0.02}  # shoulder, alpha1 N m s/rad
    body:
      kind: flexible
      length: 0.5               # l1, m
      area: 2.0e-4              # A = 40 mm x 5 mm, m^2
      density: 2700.0           # rho, kg/m^3 (aluminium)
      youngs_modulus: 7.0e10    # E, N/m^2
      second_moment: 4.1667e-10 # I = 0.040 * 0.005^3 / 12, m^4: EI = 29 N m^2
      modes: {count: 2}
      options: {geometric_stiffness: true}   # axial-force stiffening (not in the papers' model)
      yield_strength: 2.4e8     # Pa, aluminium 6061-T6 (validity: peak root stress over it)
      hub: {inertia: 2.0e-3}    # kg m^2: shoulder motor and gearbox, reflected
  - joint: {name: q_a2, type: revolute, drag: 0.01}  # elbow, alpha2 N m s/rad
    body:
      kind: flexible
      length: 0.4               # l2, m
      area: 7.5e-5              # A = 25 mm x 3 mm, m^2
      density: 2700.0           # rho, kg/m^3
      youngs_modulus: 7.0e10    # E, N/m^2
      second_moment: 5.625e-11  # I = 0.025 * 0.003^3 / 12, m^4: EI = 3.9 N m^2
      modes: {count: 2}
      options: {geometric_stiffness: true}   # axial-force stiffening (not in the papers' model)
      yield_strength: 2.4e8     # Pa, aluminium 6061-T6 (validity: peak root stress over it)
      hub: {mass: 0.4, inertia: 3.0e-4}   # elbow motor at the tip of link 1: kg, kg m^2
      payload: {mass: 0.05, inertia: 5.0e-6}   # m_E kg, kg m^2 about E
motion:
  # shoulder +-30 deg, elbow +-30 deg about 30 deg
  - {joint: q_a1, offset: 0.0, amplitude: 0.5235987755982988, waveform: sin}
  - {joint: q_a2, offset: 0.5235987755982988, amplitude: 0.5235987755982988, waveform: sin}
numerics:
  method: magnus4
  tol: 1.0e-10              # requested accuracy of |rho|max (designs, tables); the engine picks the steps
  min_steps: 16             # coarsest Magnus step count of the engine's error estimate
  stiffness_theta: 12
  periodic_points: 401
  periodic_substeps: 64
