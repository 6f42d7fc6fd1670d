# The paper's lab: its experiment (sims/paper_experiment.yaml: static and
# fixating head x final focal length 25, 35, 45 mm x 50 trials) with an arm
# that is not exact, each effect at its published or assumed magnitude
# (scenario.ArmEffectsConfig says which), and the disks' corners rounded as
# the models draw them. Every record also carries the error as the paper
# read it (error_paper_mm: by hand, with a teach pendant, until the rounded
# corners touch; activeeye_drake/referee/teach_pendant.py) beside the ground truth.
# Sources: none of these is checked against a published document here (no
# network). What each changes is measured: docs/robustness/<effect> sweeps
# each alone, and docs/paper_lab_consistency.md maps repeatability against
# backlash, where the paper's findings are tested together.
arm_effects:
  # ISO 9283 pose repeatability of the LBR iiwa 14 R820: +/-0.15 mm, KUKA's
  # data sheet as remembered (docs/robustness/repeatability).
  repeatability_mm: 0.15
  # The controller's joint zeros against the arm's, sigma: assumed
  # (docs/robustness/joint_offset).
  joint_offset_deg: 0.01
  # Each joint's play: 1 arcmin, assumed; harmonic drives are often specified
  # at or under 1 arcmin of lost motion (docs/robustness/backlash).
  backlash_deg: 0.0167
disk:
  # The 3.5-inch cartridge's corner radius: assumed, not read from the
  # cartridge's standard (docs/robustness/corner_radius).
  corner_radius_mm: 2.5
campaign:
  heads: [static, fixating]
  focal_lengths_mm: [25.0, 35.0, 45.0]
  trials_per_cell: 50
  first_seed: 0
