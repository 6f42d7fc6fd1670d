# The default rig: the paper's geometry (head 2.0 m in front of the target,
# baseline 0.94 m), a 1/2-inch 640x480 sensor with 10 um pixels, zoom from 25 mm.
# Every key is optional; see activeeye_drake/scenario.py for meanings and units.
random_seed: 0
simulation_duration_s: 2.0
head:
  position_W_m: [2.75, 0.0, 0.75]
  baseline_m: 0.94
  initial_aim_point_W_m: [0.75, 0.06, 0.40]
lens:
  initial_focal_length_mm: 25.0
sensor:
  width_px: 640
  height_px: 480
  pixel_pitch_mm: 0.010
target_disk_pose:
  xyz_m: [0.75, 0.0, 0.42]
  rpy_deg: [0.0, 0.0, 0.0]
arm:
  # The KUKA LBR iiwa 14 at the world origin (or ur5e, or a model file of
  # one's own: README, "Using your own arm"). Its start holds the reference
  # disk facing the head, its bottom-left corner 60 mm to the right of and
  # 60 mm above the target's top-right corner (found by IK): q0_deg [12.1,
  # 30.19, 4.17, -81.76, 36.31, -27.18, -35.35], the shipped arm's own.
  model: iiwa14
