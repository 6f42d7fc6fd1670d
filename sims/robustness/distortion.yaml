# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS) in their conditions, on the same
# seeds at each value. The rig is sims/default.yaml's.
# The effect: radial lens distortion k1 (k2 = 0); the projected level moves the projected points.
sensor: {fidelity: projected}
campaign:
  methods: [uncalibrated, 'calibrated:as_calibrated', 'calibrated:after_zoom', 'calibrated:after_fixation',
            'ibvs:as_calibrated', 'ibvs:after_zoom', 'ibvs:after_fixation']
  heads: [static]
  focal_lengths_mm: [45.0]
  trials_per_cell: 20
  first_seed: 0
  sweep: {parameter: sensor.distortion_k1, values: [0.0, -0.1, -0.2, -0.4, -0.8]}
