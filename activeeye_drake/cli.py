"""The ``activeeye`` command line."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

from activeeye_drake.durable_files import replace_whole
from activeeye_drake.fidelity.levels import check_renderer_available, level_of
from activeeye_drake.plugins import load_plugins, plugin_frame
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.scenario.errors import first_line, one_line_message
from activeeye_drake.wall_clock import WallTimeLimit, wall_time_limit


def check_output_file(path: Path | None, flag: str) -> None:
    """Refuses (ScenarioError) an output file that could not be written:
    one that is a directory, or whose nearest existing ancestor is not a
    writable directory (missing directories below it are made when
    written). Checked by creating a file there and removing it."""
    if path is None:
        return
    if path.is_dir():
        raise ScenarioError(f"{flag} {path} is a directory; it needs a file name")
    _check_creatable(path.parent, flag, path)


def check_output_dir(path: Path | None, flag: str) -> None:
    """Refuses an output directory that is a file, or could not be made."""
    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise ScenarioError(f"{flag} {path} is a file; it needs a directory")
    _check_creatable(path, flag, path)


def _check_creatable(directory: Path, flag: str, path: Path) -> None:
    existing = Path(os.path.abspath(directory))
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ScenarioError(f"{flag} {path}: {existing} is a file, not a directory")
    try:
        with tempfile.NamedTemporaryFile(dir=existing, prefix=".activeeye-check-"):
            pass
    except OSError as e:
        raise ScenarioError(f"{flag} {path}: cannot write in {existing} ({e.strerror})") \
            from None


def check_seed(seed: int | None, flag: str = "--seed") -> None:
    if seed is not None and seed < 0:
        raise ScenarioError(f"{flag} {seed} must be an integer >= 0")


def _add_plugin_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--plugin", action="append", default=[], metavar="PATH_OR_MODULE",
                        help="a Python file or module of your own, imported first (its control "
                             "laws' tags are then known); may be given several times")


def _add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    _add_plugin_argument(parser)
    parser.add_argument("--scenario", type=Path, default=None,
                        help="scenario YAML file (default: the built-in defaults, "
                             "the same as sims/default.yaml; for campaign, "
                             "sims/paper_experiment.yaml)")
    parser.add_argument("--scenario_text", default="{}",
                        help="YAML applied on top of the scenario, e.g. "
                             "'{lens: {initial_focal_length_mm: 35}}'")


def _start_meshcat(scenario, serve: bool):
    """Meshcat, its first view framing the arm, the disks and the head; its
    address is announced only where it is served to be watched (``serve``),
    not where it only records a replay."""
    import logging

    from pydrake.geometry import StartMeshcat

    from activeeye_drake.views.viewing import frame_the_scene
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    if not serve:
        # Drake says where Meshcat listens; a replay being recorded is not watched there.
        drake_log.setLevel(logging.WARNING)
    try:
        meshcat = StartMeshcat()
    finally:
        drake_log.setLevel(level)
    frame_the_scene(meshcat, scenario)
    if serve:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def _refuse_what_the_level_cannot(scenario, flags: dict, images: bool = False) -> None:
    """What ideal motion cannot give (no Simulator: the rig is posed from
    event to event), nor, with ``images``, a level without a renderer, nor
    a render engine this machine cannot run: a clear error naming the flag
    or the engine."""
    level = level_of(scenario)
    check_renderer_available(level)
    for flag, value in flags.items():
        if value and not level.simulated:
            raise ScenarioError(f"{flag} needs motion: dynamic: on ideal motion ({level.name}) "
                                "the rig is posed from event to event, with no physics to show")
    if images and not level.has_renderer:
        raise ScenarioError("--images needs rendered images or the plant's dynamics: the "
                            "kinematic level renders nothing")


def _view(args: argparse.Namespace) -> int:
    import numpy as np
    from pydrake.systems.analysis import Simulator

    from activeeye_drake.rig_diagram import build_rig

    scenario = load_scenario(args.scenario, args.scenario_text)
    _refuse_what_the_level_cannot(scenario, {"activeeye view": True})
    duration = scenario.simulation_duration_s if args.duration is None else args.duration
    if not duration >= 0:
        raise ScenarioError(f"--duration = {duration} must be >= 0")
    check_output_file(args.record, "--record")
    check_output_dir(args.images, "--images")
    meshcat = _start_meshcat(scenario, serve=not args.record)
    rig = build_rig(scenario, meshcat=meshcat)
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    simulator = Simulator(rig.diagram, context)
    simulator.set_target_realtime_rate(0.0 if args.record else 1.0)
    if rig.target_stage is not None:
        # The path the target's stage takes it along.
        from activeeye_drake.views.viewing import draw_path
        stage_context = rig.target_stage.GetMyContextFromRoot(context)
        X_BF = rig.plant.GetFrameByName("target_corner").GetFixedPoseInBodyFrame()
        draw_path(meshcat, "target_corner", [
            (rig.target_stage.pose_at(stage_context, t) @ X_BF).translation()
            for t in np.linspace(0.0, duration, 200)])
    if args.record:
        rig.meshcat_visualizer.StartRecording()
    simulator.AdvanceTo(duration)
    if args.images is not None:
        from activeeye_drake.views.overlay import write_camera_images
        for path in write_camera_images(rig, context, args.images):
            print(f"wrote {path}")
        pseudo = rig.diagram.GetOutputPort("pseudo_image").Eval(context)
        print("pseudo-image u = [u_t - u_f, v_t - v_f, rsd] = "
              + (np.array2string(pseudo.u, precision=2) if pseudo.valid else pseudo.reason))
    if args.record:
        rig.meshcat_visualizer.StopRecording()
        rig.meshcat_visualizer.PublishRecording()
        args.record.parent.mkdir(parents=True, exist_ok=True)
        args.record.write_text(meshcat.StaticHtml())
        print(f"wrote {args.record}")
        return 0
    print("Serving the scene; Ctrl-C to quit.", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 0




def _trial(args: argparse.Namespace) -> int:
    from activeeye_drake.campaigns.results import json_text
    from activeeye_drake.trial import build_trial, run_trial
    from activeeye_drake.views.video import VIDEO_SUFFIXES

    overrides = [args.scenario_text]
    if args.focal is not None:
        # Any focal length the lens reaches (validated with the scenario).
        overrides.append(f"{{servo: {{final_focal_length_mm: {args.focal!r}}}}}")
    if args.fixate:
        overrides.append("{servo: {fixate: true}}")
    scenario = load_scenario(args.scenario, *overrides)
    check_seed(args.seed)
    _refuse_what_the_level_cannot(scenario, {"--video": args.video, "--meshcat": args.meshcat,
                                       "--record": args.record}, images=bool(args.images))
    if args.video is not None and args.video.suffix.lower() not in VIDEO_SUFFIXES:
        raise ScenarioError(f"--video {args.video}: a video is .mp4 or .gif")
    for flag, path in (("--json", args.json), ("--video", args.video),
                       ("--record", args.record)):
        check_output_file(path, flag)
    check_output_dir(args.images, "--images")
    meshcat = None
    if args.meshcat or args.record:
        meshcat = _start_meshcat(scenario, serve=args.meshcat)
    trial = build_trial(scenario, meshcat=meshcat, video=args.video is not None)
    visualizer = trial.rig.meshcat_visualizer
    if args.record:
        visualizer.StartRecording()
    seed = scenario.random_seed if args.seed is None else args.seed
    try:
        with wall_time_limit(scenario.trial.wall_time_limit_s):
            record = run_trial(trial, seed, images_dir=args.images, video_path=args.video)
    except WallTimeLimit as e:
        print(f"activeeye: error: {e}: stopped", file=sys.stderr)
        return 1
    except Exception as e:
        # A user's own code that raised is named in one line, where it raised.
        where = plugin_frame(e, args.plugins)
        if where is None:
            raise
        print(f"activeeye: error: the plugin raised {type(e).__name__}: {first_line(e)} "
              f"(at {where})", file=sys.stderr)
        return 1
    if meshcat is not None and record.get("target_path"):
        # A moving target's path, and the reference corner's after it.
        from activeeye_drake.views.viewing import REFERENCE_PATH_RGBA, draw_path
        target = [p[1:] for p in record["target_path"]]
        draw_path(meshcat, "target_corner", target)
        offset = [0.0, 0.0, scenario.servo.approach_offset_m]
        draw_path(meshcat, "reference_corner",
                  [[t + 1e-3 * e + o for t, e, o in zip(p, q[1:], offset)]
                   for p, q in zip(target, record["pursuit_path"])], REFERENCE_PATH_RGBA)
    if args.record:
        visualizer.StopRecording()
        visualizer.PublishRecording()
        args.record.parent.mkdir(parents=True, exist_ok=True)
        replace_whole(args.record, meshcat.StaticHtml())
    print(trial_summary(record))
    if args.images:
        print(f"wrote the last frames to {args.images}/")
    if args.video:
        print(f"wrote {len(trial.look_recorder.frames)} looks to {args.video}")
    if args.record:
        print(f"wrote {args.record}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        replace_whole(args.json, json_text(record, indent=1) + "\n")
        print(f"wrote {args.json}")
    # A script tells a converged trial (0) from a failed one (1) and from
    # bad input (2).
    return 0 if record["converged"] else 1


def _campaign(args: argparse.Namespace) -> int:
    from activeeye_drake.campaigns.results import RESULTS_FILE
    from activeeye_drake.campaigns.campaign import run_campaign
    from activeeye_drake.rig.resources import scenario_path

    path = args.scenario if args.scenario is not None else scenario_path("paper_experiment.yaml")
    scenario = load_scenario(path, args.scenario_text)
    if args.trials is not None and args.trials <= 0:
        raise ScenarioError(f"--trials {args.trials} must be a positive number")
    if args.workers <= 0:
        raise ScenarioError(f"--workers {args.workers} must be a positive number")
    check_output_dir(args.out, "--out")
    records = run_campaign(scenario, args.out, trials=args.trials, workers=args.workers,
                           scheduler=args.scheduler, command_line=args.command_line,
                           plugins=args.plugins)
    converged = sum(1 for r in records if r.get("converged"))
    print(f"{len(records)} trials in {args.out / RESULTS_FILE}: {converged} converged, "
          f"{len(records) - converged} failed")
    return 0


def _diagram(args: argparse.Namespace) -> int:
    from activeeye_drake.views.diagram_figure import check_figure_path, write_diagram_figure
    from activeeye_drake.trial import build_trial

    scenario = load_scenario(args.scenario, args.scenario_text)
    check_figure_path(args.out)
    check_output_file(args.out, "--out")
    if args.depth < 0:
        raise ScenarioError(f"--depth {args.depth} must be >= 0")
    write_diagram_figure(build_trial(scenario).diagram, args.out, args.depth)
    print(f"wrote {args.out}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from activeeye_drake.analysis.report import write_report
    from activeeye_drake.analysis.pages import command_line
    check_output_dir(args.out, "--out")
    if args.compare is not None and not (args.compare / "trials.jsonl").is_file():
        raise ScenarioError(f"--compare {args.compare}: no campaign results there "
                            "(no trials.jsonl)")
    if args.recheck is not None:
        if args.compare is None:
            raise ScenarioError("--recheck needs --compare: it tests again the differences "
                                "--compare's table holds")
        for directory in args.recheck:
            if not (directory / "trials.jsonl").is_file():
                raise ScenarioError(f"--recheck {directory}: no campaign results there "
                                    "(no trials.jsonl)")
    report = write_report(args.results, args.out, args.compare,
                          command=command_line("activeeye"),
                          recheck=tuple(args.recheck) if args.recheck else None)
    print(f"wrote {report} and its figures")
    return 0


def trial_summary(record: dict) -> str:
    """One screen about a trial: whether it converged (or why not), whether
    its error is inside the one-pixel bound on each axis, the error, how long
    it took; the rest is in ``--json``."""
    from activeeye_drake.referee.paper import one_pixel_error_mm
    # Scored and labelled by what the lens and the head did (records made
    # before they said: by the configuration).
    focal = round(record.get("final_focal_mm") or record["focal_mm"], 1)
    bound = record.get("one_pixel_bound_mm") or one_pixel_error_mm(focal)
    e = record["error_mm"]
    fixated = record.get("fixated", record["fixate"])
    head = ("fixating head" if fixated else "static head" if record["active_head"]
            else "fixed (passive) head")
    if record.get("head_turn_s") is not None:
        head += f" (turned behind the method's back at {record['head_turn_s']:.2f} s)"
    stages = list(record["stage_time_s"])
    check = record.get("final_check")
    if record["converged"]:
        outcome = ("converged, but seen APART at the final check" if check and check["apart"]
                   else "converged")
    else:
        last = [s for s in stages if s not in ("failed", "done")]
        outcome = f"FAILED: {record['reason']}" + (f" (in stage {last[-1]})" if last else "")
    outside = [f"{axis} ({value:+.3f} beyond ±{limit:.3f})"
               for axis, value, limit in zip("XYZ", e, bound) if abs(value) > limit]
    lines = [
        f"trial seed {record['seed']}: {head}, final focal length {focal:g} mm"
        + (", wide search" if record["wide_search"] else "")
        + (f", arm {record['arm']}" if record.get("arm") not in (None, "iiwa14") else ""),
        f"  {outcome} after {record['iterations']} servo steps and {record['looks']} looks: "
        f"{record['sim_time_s']:.2f} s simulated, {record['wall_time_s']:.1f} s of wall time",
        "  error, reference corner minus target corner, mm (X depth, Y lateral, Z up):",
        f"      X {e[0]:+.3f}   Y {e[1]:+.3f}   Z {e[2]:+.3f}",
        f"  one-pixel bound at {focal:g} mm (the error one pixel of image error causes), mm:",
        f"      X ±{bound[0]:.3f}  Y ±{bound[1]:.3f}  Z ±{bound[2]:.3f}   "
        + ("inside on every axis" if not outside else "OUTSIDE on " + ", ".join(outside)),
    ]
    if record.get("target_motion"):
        lines.insert(2, f"  the target moved: {record['target_motion']['described']} (the error "
                        "below is at the trial's end, after the final move and the rest"
                        + ("; the trial is judged by its hold, under pursuit)"
                           if record.get("pursuit_s") else ")"))
        pursuit = record.get("pursuit")
        if pursuit is None and record.get("pursuit_s"):
            lines.append("  pursuit: the target was never acquired")
        elif pursuit is None:
            pass
        elif pursuit["rms_mm"] is not None:
            r, peak = pursuit["rms_mm"], pursuit["max_mm"]
            lag = "-" if pursuit["lag_s"] is None else f"{pursuit['lag_s']:.1f} s"
            lines.append(
                f"  pursuit: acquired at {pursuit['acquire_s']:.2f} s, held "
                f"{pursuit['held_s']:.2f} s; error at the approach point, RMS X "
                f"{r[0]:.3f} Y {r[1]:.3f} Z {r[2]:.3f} mm (max {peak[0]:.3f} {peak[1]:.3f} "
                f"{peak[2]:.3f}), lag {lag}")
    if check is not None:
        if not check["seen"]:
            lines.append("  final check, the look after the final move: not measured (a corner "
                         "hidden or out of a view)")
        else:
            u, limit = check["image_error_px"], check["limit_px"]
            said = (f"APART on {', '.join(check['apart'])} (beyond ±{limit:g} px)"
                    if check["apart"] else f"within ±{limit:g} px on every axis")
            lines.append(f"  final check, the look after the final move, px: u {u[0]:+.3f}  "
                         f"v {u[1]:+.3f}  rsd {u[2]:+.3f}   " + said)
    if record["k_measured"]:
        lines.append("  zoom factors k = f'/f, measured from the target's apparent size (true): "
                     + ", ".join(f"{m:.4f} ({t:.4f})" if m is not None and t is not None
                                 else "not measured"
                                 for m, t in zip(record["k_measured"], record["k_true"])))
    lines.append("  time in each stage, s: " + ", ".join(
        f"{k} {v:.2f}" for k, v in record["stage_time_s"].items()))
    if "timing_s" in record:
        lines.append("  wall time, s: " + ", ".join(
            f"{k} {v:.2f}" for k, v in record["timing_s"].items())
            + f" ({record['render_calls']} renders, {record['pixels_rendered'] / 1e6:.1f} M px)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="activeeye",
        description="Guide a robot arm with an active, uncalibrated stereo head (Drake).")
    commands = parser.add_subparsers(dest="command", required=True)
    view = commands.add_parser(
        "view", help="simulate the rig holding still and show it in Meshcat")
    _add_scenario_arguments(view)
    view.add_argument("--duration", type=float, default=None,
                      help="simulated seconds (default: the scenario's)")
    view.add_argument("--record", type=Path, default=None, metavar="FILE.html",
                      help="write a self-contained Meshcat replay and exit")
    view.add_argument("--images", type=Path, default=None, metavar="DIR",
                      help="write the two cameras' last images as PNG here")
    view.set_defaults(run=_view)
    trial = commands.add_parser(
        "trial", help="run one seeded trial of the paper's task and score it")
    _add_scenario_arguments(trial)
    trial.add_argument("--seed", type=int, default=None,
                       help="the trial's seed (default: the scenario's random_seed)")
    trial.add_argument("--focal", type=float, default=None, metavar="MM",
                       help="final focal length, mm, anywhere from the lens's initial focal "
                            "length to its longest (the paper's: 25, 35, 45; default: the "
                            "scenario's)")
    trial.add_argument("--fixate", action="store_true",
                       help="fixate the target with the pan-tilt units after zooming")
    trial.add_argument("--json", type=Path, default=None, metavar="FILE",
                       help="write the trial's record as JSON")
    trial.add_argument("--meshcat", action="store_true", help="show the trial in Meshcat")
    trial.add_argument("--video", type=Path, default=None, metavar="FILE.mp4|FILE.gif",
                       help="both cameras side by side, one frame per look, with the "
                            "tracking overlay (MP4 or GIF, 3 frames a second)")
    trial.add_argument("--images", type=Path, default=None, metavar="DIR",
                       help="write both cameras' last frames (and tracking overlays) here")
    trial.add_argument("--record", type=Path, default=None, metavar="FILE.html",
                       help="write a self-contained Meshcat replay of the trial")
    trial.set_defaults(run=_trial)
    campaign = commands.add_parser(
        "campaign", help="run the scenario's grid of trials (resumable, in parallel)")
    _add_scenario_arguments(campaign)
    campaign.set_defaults(scenario=None)
    campaign.add_argument("--out", type=Path, required=True, metavar="DIR",
                          help="results directory (DIR/trials.jsonl; a rerun resumes)")
    campaign.add_argument("--trials", type=int, default=None,
                          help="trials per cell (default: the scenario's)")
    campaign.add_argument("--workers", type=int, default=2,
                          help="local worker processes (default 2)")
    campaign.add_argument("--scheduler", default=None, metavar="ADDRESS",
                          help="run on this Dask distributed scheduler instead")
    campaign.set_defaults(run=_campaign)
    diagram = commands.add_parser(
        "diagram", help="draw the trial Diagram (its systems and their ports)")
    _add_scenario_arguments(diagram)
    diagram.add_argument("--out", type=Path, required=True, metavar="FILE.svg|.png|.dot",
                         help="GraphViz source (.dot), or drawn by Graphviz's dot")
    diagram.add_argument("--depth", type=int, default=1,
                         help="levels of nested Diagrams drawn (default 1: the trial's systems, "
                              "the rig as one block with its ports; 2: the rig's systems too)")
    diagram.set_defaults(run=_diagram)
    report = commands.add_parser("report", help="figures and tables from a campaign")
    _add_plugin_argument(report)
    report.add_argument("results", type=Path, metavar="DIR", help="a campaign's --out")
    report.add_argument("--out", type=Path, required=True, metavar="REPORT_DIR")
    report.add_argument("--compare", type=Path, metavar="DIR",
                        help="the same campaign at another fidelity level (or a subset of "
                             "its seeds): compared cell by cell on the seeds both ran")
    report.add_argument("--recheck", type=Path, nargs=2, metavar=("DIR", "COMPARE_DIR"),
                        help="the same two campaigns on other seeds: each difference that "
                             "holds in --compare's table is tested again on them")
    report.set_defaults(run=_report)
    args = parser.parse_args(argv)
    args.command_line = ["activeeye", *(sys.argv[1:] if argv is None else argv)]
    from activeeye_drake.campaigns.campaign import CampaignInterrupted, ClusterFailed
    from activeeye_drake.durable_files import DiskFull
    # `kill` stops a run as Ctrl-C does: a campaign stops its workers and
    # keeps its finished trials.
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        # A user's own modules first: the scenario may name their tags.
        args.plugins = load_plugins(args.plugin)
        return args.run(args)
    except ScenarioError as e:
        print(f"activeeye: error: {one_line_message(e)}", file=sys.stderr)
        return 2
    except CampaignInterrupted as e:
        print(f"activeeye: {e}", file=sys.stderr)
        return 130
    except (DiskFull, ClusterFailed) as e:
        print(f"activeeye: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("activeeye: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into a reader that stopped (`| head`): nothing to say.
        sys.stderr = open(os.devnull, "w")
        return 0
    except RuntimeError as e:
        # Drake's own failures (a contact solver that does not converge at
        # too large a plant_config.time_step, say): one line, not a traceback.
        print(f"activeeye: error: the simulation failed: {first_line(e)}", file=sys.stderr)
        return 1


def _interrupt(signum, frame):
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
