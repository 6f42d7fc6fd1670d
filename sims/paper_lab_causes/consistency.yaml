# The paper's lab (sims/paper_lab.yaml) over the arm's backlash, at one
# repeatability a campaign (given with --scenario_text '{arm_effects:
# {repeatability_mm: R}}', R in 0, 0.05, 0.15, 0.3): where its four
# findings hold together (python -m activeeye_drake.analysis.consistency_map).
# Kinematic; 100 seeds a cell.
sensor: {fidelity: kinematic}
arm_effects:
  repeatability_mm: 0.15
  joint_offset_deg: 0.01
  backlash_deg: 0.0167
disk:
  corner_radius_mm: 2.5
campaign:
  heads: [static, fixating]
  focal_lengths_mm: [25.0, 35.0, 45.0]
  trials_per_cell: 100
  first_seed: 0
  sweep: {parameter: arm_effects.backlash_deg, values: [0.0, 0.0083, 0.0167, 0.033]}
