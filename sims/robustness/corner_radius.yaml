# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS, as calibrated), on the same seeds
# at each value. The rig is sims/default.yaml's; the paper's lab
# (sims/paper_lab.yaml) sets every arm effect at once.
# The effect: the disks' corner radius, mm (the models: 2.5 mm), which the
# tracker's extrapolation of the edges and the paper's hand reading of the
# error both see; rendered (the GL engine on ideal motion), as only images
# show the rounding. At 0 the goal itself has the disks touch (their corners
# coincide): a touch in the final move that ends inside the one-pixel bound
# is recorded as the goal's (a record's goal_contact), not as a failure.
sensor: {renderer: gl}
motion: ideal
campaign:
  methods:
    - !Uncalibrated {}
    - !Calibrated {condition: as_calibrated}
    - !Ibvs {condition: as_calibrated}
  heads: [static]
  focal_lengths_mm: [25.0, 35.0, 45.0]
  trials_per_cell: 20
  first_seed: 0
  sweep: {parameter: disk.corner_radius_mm, values: [0.0, 1.0, 2.0, 3.0, 4.0]}
