# The five Jacobian estimators on one protocol: every estimator runs the same
# seeds (the same target placements and head imperfections) at 25 and 45 mm
# (zooming from 25 mm), with the static head, the fixating head, and the static
# head turned behind the method's back mid-servo: the right camera's pan-tilt
# unit turns 2 degrees of pan as the refine stage starts, just after the
# servo has learned J near the target, so the estimator must follow it (the
# servo's search-again on a jump of the target is kept out of it here, with
# servo.disturbance_px above the turn's jump). The rig is sims/default.yaml's. Run at the projected fidelity level for the large run:
#   activeeye campaign --scenario sims/estimator_comparison.yaml --out runs/estimators \
#     --scenario_text "{sensor: {fidelity: projected}}"
# and rendered on a subset (--trials 5).
servo: {disturbance_px: 10000.0}
trial:
  head_turn:
    camera: right_camera
    turn_deg: [2.0, 0.0]
    stages: [refine]
    after_s: 0.0
campaign:
  methods: [!Uncalibrated {}]
  heads: [static, fixating, turned]
  focal_lengths_mm: [25.0, 45.0]
  estimators:
    - !Broyden {}
    - !Rls {forgetting: 0.9}
    - !Kalman {}
    - !ReprobeOnly {}
    - !Robust {}
  trials_per_cell: 30
  first_seed: 0
