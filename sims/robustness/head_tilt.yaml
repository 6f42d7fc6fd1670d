# One of the robustness sweeps: the paper's uncalibrated method beside the
# calibrated ones (triangulation and IBVS) in their conditions, on the same
# seeds at each value. The rig is sims/default.yaml's.
# The effect: the right camera's pan-tilt unit tilted behind every method's
# back as its last stage starts (the uncalibrated method's refine, the
# baselines' refine3d), deg.
sensor: {fidelity: projected}
trial: {head_turn: {stages: [refine, refine3d], after_s: 0.0}}
campaign:
  methods:
    - !Uncalibrated {}
    - !Calibrated {condition: as_calibrated}
    - !Calibrated {condition: after_zoom}
    - !Calibrated {condition: after_fixation}
    - !Ibvs {condition: as_calibrated}
    - !Ibvs {condition: after_zoom}
    - !Ibvs {condition: after_fixation}
  heads: [turned]
  focal_lengths_mm: [45.0]
  trials_per_cell: 20
  first_seed: 0
  sweep: {parameter: 'trial.head_turn.turn_deg[1]', values: [0.0, 0.5, 1.0, 2.0, 4.0]}
