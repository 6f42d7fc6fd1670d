# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS) in their conditions, on the same
# seeds at each value. The rig is sims/default.yaml's.
# The effect: an error in the zoom factor k: a bias on every apparent size, px (k = (s2 + b)/(s1 + b)).
sensor: {fidelity: projected}
campaign:
  methods: [uncalibrated, 'calibrated:as_calibrated', 'calibrated:after_zoom', 'calibrated:after_fixation',
            'ibvs:as_calibrated', 'ibvs:after_zoom', 'ibvs:after_fixation']
  heads: [static]
  focal_lengths_mm: [45.0]
  trials_per_cell: 20
  first_seed: 0
  sweep: {parameter: perception.size_bias_px, values: [0.0, 5.0, 10.0, 20.0, 40.0]}
