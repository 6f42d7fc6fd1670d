# One of the robustness sweeps: the paper's uncalibrated method beside the
# triangulating baseline in its three conditions, on the same
# seeds at each value. The rig is sims/default.yaml's.
# The effect: a Gaussian point-spread function, sigma in px; needs pixels: rendered.
sensor: {fidelity: rendered}
campaign:
  methods:
    - !Uncalibrated {}
    - !Calibrated {condition: as_calibrated}
    - !Calibrated {condition: after_zoom}
    - !Calibrated {condition: after_fixation}
  heads: [static]
  focal_lengths_mm: [45.0]
  trials_per_cell: 20
  first_seed: 0
  sweep: {parameter: sensor.blur_sigma_px, values: [0.0, 0.5, 1.0, 2.0, 3.0]}
