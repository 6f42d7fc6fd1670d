"""The ``activeeye`` command line."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from activeeye_drake.scenario import ScenarioError, load_scenario


def _add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", type=Path, default=None,
                        help="scenario YAML file (default: the built-in defaults, "
                             "the same as sims/default.yaml)")
    parser.add_argument("--scenario_text", default="{}",
                        help="YAML applied on top of the scenario, e.g. "
                             "'{lens: {initial_focal_length_mm: 35}}'")


def _view(args: argparse.Namespace) -> int:
    import numpy as np
    from pydrake.geometry import StartMeshcat
    from pydrake.systems.analysis import Simulator

    from activeeye_drake.diagram import build_rig
    from activeeye_drake.scene import CAMERA_NAMES

    scenario = load_scenario(args.scenario, args.scenario_text)
    duration = scenario.simulation_duration_s if args.duration is None else args.duration
    if duration < 0:
        raise ScenarioError(f"--duration = {duration} must be >= 0")
    meshcat = StartMeshcat()
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    rig = build_rig(scenario, meshcat=meshcat)
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    simulator = Simulator(rig.diagram, context)
    simulator.set_target_realtime_rate(0.0 if args.record else 1.0)
    if args.record:
        rig.meshcat_visualizer.StartRecording()
    simulator.AdvanceTo(duration)
    if args.images is not None:
        import cv2
        args.images.mkdir(parents=True, exist_ok=True)
        from activeeye_drake.overlay import draw_tracking
        for name in CAMERA_NAMES:
            frame = rig.camera_frame(context, name)
            path = args.images / f"{name}.png"
            cv2.imwrite(str(path), np.ascontiguousarray(frame.rgb[:, :, ::-1]))
            observation = rig.diagram.GetOutputPort(f"{name}.observation").Eval(context)
            tracked = draw_tracking(frame.rgb, observation, frame.windows)
            cv2.imwrite(str(args.images / f"{name}_tracked.png"), tracked[:, :, ::-1])
            print(f"wrote {path} and its _tracked overlay (t = {frame.time_s:.3f} s; "
                  f"tracked at t = {observation.time_s:.3f} s)")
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
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except ScenarioError as e:
        print(f"activeeye: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
