# The two-flexible-link test arm: 0.5 m + 0.4 m aluminium flat bars 30 mm x 4 mm,
# elbow motor 0.3 kg / 1e-4 kg m^2, 0.1 kg payload, no gravity, straight (mean configuration 0, 0).
# E = 69 GPa reproduces the issue's converged 180-element reference 14.50 / 76.43 / 368.4 rad/s.
# Same chain structure as config/arms/rr_two_flexible.yaml (hub on both links, payload on link 2),
# so the two share one derivation.  tests/test_loaded_modes.py sets modes.count and modes.shape.
name: loaded_two_flexible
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
      second_moment: 1.6e-10    # 0.030 * 0.004^3 / 12, m^4
      modes: {count: 2}
      hub: {inertia: 1.0e-3}    # shoulder motor, kg m^2 (no part in the locked-joint frequencies)
  - joint: {name: q_a2, type: revolute}
    body:
      kind: flexible
      length: 0.4               # m
      area: 1.2e-4              # m^2
      density: 2700.0           # kg/m^3
      youngs_modulus: 6.9e10    # N/m^2
      second_moment: 1.6e-10    # m^4
      modes: {count: 2}
      hub: {mass: 0.3, inertia: 1.0e-4}   # elbow motor at the tip of link 1: kg, kg m^2
      payload: {mass: 0.1}      # kg
motion:
  - {joint: q_a1, offset: 0.0, amplitude: 0.5, waveform: sin}
  - {joint: q_a2, offset: 0.0, amplitude: 0.5, waveform: sin}
