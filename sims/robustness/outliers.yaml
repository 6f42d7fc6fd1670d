# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS) in their conditions, on the same
# seeds at each value. The rig is sims/default.yaml's.
# The effect: the fraction of observations with one corner displaced by 5 px.
sensor: {fidelity: projected}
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
  first_seed: 0
  sweep: {parameter: perception.outlier_fraction, values: [0.0, 0.05, 0.1, 0.2, 0.4]}
