# The paper's lab (sims/paper_lab.yaml) with an error in removing the
# approach offset (1.5 mm): the final move down stops short (> 0) or runs
# long (< 0) by a fraction of it, the cause the paper names for its vertical
# error. Kinematic.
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
  trials_per_cell: 50
  first_seed: 0
  sweep: {parameter: arm_effects.offset_removal_error, values: [-0.5, -0.25, 0.0, 0.25, 0.5]}
