# The paper's lab (sims/paper_lab.yaml: its arm effects, its rounded corners,
# the paper's experiment) with the cause the paper names for its vertical
# error varied: the approach offset the blind final move removes. Kinematic;
# the rendered end points are the same file with
# {sensor: {fidelity: rendered, renderer: gl}, motion: ideal} and the
# sweep's values [0.0, 0.005].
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
  sweep: {parameter: servo.approach_offset_m, values: [0.0, 0.0005, 0.001, 0.0015, 0.0025, 0.005]}
