# The single-link arm of Quyen et al. (2023), Table I, with the physics the paper's model leaves out:
# the geometric (centrifugal and tangential-gravity) stiffening of the link by the axial force of the
# rigid motion.  Without it the elastic stiffness EI k* - qa'^2 m_ee turns negative above
# |qa'| = sqrt(EI k11 / m_ee) (spin softening), which a fast or long arm reaches within the period.
# The arm of the studies beyond the papers (config/sweeps.yaml); the papers' studies use single_link.yaml.
name: single_link_stiffened
description: Single-link arm of Table I with geometric stiffening (studies beyond the paper)
model: single_link
parameters:
  length: 0.9               # l, m
  area: 4.0e-4              # A, m^2
  density: 2710.0           # rho, kg/m^3
  second_moment: 1.33333e-8 # I = b h^3 / 12, m^4
  youngs_modulus: 7.11e10   # E, N/m^2
  hub_inertia: 5.86e-5      # J1 (link 1 and motor about O), kg m^2
  payload_mass: 0.1         # m_E, kg
  drag: 0.01                # alpha, N m s/rad
  gravity: 9.81             # g, m/s^2
  # validity (not in the paper): the 20 mm x 20 mm section follows from A and I (h = sqrt(12 I / A));
  # yield strength of a structural aluminium alloy (6061-T6, handbook minimum), an assumption
  yield_strength: 2.4e8     # Pa
options:
  geometric_stiffness: true
modes:
  count: 1
  # The paper's printed constants (C1 = -0.7046317896, D1, m11, k11*) are those of
  # beta_1 l = 1.875, not of the exact root 1.8751040687 of cos(b) cosh(b) = -1; it prints
  # X1 rounded to -2 (ours: -1.9998472 with beta_1 l = 1.875, as the T-R paper prints).
  beta_l: [1.875]
motion:
  # eq. (21): q_a = pi/2 + (pi/2) sin(Omega t)
  - {joint: q_a, offset: 1.5707963267948966, amplitude: 1.5707963267948966, waveform: sin}
numerics:
  method: magnus4
  tol: 1.0e-10              # requested accuracy of |rho|max (designs, tables); the engine picks the steps
  min_steps: 16             # coarsest Magnus step count of the engine's error estimate
  stiffness_theta: 12       # steps >= T * max spectral radius of P(t) / theta
  periodic_points: 401
  periodic_substeps: 64      # Magnus steps between output points (velocities to ~1e-7)
