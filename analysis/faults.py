"""The faults page: every mistake and failure the project names, and how.

    python -m activeeye_drake.analysis.faults --out docs/faults.md

Two tables. The first runs each bad command line here, as a user would, and
writes down its exit status, the one line it printed and how long it took to
refuse (no Diagram is built for any of them). The second lists the failures
a trial or a campaign names, each with the test in ``tests/`` that makes it
happen; a test that no longer exists stops the page from being written.
"""

from __future__ import annotations

import argparse
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from activeeye_drake.analysis.pages import command_line, written_by

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class CommandFault:
    what: str
    args: tuple[str, ...]          # after `activeeye`; {tmp} is a scratch directory
    # Files written under {tmp} first: (path relative to it, text).
    files: tuple[tuple[str, str], ...] = ()
    # A directory under {tmp} whose campaign lock this page holds while the
    # command runs (a campaign writing it).
    locked: str = ""


# A results file whose one trial is written twice.
_RECORD = ('{"head": "static", "focal_mm": 25.0, "converged": false, "seed": 0, '
           '"campaign_key": ["uncalibrated", "", "static", 25.0, 0, null]}\n')


# A YAML alias bomb: each anchor nine of the one before.
_BOMB = ("campaign: {heads: [[&a0 [lol,lol,lol,lol,lol,lol,lol,lol,lol]"
         + "".join(f", &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 7))
         + "]]}\n")


@dataclass(frozen=True)
class TrialFault:
    what: str
    outcome: str
    tests: tuple[str, ...]         # file.py::test_name


COMMAND_FAULTS = (
    CommandFault("a value of the wrong type", ("trial", "--scenario_text", "{servo: {gain: abc}}")),
    CommandFault("a list expected", ("trial", "--scenario_text", "{head: {position_W_m: 5}}")),
    CommandFault("a value out of range", ("trial", "--scenario_text", "{servo: {gain: -1}}")),
    CommandFault("an unknown key", ("trial", "--scenario_text", "{servo: {gian: 0.7}}")),
    CommandFault("an unknown estimator tag",
                 ("trial", "--scenario_text", "{servo: {estimator: !Newton {}}}")),
    CommandFault("an unknown control law",
                 ("trial", "--scenario_text", "{servo: {controller: !Pid {}}}")),
    CommandFault("a control law's option out of its choices",
                 ("trial", "--scenario_text",
                  "{servo: {controller: !Calibrated {condition: sometimes}}}")),
    CommandFault("a YAML syntax error", ("trial", "--scenario_text", "{servo: {gain: 0.7}")),
    CommandFault("a scenario file that is not there", ("trial", "--scenario", "sims/nothing.yaml")),
    CommandFault("a negative seed", ("trial", "--seed", "-1")),
    CommandFault("a final focal length the lens does not reach", ("trial", "--focal", "100")),
    CommandFault("an output that cannot be written", ("trial", "--json", "/proc/nowhere/trial.json")),
    CommandFault("a video of an unknown format", ("trial", "--video", "{tmp}/trial.avi")),
    CommandFault("a video on ideal motion, which no Simulator runs",
                 ("trial", "--scenario_text", "{sensor: {fidelity: kinematic}}", "--video",
                  "{tmp}/trial.gif")),
    CommandFault("images at the kinematic level, which renders nothing",
                 ("trial", "--scenario_text", "{sensor: {fidelity: kinematic}}", "--images",
                  "{tmp}/images")),
    CommandFault("the kinematic shorthand with dynamic motion",
                 ("trial", "--scenario_text", "{sensor: {fidelity: kinematic}, motion: dynamic}")),
    CommandFault("a render engine Drake does not have",
                 ("trial", "--scenario_text", "{sensor: {renderer: ospray}}")),
    CommandFault("the arm's old section", ("trial", "--scenario_text", "{iiwa: {q0_deg: [0]}}")),
    CommandFault("an arm model file that is not there",
                 ("trial", "--scenario_text", "{arm: {model: /nowhere/my_arm.urdf}}")),
    CommandFault("a circling target with no period",
                 ("trial", "--scenario_text",
                  "{target_motion: !Circle {radius_mm: 10, period_s: 0}}")),
    CommandFault("a target that would leave the arm's reach within the trial",
                 ("trial", "--scenario_text",
                  "{target_motion: !Line {velocity_mm_s: [0, 20, 0]}}")),
    CommandFault("a target velocity of two numbers",
                 ("trial", "--scenario_text", "{target_motion: !Line {velocity_mm_s: [0, 2]}}")),
    CommandFault("a pursuit asked of a law that does not pursue",
                 ("trial", "--scenario_text",
                  "{trial: {pursuit_s: 5}, servo: {controller: !Calibrated {}}}")),
    CommandFault("a flange frame the arm does not have",
                 ("trial", "--scenario_text", "{arm: {model: ur5e, flange_frame: hand}}")),
    CommandFault("a start of the wrong length for the arm",
                 ("trial", "--scenario_text", "{arm: {model: ur5e, q0_deg: [0, -90, 90]}}")),
    CommandFault("an arm standing where it cannot reach the start",
                 ("trial", "--scenario_text", "{arm: {model: ur5e, base_pose: {xyz_m: [-1.5, 0, 0]}}}")),
    CommandFault("a sweep of a key that names no number",
                 ("campaign", "--out", "{tmp}/sweep", "--scenario_text",
                  "{campaign: {sweep: {parameter: servo.estimator, values: [1]}}}")),
    CommandFault("a scheduler that does not answer",
                 ("campaign", "--out", "{tmp}/cluster", "--scheduler", "tcp://127.0.0.1:1")),
    CommandFault("a report of a directory without records", ("report", "{tmp}", "--out", "{tmp}/r")),
    CommandFault("a time a simulation cannot run to",
                 ("trial", "--scenario_text", "{trial: {max_sim_time_s: -5}}")),
    CommandFault("a time that is not a number",
                 ("trial", "--scenario_text", "{trial: {max_sim_time_s: .nan}}")),
    CommandFault("an infinite time", ("trial", "--scenario_text", "{trial: {max_sim_time_s: .inf}}")),
    CommandFault("a time-out of absurd magnitude",
                 ("trial", "--scenario_text", "{servo: {stage_timeout_s: 1e308}}")),
    CommandFault("a focal length of absurd magnitude",
                 ("trial", "--scenario_text", "{lens: {max_focal_length_mm: 1e308}}")),
    CommandFault("a key given twice", ("trial", "--scenario", "{tmp}/twice.yaml"),
                 files=(("twice.yaml", "servo:\n  gain: 0.5\n  gain: 0.6\n"),)),
    CommandFault("an empty scenario file", ("trial", "--scenario", "{tmp}/empty.yaml"),
                 files=(("empty.yaml", ""),)),
    CommandFault("a directory as the scenario", ("trial", "--scenario", "{tmp}")),
    CommandFault("a swept value one cell cannot run",
                 ("campaign", "--out", "{tmp}/gain", "--scenario_text",
                  "{campaign: {sweep: {parameter: servo.gain, values: [0.5, 2.0]}}}")),
    CommandFault("a grid entry named twice (a head, a focal length, a law, an estimator, a "
                 "swept value)", ("campaign", "--out", "{tmp}/twice_grid", "--scenario_text",
                                  "{campaign: {heads: [static, static]}}")),
    CommandFault("a plugin that is not there", ("trial", "--plugin", "{tmp}/my_law.py")),
    CommandFault("a plugin that does not compile", ("trial", "--plugin", "{tmp}/broken.py"),
                 files=(("broken.py", "def law(:\n"),)),
    CommandFault("a plugin that ends the process on import", ("trial", "--plugin",
                                                              "{tmp}/exits.py"),
                 files=(("exits.py", "import sys\nsys.exit(3)\n"),)),
    CommandFault("a campaign into a directory another campaign is writing",
                 ("campaign", "--out", "{tmp}/busy"), locked="busy"),
    CommandFault("a report written inside a campaign directory",
                 ("report", "{tmp}/done", "--out", "{tmp}/done/report"),
                 files=(("done/trials.jsonl", _RECORD),)),
    CommandFault("a results file holding one trial twice",
                 ("report", "{tmp}/twice", "--out", "{tmp}/twice_report"),
                 files=(("twice/trials.jsonl", _RECORD + _RECORD),)),
    CommandFault("a record edited by hand: a seed that is not its campaign key's",
                 ("report", "{tmp}/edited", "--out", "{tmp}/edited_report"),
                 files=(("edited/trials.jsonl", _RECORD.replace('"seed": 0', '"seed": "x"')),)),
    CommandFault("a YAML alias bomb (300 bytes that expand to 9^7 strings)",
                 ("trial", "--scenario", "{tmp}/bomb.yaml"), files=(("bomb.yaml", _BOMB),)),
    CommandFault("a grid of a hundred million trials",
                 ("campaign", "--out", "{tmp}/huge", "--trials", "100000000")),
    CommandFault("a diagram of an unknown format", ("diagram", "--out", "{tmp}/trial.jpg")),
)

TRIAL_FAULTS = (
    TrialFault("the target out of every view", "`target_out_of_view`",
               ("test_trial_failures.py::test_hidden_target_is_out_of_view",)),
    TrialFault("a tracker that hangs (holds its last frame)", "`lost_track (no new observation)`",
               ("test_trial_failures.py::test_frozen_tracker_is_lost_track",)),
    TrialFault("a tracker that outputs NaN or inf for a corner it says it found",
               "`non_finite_observation (…)` after `servo.lost_track_looks` such looks; no "
               "controller is handed it",
               ("test_faults.py::test_a_tracker_that_outputs_non_finite_corners_fails_by_name",)),
    TrialFault("a camera that never delivers a frame", "`no_frames (right_camera)` after "
               "`servo.look_timeout_s`",
               ("test_faults.py::test_a_camera_that_delivers_no_frames_is_named",)),
    TrialFault("a camera that stops delivering mid-servo",
               "`lost_track (no new observation from left_camera)`",
               ("test_faults.py::test_a_camera_that_stops_delivering_mid_servo_is_named",)),
    TrialFault("a lens whose travel ends short of its command",
               "`lens_short_of_command (…)`: each camera's measured k against the commanded "
               "ratio, within `servo.zoom_check_tolerance`",
               ("test_faults.py::test_a_lens_that_stops_short_of_its_command_is_named",)),
    TrialFault("the disks touching (the reference disk and the target's face or its post)",
               "`contact (reference_disk with target_disk)`: the disks' collision twins, "
               "checked every supervisor tick",
               ("test_faults.py::test_the_disks_touching_is_detected_and_named",
                "test_faults.py::test_contact_begins_where_the_disks_faces_meet")),
    TrialFault("the same with `collision_geometry: true`",
               "`contact (…)`, and the plant pushes the target (real contact forces)",
               ("test_faults.py::test_with_collision_geometry_the_contact_is_physical",)),
    TrialFault("the calibrated baseline zoomed without re-calibrating",
               "it aims low and ends outside the bound, or drives its disk into the target",
               ("test_calibrated_baseline.py::"
                "test_as_calibrated_is_inside_the_bound_and_zooming_without_recalibration_is_worse",)),
    TrialFault("the head turned after the baseline's last calibration",
               "the turn reaches its `refine3d` servo",
               ("test_calibrated_baseline.py::"
                "test_a_head_turn_after_the_last_calibration_reaches_the_baseline",)),
    TrialFault("a law (or its estimator) that commands a NaN or infinite move, turn or zoom",
               "`non_finite_command (MoveArm move_m = [0.01, nan, 0.0])`, the command refused "
               "before it reaches the arm or the head; a campaign records it and goes on",
               ("test_bad_commands.py::"
                "test_a_bad_command_fails_the_trial_by_name_before_it_reaches_the_rig",
                "test_bad_commands.py::test_a_campaign_records_the_bad_commands_trials_and_goes_on")),
    TrialFault("a law that answers a look with something that is not an action",
               "`not_an_action (the controller returned 42)`",
               ("test_bad_commands.py::"
                "test_a_bad_command_fails_the_trial_by_name_before_it_reaches_the_rig",)),
    TrialFault("unusable looks in a row", "`lost_track (why)` after `servo.lost_track_looks`",
               ("test_servo_controllers.py::test_unusable_looks_in_a_row_are_lost_track",)),
    TrialFault("cameras too close together to see depth", "`ill_conditioned_jacobian (…)`",
               ("test_trial_failures.py::"
                "test_cameras_too_close_to_see_depth_give_an_ill_conditioned_jacobian",)),
    TrialFault("a target that pins the elbow", "`joint_limit`",
               ("test_trial_failures.py::test_target_that_pins_the_elbow_is_a_joint_limit",)),
    TrialFault("the arm started at a joint's limit", "`joint_limit`",
               ("test_trial_failures.py::test_arm_at_a_joint_limit_is_reported",)),
    TrialFault("a target whose corner the arm cannot reach",
               "drawn again; none of 20 draws reachable: `no arm pose reaches any of 20 target "
               "corners drawn for seed N`",
               ("test_workspace.py::test_a_target_the_arm_cannot_reach_is_named",)),
    TrialFault("Drake's SAP failing on a step from within round-off of rest",
               "the step taken from rest, counted in `solver_rest_resets`; with the plant "
               "moving, the trial ends `crashed (…)`",
               ("test_workspace.py::test_a_step_the_solver_cannot_take_at_rest_is_taken_from_rest",
                "test_workspace.py::test_a_solver_failure_away_from_rest_is_raised")),
    TrialFault("a reference no view can see, even at the widest",
               "`reference_out_of_view (…)` after `servo.lost_track_looks` looks",
               ("test_workspace.py::"
                "test_a_reference_no_view_can_see_fails_by_name_after_a_bounded_search",)),
    TrialFault("a move that stops short, no joint at its bound", "`target_out_of_reach`",
               ("test_servo_controllers.py::test_a_move_that_stops_short_names_why",)),
    TrialFault("a servo that barely moves", "`no_progress`",
               ("test_trial_failures.py::test_a_servo_that_barely_moves_reports_no_progress",)),
    TrialFault("a stage that takes too long", "`timeout (in stage …)`",
               ("test_trial_failures.py::test_every_stage_has_a_time_out",)),
    TrialFault("the head turned mid-servo behind the method's back", "recovered, inside the bound",
               ("test_trial_failures.py::test_head_turned_behind_the_estimators_back_is_recovered",)),
    TrialFault("the nearer disk hides the other's corner", "`occluded`, then `lost_track`",
               ("test_projected_fidelity.py::"
                "test_a_nearer_disk_hides_the_corner_or_enough_of_the_face",)),
    TrialFault("tracker outliers", "one corner moved by `perception.outlier_px` in the looks "
               "drawn; in trials, see the outlier sweep",
               ("test_tracker_faults.py::"
                "test_with_every_look_an_outlier_one_corner_per_camera_moves_by_outlier_px",)),
    TrialFault("a look with a displaced corner",
               "refused before any controller sees it (`rejected_looks`: `target_moved`, "
               "`stereo_disagreement`, `off_prediction`) and taken again; once one proved an "
               "outlier, every decision is taken from looks that agree corner by corner",
               ("test_look_validation.py::"
                "test_a_displaced_target_corner_is_rejected_and_the_next_clean_look_accepted",
                "test_look_validation.py::test_a_displaced_reference_corner_breaks_the_stereo_pair",
                "test_look_validation.py::"
                "test_a_reference_displaced_along_the_row_is_off_the_models_prediction",
                "test_disturbances.py::test_at_40_percent_outliers_the_trial_converges_inside_the_bound")),
    TrialFault("looks refused in a row", "`lost_track (N looks in a row rejected, the last: …)` "
               "after `servo.rejected_looks_limit`",
               ("test_look_validation.py::"
                "test_looks_rejected_in_a_row_end_the_trial_as_lost_track",)),
    TrialFault("the head bumped: the target jumps without a command, or leaves the view",
               "the paper's servo searches again (wide when the target is out of view) and "
               "learns J afresh; `recoveries` in the record says why",
               ("test_look_validation.py::test_a_change_seen_twice_is_believed",
                "test_disturbances.py::test_a_tilted_head_is_searched_for_again_and_the_trial_recovers",
                "test_disturbances.py::test_without_recovery_the_same_tilt_loses_the_target")),
    TrialFault("a late tracker", "the look waits; accuracy kept",
               ("test_tracker_faults.py::test_in_look_and_move_latency_costs_time_not_accuracy",)),
    TrialFault("a right lens that travels further when zooming",
               "the look waits for it (`servo.zoom_travel_margin`)",
               ("test_servo_controllers.py::test_the_zoom_wait_covers_a_lens_that_travels_further",)),
    TrialFault("the simulation itself fails", "one line, exit 1",
               ("test_trial_end_to_end.py::test_a_simulation_that_fails_exits_1_with_one_line",)),
    TrialFault("a trial that crashes in a campaign", "recorded `crashed (…)` with its "
               "traceback, the campaign goes on; a rerun runs it again",
               ("test_campaign.py::"
                "test_a_crashed_trial_is_recorded_and_a_run_of_crashes_alone_says_so",
                "test_campaign_integrity.py::"
                "test_a_crashed_trial_is_retried_and_its_record_replaced")),
    TrialFault("a run of fewer than 8 trials that all crash (a start no arm pose reaches, say)",
               "`every one of the N trials of this run crashed (the last: …)`, exit 2, their "
               "records kept",
               ("test_campaign.py::"
                "test_a_crashed_trial_is_recorded_and_a_run_of_crashes_alone_says_so",)),
    TrialFault("a campaign worker that dies under a trial (a segfault)",
               "that trial recorded `crashed (the worker process died while running it (killed "
               "by SIGSEGV))`, the worker replaced, the campaign goes on; a rerun runs it again",
               ("test_campaign_integrity.py::"
                "test_a_worker_that_dies_under_a_trial_is_replaced_and_the_campaign_goes_on",)),
    TrialFault("a campaign whose first 8 trials all crash",
               "`the first 8 trials of this run all crashed (the last: …); stopped: …`, exit 2, "
               "their records kept",
               ("test_campaign.py::test_a_run_whose_first_trials_all_crash_stops_keeping_them",)),
    TrialFault("kill -9 in the middle of a campaign",
               "the rerun resumes, nothing lost or repeated",
               ("test_campaign.py::test_killed_campaign_resumes_losing_nothing_and_repeating_nothing",)),
    TrialFault("Ctrl-C or kill (SIGTERM) in a campaign",
               "`interrupted after N of M trials; the same command resumes`, exit 130, no "
               "worker left running",
               ("test_command_line_faults.py::"
                "test_ctrl_c_or_kill_stops_a_campaign_in_one_line_keeping_its_trials",)),
    TrialFault("a damaged results file", "one line naming the line and what to do, exit 2",
               ("test_campaign.py::test_bad_results_files_give_one_line_errors",
                "test_command_line_faults.py::test_a_corrupt_results_line_says_which_and_what_to_do")),
    TrialFault("a rerun of a campaign with another scenario",
               "refused with the first differing key, exit 2; more seeds of the same scenario "
               "are added",
               ("test_campaign_manifest.py::test_a_rerun_with_another_scenario_is_refused_naming_the_key",
                "test_campaign_manifest.py::test_more_seeds_of_the_same_scenario_are_added")),
    TrialFault("two campaigns started into one directory at once",
               "one runs, the other is refused naming it (pid, host, start time), exit 2; every "
               "trial written once",
               ("test_campaign_integrity.py::"
                "test_two_campaigns_started_together_write_each_trial_once",
                "test_campaign_integrity.py::"
                "test_a_second_writer_is_refused_naming_the_first_and_writes_nothing",
                "test_campaign_integrity.py::test_a_second_writer_is_refused_on_a_dask_scheduler_too")),
    TrialFault("a campaign lock left by a process that is gone",
               "taken over, and said in one line naming the process", (
                   "test_campaign_integrity.py::test_a_stale_lock_is_taken_over_and_said",)),
    TrialFault("kill -9 of a campaign's driver",
               "its workers and multiprocessing's resource tracker exit within 10 s (a worker "
               "watches its parent); the rerun resumes",
               ("test_campaign_integrity.py::"
                "test_workers_exit_within_10_s_of_their_driver_killed_outright",)),
    TrialFault("kill -9 of a campaign's driver while its workers start (0.4-2.6 s in)",
               "nothing outlives it: a worker asks for the kernel's parent-death signal and "
               "ends at once if its driver is already gone; with GL, its Xvfb goes with it",
               ("test_campaign_integrity.py::"
                "test_nothing_outlives_a_driver_killed_while_its_workers_start",
                "test_campaign_integrity.py::"
                "test_nothing_outlives_a_driver_killed_while_gl_workers_start_xvfb_included")),
    TrialFault("Ctrl-C sent to the whole process group of a GL campaign",
               "the virtual display (Xvfb) runs in a session of its own and keeps serving",
               ("test_levels_and_engines.py::"
                "test_a_signal_to_the_process_group_does_not_stop_its_virtual_display",)),
    TrialFault("a disk that fills during a campaign",
               "`no space left on the device for DIR/trials.jsonl (about N kB needed); M "
               "trial(s) unwritten; …`, exit 1: every line whole, the manifest whole (files "
               "are replaced beside-and-renamed), the same command resumes once there is room",
               ("test_full_disk.py::"
                "test_a_campaign_that_fills_the_disk_says_so_in_one_line_and_resumes",
                "test_full_disk.py::test_a_file_replaced_on_a_full_disk_is_left_as_it_was",
                "test_full_disk.py::test_an_append_on_a_full_disk_is_cut_back_to_whole_lines",
                "test_full_disk.py::"
                "test_a_lock_that_cannot_be_written_is_a_full_disk_not_a_traceback")),
    TrialFault("a disk that fills while a report is written",
               "one line, exit 1, nothing of the report left",
               ("test_full_disk.py::"
                "test_a_report_that_fills_the_disk_leaves_nothing_and_says_so",)),
    TrialFault("a plugin's step that never returns",
               "stopped at `trial.wall_time_limit_s` (600 s): `wall_time_limit (stopped after "
               "… s of wall time)`; `activeeye trial` says it in one line, exit 1; a campaign "
               "records it and goes on",
               ("test_trial_time_limit.py::test_a_trial_that_hangs_is_one_line_and_exit_1",
                "test_trial_time_limit.py::test_a_campaign_records_a_hung_trial_and_goes_on")),
    TrialFault("a step stuck in C code, where the trial's timer cannot reach",
               "the driver kills the worker at 1.25 × the limit + 5 s: `wall_time_limit "
               "(killed by the campaign after … s of wall time)`, the worker replaced",
               ("test_trial_time_limit.py::"
                "test_a_trial_its_timer_cannot_reach_has_its_worker_killed_and_replaced",)),
    TrialFault("a plugin that raises in its step (`activeeye trial`)",
               "`the plugin raised ValueError: … (at FILE:LINE in act)`, exit 1; in a campaign "
               "the trial is `crashed (…)` with its traceback",
               ("test_trial_time_limit.py::"
                "test_a_plugin_that_raises_in_its_step_is_one_line_naming_where",)),
    TrialFault("a Dask scheduler that dies mid-campaign",
               "`the Dask cluster at ADDRESS stopped running trials (…) after N of this run's "
               "M; …`, exit 1, the finished trials kept; the rerun resumes",
               ("test_dask_faults.py::"
                "test_a_scheduler_that_dies_mid_campaign_is_one_line_and_the_rerun_resumes",)),
    TrialFault("a Dask cluster left with no worker",
               "the same line (`no worker for 60 s`) after `CLUSTER_PATIENCE_S`, not a wait "
               "for ever",
               ("test_dask_faults.py::"
                "test_a_cluster_with_no_worker_is_given_up_on_within_its_patience",)),
    TrialFault("a report of a campaign still running",
               "said on stderr and on the page (`The campaign was still running when this page "
               "was written`, with its pid)",
               ("test_hostile_input.py::"
                "test_a_report_of_a_campaign_still_running_says_it_is_partial",)),
    TrialFault("a campaign in (or a report into) a path that is not UTF-8",
               "reported; the page shows the path's odd bytes as `\\xff` escapes",
               ("test_hostile_input.py::"
                "test_a_campaign_under_a_path_that_is_not_utf8_is_reported",)),
    TrialFault("records read by a strict JSON reader (Node's `JSON.parse`, jq)",
               "read: an undefined number is written `null`, never `NaN`; files written "
               "before still read",
               ("test_strict_json_records.py::"
                "test_a_calibrated_law_s_records_read_with_a_strict_reader",
                "test_strict_json_records.py::test_records_written_with_nan_before_still_read")),
    TrialFault("a crashed trial, rerun", "run again; its record replaced (the file rewritten "
               "atomically), the earlier traceback kept in the manifest's run log",
               ("test_campaign_integrity.py::test_a_crashed_trial_is_retried_and_its_record_replaced",)),
    TrialFault("a line of a results file written twice",
               "`report` refuses it, naming the trial and both lines, exit 2",
               ("test_campaign_integrity.py::"
                "test_a_line_written_twice_is_refused_by_report_naming_both_lines",)),
    TrialFault("a report that fails part-way (a bad line in a directory's second campaign)",
               "nothing written: the pages are made in a temporary directory and moved into place",
               ("test_campaign_integrity.py::test_a_report_that_fails_leaves_nothing",)),
    TrialFault("a results file whose last line a kill cut short",
               "`report`: `1 partial line at the end ignored: a run was killed while writing; "
               "rerunning the campaign completes it`",
               ("test_campaign_integrity.py::"
                "test_a_partial_last_line_is_reported_not_dropped_silently",)),
    TrialFault("a trial that fails", "its reason printed, exit 1 (0 when it converged)",
               ("test_values_a_simulation_cannot_mean.py::"
                "test_a_trial_exits_0_when_it_converged_and_1_when_it_failed",)),
    TrialFault("a trial that converged with its corners seen apart after the final move",
               "`final_check` in the record names the axes beyond one pixel; the summary says "
               "`converged, but seen APART` and the axes; pages count such trials apart",
               ("test_final_check.py::"
                "test_a_trial_that_ends_apart_says_so_in_its_record_and_summary",
                "test_final_check.py::"
                "test_pages_count_trials_seen_apart_apart_from_clean_convergence")),
    TrialFault("a rerun of a campaign with its plugin changed or missing",
               "refused, naming the plugin (its SHA-256 then and now), exit 2",
               ("test_plugins.py::test_a_rerun_with_the_plugin_changed_or_missing_is_refused",)),
    TrialFault("a plugin that raises, or registers a tag another module has",
               "one line naming the plugin and what it did, exit 2, before any work",
               ("test_plugins.py::test_a_bad_plugin_is_one_line_before_any_work",)),
    TrialFault("an install without git", "records and pages name the code by the SHA-256 of "
               "the package's source files",
               ("test_values_a_simulation_cannot_mean.py::"
                "test_an_install_without_git_names_its_source_by_a_hash",)),
    TrialFault("a report of records of several scenarios",
               "refused, naming each scenario hash and its count",
               ("test_campaign_manifest.py::test_report_refuses_records_of_two_scenarios",)),
)


def missing_tests(faults=TRIAL_FAULTS, tests_dir: Path = ROOT / "tests") -> list[str]:
    """The named tests that ``tests/`` does not define."""
    missing = []
    for fault in faults:
        for name in fault.tests:
            file, _, test = name.partition("::")
            path = tests_dir / file
            if not path.is_file() or not re.search(rf"^def {re.escape(test)}\(",
                                                   path.read_text(), re.MULTILINE):
                missing.append(name)
    return missing


def run_command_fault(fault: CommandFault, scratch: Path) -> tuple[int, str, float]:
    """Runs ``activeeye ARGS`` from the repository root: (exit status, the
    last line it printed on stderr, seconds to refuse)."""
    from activeeye_drake.campaigns.campaign_lock import CampaignLock
    for name, text in fault.files:
        (scratch / name).parent.mkdir(parents=True, exist_ok=True)
        (scratch / name).write_text(text)
    lock = None
    if fault.locked:
        (scratch / fault.locked).mkdir(parents=True, exist_ok=True)
        lock = CampaignLock(scratch / fault.locked).acquire()
    args = [a.replace("{tmp}", str(scratch)) for a in fault.args]
    start = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", *args], cwd=ROOT,
                              capture_output=True, text=True, timeout=300)
    finally:
        if lock is not None:
            lock.release()
    seconds = time.perf_counter() - start
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    return done.returncode, (lines[-1] if lines else ""), seconds


def _shown(args: tuple[str, ...]) -> str:
    import shlex
    return "activeeye " + shlex.join(args).replace("{tmp}", "DIR")


def faults_page(command: str) -> str:
    missing = missing_tests()
    if missing:
        raise SystemExit(f"tests named on the faults page do not exist: {', '.join(missing)}")
    lines = ["# Faults", "", written_by(command), "",
             "Every mistake is one line on stderr and a non-zero exit, before any work; "
             "every failure of a trial ends it with a named reason in its record.", "",
             "## What the command line refuses", "",
             "Each command was run as shown (`DIR` a scratch directory); the exit status and "
             "the line are what it printed, the time is how long it took to refuse, the "
             "interpreter's start and pydrake's import included.", "",
             "| mistake | command | exit | what it says | s |", "|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as scratch:
        for fault in COMMAND_FAULTS:
            status, line, seconds = run_command_fault(fault, Path(scratch))
            line = line.replace(scratch, "DIR").replace("|", "\\|")
            # The page's own lock holder: its pid, host and time change every run.
            line = re.sub(rf"pid {os.getpid()} on {re.escape(socket.gethostname())}, started "
                          r"[0-9T:+-]+", "pid PID on HOST, started TIME", line)
            lines.append(f"| {fault.what} | `{_shown(fault.args)}` | {status} | {line} | "
                         f"{seconds:.1f} |")
    lines += ["", "## What a trial or a campaign names", "",
              "Each outcome, and the test in `tests/` that makes it happen.", "",
              "| fault | outcome | test |", "|---|---|---|"]
    for fault in TRIAL_FAULTS:
        tests = ", ".join(f"`{t}`" for t in fault.tests)
        lines.append(f"| {fault.what} | {fault.outcome} | {tests} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "faults.md")
    args = parser.parse_args(argv)
    text = faults_page(command_line("python -m activeeye_drake.analysis.faults", argv))
    args.out.write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
