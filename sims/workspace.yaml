# The paper's workspace claim: an active head searches wide, then
# zooms in without losing sight of the disks. The reference corner starts
# 0.1-0.5 m from the target corner in any direction above the target's top
# edge (below it, a straight approach passes through the target disk or its
# post: a path planner's problem, which the paper's method does not have),
# all round; the target moves +-150 mm. Heads: static and fixating (both may
# search wide), and passive: a fixed head at the cell's focal length, no
# search, no zoom, the classic trade-off between workspace and accuracy.
sensor: {fidelity: projected}
trial:
  randomization:
    target_position_range_m: 0.15
    reference_distance_m: [0.1, 0.5]
    reference_elevation_deg: [10.0, 90.0]
    reference_azimuth_deg: [-180.0, 180.0]
campaign:
  methods: [!Uncalibrated {}]
  heads: [static, fixating, passive]
  focal_lengths_mm: [25.0, 45.0]
  trials_per_cell: 50
  first_seed: 0
