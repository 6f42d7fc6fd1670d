# The paper's experiment (section 4): static and fixating head x final focal
# length 25, 35, 45 mm (zoom from 25 mm) x 50 trials, the target disk placed at
# random for each trial index (the same placement in every cell, as the paper
# moved the disk only after both sets were done), head imperfections drawn at
# random within trial.randomization. The rig is sims/default.yaml's.
campaign:
  heads: [static, fixating]
  focal_lengths_mm: [25.0, 35.0, 45.0]
  trials_per_cell: 50
  first_seed: 0
