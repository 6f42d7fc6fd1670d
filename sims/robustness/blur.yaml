# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS) in their conditions, on the same
# seeds at each value (IBVS on the first 10 of them: rendered trials are
# costly). The rig is sims/default.yaml's.
# The effect: a Gaussian point-spread function, sigma in px; needs pixels: rendered.
sensor: {fidelity: rendered}
campaign:
  methods:
    - !Uncalibrated {}
    - !Calibrated {condition: as_calibrated}
    - !Calibrated {condition: after_zoom}
    - !Calibrated {condition: after_fixation}
    - !Ibvs {condition: as_calibrated}
    - !Ibvs {condition: after_zoom}
    - !Ibvs {condition: after_fixation}
  heads: [static]
  focal_lengths_mm: [45.0]
  trials_per_cell: 20
  trials_per_law: {Ibvs: 10}
  first_seed: 0
  sweep: {parameter: sensor.blur_sigma_px, values: [0.0, 0.5, 1.0, 2.0, 3.0]}
