# A target that moves: the paper's uncalibrated method with Broyden's update
# (which assumes a still target) against the dynamic Broyden estimator
# (Piepmeier, McMurray and Lipkin 2004: the target's own image motion taken
# out of each step and predicted), static and fixating heads, 25 and 45 mm;
# IBVS as it is and with the target's triangulated velocity fed forward, the
# calibrated baseline (static head).
# The task: acquire the target, hold the reference corner at the approach
# point against it for trial.pursuit_s, then the blind final move. The base
# campaign sweeps the speed along the target's face (world +y); the page's
# other campaigns sweep it in depth (world x, towards the head), run two
# circles and a jump (README, "A moving target"; docs/moving_target.md).
trial:
  max_sim_time_s: 25.0
  pursuit_s: 10.0
  pursuit_sample_s: 0.2
target_motion: !Line {velocity_mm_s: [0.0, 0.0, 0.0]}
campaign:
  methods: [!Uncalibrated {}, !Ibvs {}, !Ibvs {feed_forward: true}]
  estimators: [!Broyden {}, !DynamicBroyden {}]
  heads: [static, fixating]
  focal_lengths_mm: [25.0, 45.0]
  trials_per_cell: 30
  first_seed: 0
  sweep: {parameter: "target_motion.velocity_mm_s[1]", values: [0.0, 1.0, 2.0, 5.0, 10.0]}
