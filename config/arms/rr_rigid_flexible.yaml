# A revolute-revolute arm in the vertical plane: rigid aluminium link 1, flexible aluminium link 2
# with two assumed modes and a tip payload.  No hand-written model expresses it; its equations are
# derived by flexstudy.models.symbolic.  Values: a laboratory-scale arm, reasoned below.
name: rr_rigid_flexible
description: RR arm, rigid link 1 (0.3 m), flexible aluminium link 2 (0.5 m, 2 modes), 50 g tip payload
model: chain
gravity: {magnitude: 9.81, direction: [0.0, -1.0]}   # vertical plane, angles from the horizontal
chain:
  - joint: {name: q_a1, type: revolute, drag: 0.02}  # shoulder, alpha1 N m s/rad
    body:
      kind: rigid
      mass: 0.5                 # kg: aluminium tube with the elbow motor bracket
      length: 0.3               # m, shoulder to elbow
      com: [0.15, 0.0]          # m, mid-length
      inertia: 3.75e-3          # kg m^2 about the COM, m L^2 / 12
      hub: {inertia: 1.0e-3}    # kg m^2: shoulder motor rotor and gearbox, reflected
  - joint: {name: q_a2, type: revolute, drag: 0.01}  # elbow, alpha2 N m s/rad
    body:
      kind: flexible
      length: 0.5               # l2, m
      area: 7.5e-5              # A = 25 mm x 3 mm, m^2
      density: 2700.0           # rho, kg/m^3 (aluminium)
      youngs_modulus: 7.0e10    # E, N/m^2 (aluminium)
      second_moment: 5.625e-11  # I = b h^3 / 12 = 0.025 * 0.003^3 / 12, m^4 (bending in the arm's plane)
      modes: {count: 2}         # exact roots of cos(b) cosh(b) = -1
      options: {geometric_stiffness: true}   # axial-force stiffening (not in the papers' model)
      yield_strength: 2.4e8     # Pa, aluminium 6061-T6 (validity: peak root stress over it)
      hub: {mass: 0.3, inertia: 2.0e-4}   # elbow motor: kg at the elbow, kg m^2 about it
      payload: {mass: 0.05, inertia: 1.0e-5}   # m_E kg, rotary inertia kg m^2 about E
motion:
  # shoulder swings +-30 deg about the horizontal, elbow +-45 deg about straight
  - {joint: q_a1, offset: 0.0, amplitude: 0.5235987755982988, waveform: sin}
  - {joint: q_a2, offset: 0.0, amplitude: 0.7853981633974483, waveform: sin}
numerics:
  method: magnus4
  tol: 1.0e-10              # requested accuracy of |rho|max (designs, tables); the engine picks the steps
  min_steps: 16             # coarsest Magnus step count of the engine's error estimate
  stiffness_theta: 12
  periodic_points: 401
  periodic_substeps: 64
