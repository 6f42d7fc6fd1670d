# The paper's method and the two calibrated ones on another arm: the same
# seeds (target placements, head imperfections) for every law, static head,
# final focal length 25, 35, 45 mm. Run once as it is (the IIWA) and once
# with --scenario_text '{arm: {model: ur5e}}' (the UR5e, standing where its
# shipped defaults put it, rig/arms.py); `activeeye report` with --compare
# sets the two side by side, cell by cell, paired by seed. The rig is
# sims/default.yaml's.
campaign:
  methods:
    - !Uncalibrated {}
    - !Calibrated {condition: as_calibrated}
    - !Ibvs {condition: as_calibrated}
  heads: [static]
  focal_lengths_mm: [25.0, 35.0, 45.0]
  trials_per_cell: 100
  first_seed: 0
