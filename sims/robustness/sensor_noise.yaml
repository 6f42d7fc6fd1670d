# One of the robustness sweeps: the paper's uncalibrated method beside the
# triangulating baseline in its three conditions, on the same
# seeds at each value. The rig is sims/default.yaml's.
# The effect: sensor read noise, grey levels (shot noise 2 grey levels at full scale throughout); needs pixels: rendered.
sensor: {fidelity: rendered, shot_noise_grey: 2.0}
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
  sweep: {parameter: sensor.read_noise_grey, values: [0.0, 2.0, 4.0, 8.0, 16.0]}
