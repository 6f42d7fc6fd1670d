# The two calibrated methods beside the paper's uncalibrated one, on the same
# seeds (the same target placements and head imperfections), static head:
# the triangulating baseline and image-based visual servoing (IBVS), each
# calibrated and unchanged; calibrated at 25 mm then zoomed; calibrated then
# turned to fixate. The rig is sims/default.yaml's.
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
  focal_lengths_mm: [25.0, 35.0, 45.0]
  trials_per_cell: 5
  first_seed: 0
