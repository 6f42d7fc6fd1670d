# The calibrated baseline beside the paper's uncalibrated method, on the same
# seeds (the same target placements and head imperfections), static head:
# calibrated and unchanged; calibrated at 25 mm then zoomed; calibrated then
# turned to fixate. The rig is sims/default.yaml's.
campaign:
  methods: [uncalibrated, "calibrated:as_calibrated", "calibrated:after_zoom",
            "calibrated:after_fixation"]
  heads: [static]
  focal_lengths_mm: [25.0, 35.0, 45.0]
  trials_per_cell: 5
  first_seed: 0
