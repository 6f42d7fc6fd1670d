# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS, as calibrated), on the same seeds
# at each value. The rig is sims/default.yaml's; the paper's lab
# (sims/paper_lab.yaml) sets every arm effect at once.
# The effect: the arm's ISO 9283 pose repeatability, mm (the LBR iiwa 14
# R820's data sheet: 0.15 mm); at the kinematic level, whose ideal arm the
# effects make inexact as they do the plant.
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
  sweep: {parameter: arm_effects.repeatability_mm, values: [0.0, 0.05, 0.1, 0.15, 0.2]}
