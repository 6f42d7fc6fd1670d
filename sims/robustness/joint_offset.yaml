# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS, as calibrated), on the same seeds
# at each value. The rig is sims/default.yaml's; the paper's lab
# (sims/paper_lab.yaml) sets every arm effect at once.
# The effect: a kinematic model error, each joint's zero offset between the
# controller's model and the arm (sigma, deg, drawn per trial); kinematic level.
sensor: {fidelity: kinematic}
campaign:
  methods:
    - !Uncalibrated {}
    - !Calibrated {condition: as_calibrated}
    - !Ibvs {condition: as_calibrated}
  heads: [static]
  focal_lengths_mm: [25.0, 45.0]
  trials_per_cell: 20
  first_seed: 0
  sweep: {parameter: arm_effects.joint_offset_deg, values: [0.0, 0.01, 0.03, 0.1, 0.3]}
