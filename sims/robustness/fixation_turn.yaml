# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS) in their conditions, on the same
# seeds at each value. The rig is sims/default.yaml's.
# The effect: a larger fixation turn: where fixation holds the target, v px (the search leaves it at -60 px at 25 mm).
# Fixation is the uncalibrated method's fixating head and the baseline's
# after_fixation condition; the others do not fixate.
sensor: {fidelity: projected}
campaign:
  methods:
    - !Uncalibrated {}
    - !Calibrated {condition: after_fixation}
    - !Ibvs {condition: after_fixation}
  heads: [fixating]
  focal_lengths_mm: [45.0]
  trials_per_cell: 20
  first_seed: 0
  sweep: {parameter: servo.fixation_goal_v_px, values: [-100.0, -140.0, -180.0]}
