# A tiny design-space sweep for the workflow tests (tests/test_sweep_workflow.py)
sweeps:
  smoke:
    arm: config/arms/single_link.yaml
    axes:
      length: {values: [0.8, 1.0]}
      payload_mass: {values: [0.0, 0.2]}
      omega_over_pi: {values: [4]}
    target: {decay_rate: -3.0}
    analyses:
      design:
        reference: {kp1: 20.0, kd1: 6.0}
        box: {kp1: [0.5, 500.0], kd1: [0.1, 100.0]}
        gradients: true   # the gradient columns too are byte-identical across block sizes and job counts
      fastest:
        box: {kp1: [0.5, 500.0], kd1: [0.1, 100.0]}
        reference: {kp1: 20.0, kd1: 6.0}
        candidates: 4
        starts: 1
        xtol: 0.2
    efforts: {points: 41, substeps: 8}
    readings:
      largest_payload: {analysis: design, largest: payload_mass, limits: {peak_force1: 30.0}}
