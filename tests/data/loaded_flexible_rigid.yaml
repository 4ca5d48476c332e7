# A flexible inner link carrying a rigid outer link whose centre of mass is off its axis, elbow bent
# 1 rad (mean configuration): the loaded shapes of link 1 carry the outboard mass, first moment and
# inertia about its tip.  No gravity.  tests/test_loaded_modes.py sets modes.count and modes.shape.
name: loaded_flexible_rigid
model: chain
gravity: {magnitude: 0.0}
chain:
  - joint: {name: q_a1, type: revolute}
    body:
      kind: flexible
      length: 0.5               # m
      area: 1.2e-4              # 30 mm x 4 mm, m^2
      density: 2700.0           # kg/m^3
      youngs_modulus: 6.9e10    # N/m^2
      second_moment: 1.6e-10    # m^4
      modes: {count: 2}
      hub: {inertia: 1.0e-3}    # kg m^2
  - joint: {name: q_a2, type: revolute}
    body:
      kind: rigid
      mass: 0.4                 # kg
      length: 0.3               # m
      com: [0.2, 0.03]          # m, off the axis
      inertia: 3.0e-3           # kg m^2 about the centre of mass
      hub: {mass: 0.3, inertia: 1.0e-4}   # elbow motor: kg, kg m^2
      payload: {mass: 0.1, inertia: 2.0e-5}   # kg, kg m^2
motion:
  - {joint: q_a1, offset: 0.0, amplitude: 0.5, waveform: sin}
  - {joint: q_a2, offset: 1.0, amplitude: 0.5, waveform: sin}
