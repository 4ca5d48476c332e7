# Worked example (not in either paper): a shorter steel single-link arm with a heavier payload
# and a smaller swing. beta_l is omitted, so the exact roots of cos(b) cosh(b) = -1 are used.  Beyond
# the papers' model, the axial force of the rigid motion stiffens the link (options.geometric_stiffness).
name: steel_single_link
description: Steel flat bar 0.6 m x 20 mm x 5 mm, 0.2 kg payload, quarter-turn swing
model: single_link
parameters:
  length: 0.6               # l, m
  area: 1.0e-4              # A = 20 mm x 5 mm, m^2
  density: 7850.0           # rho, kg/m^3 (steel)
  second_moment: 2.0833e-10 # I = b h^3 / 12 with b = 20 mm, h = 5 mm, m^4
  youngs_modulus: 2.1e11    # E, N/m^2 (steel)
  hub_inertia: 1.0e-4       # J1, kg m^2
  payload_mass: 0.2         # m_E, kg
  drag: 0.02                # alpha, N m s/rad
  gravity: 9.81             # g, m/s^2
  yield_strength: 2.35e8    # Pa, structural steel S235 (validity: peak root stress over it)
options:
  geometric_stiffness: true # centrifugal and tangential-gravity stiffening (not in the papers' model)
modes:
  count: 1                  # beta_l omitted: exact root 1.8751040687...
motion:
  # q_a = pi/2 + (pi/4) sin(Omega t)
  - {joint: q_a, offset: 1.5707963267948966, amplitude: 0.7853981633974483, waveform: sin}
numerics:
  method: magnus4
  tol: 1.0e-10              # requested accuracy of |rho|max (designs, tables); the engine picks the steps
  min_steps: 16             # coarsest Magnus step count of the engine's error estimate
  stiffness_theta: 12
  periodic_points: 401
  periodic_substeps: 64      # Magnus steps between output points (velocities to ~1e-7)
