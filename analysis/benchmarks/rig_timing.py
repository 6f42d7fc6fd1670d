"""Times the rig: one rendered 640x480 image per oversampling factor, one
simulated second with the cameras idle, and the arm's steady-state error.

    python analysis/benchmarks/rig_timing.py [--scenario sims/default.yaml]
"""

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from activeeye_drake.rig_diagram import build_rig
from activeeye_drake.rig.resources import scenario_path
from activeeye_drake.scenario import load_scenario


def time_render(scenario_file, oversampling: int, repeats: int = 20) -> float:
    scenario = load_scenario(scenario_file, f"{{sensor: {{oversampling: {oversampling}}}}}")
    rig = build_rig(scenario)
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    camera = rig.cameras["left_camera"]
    camera_context = camera.GetMyContextFromRoot(context)
    camera.render(camera_context, full_frame=True)  # warm up the renderer
    start = time.perf_counter()
    for _ in range(repeats):
        camera.render(camera_context, full_frame=True)
    return (time.perf_counter() - start) / repeats


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default=str(scenario_path("default.yaml")))
    args = parser.parse_args()
    for s in (1, 2, 3, 4):
        print(f"render 640x480, oversampling {s}: {1e3 * time_render(args.scenario, s):.1f} ms")

    # Cameras idle: a frame period longer than the run, so none renders after t = 0.
    scenario = load_scenario(args.scenario, "{sensor: {frame_period_s: 100.0}}")
    rig = build_rig(scenario)
    context = rig.diagram.CreateDefaultContext()
    q0 = rig.models.arm_model.q0
    q_command = q0 + np.radians([5.0, -4.0, 3.0, 6.0, -5.0, 4.0, -3.0][:q0.size])
    rig.hold_commands(context, arm__position_command=q_command)
    simulator = Simulator(rig.diagram, context)
    simulator.AdvanceTo(0.0)
    start = time.perf_counter()
    simulator.AdvanceTo(1.0)
    wall = time.perf_counter() - start
    print(f"simulate 1 s of the rig, cameras idle: {wall:.2f} s wall "
          f"({1.0 / wall:.2f}x real time)")
    simulator.AdvanceTo(3.0)
    q = rig.diagram.GetOutputPort("arm.state").Eval(context)[:q0.size]
    print(f"arm steady-state error 3 s after a 3-6 deg step: "
          f"max {np.abs(q - q_command).max():.2e} rad over {q0.size} joints")


if __name__ == "__main__":
    main()
