"""Where a trial's time goes, rendered and projected, on the same seeds.

Runs seeds 0..N-1 of the default scenario at each final focal length, static
and fixating, once at each fidelity level, and prints the median of each part
of the trials' ``timing_s`` (setup, physics, render, sensor, tracking,
control, other), render calls and pixels rendered per trial, and the median
wall time. Before that it measures the limits: one raw 640 x 480 render of
this scene, one simulated second of the rig with the cameras idle, with
and without the arm's and the room's collision geometry, and the physics
floor: a simulated second of the trial's plant and differential IK with no
Python events, which bounds how much faster than rendered any projected
trial on this plant can be (printed last, as a ceiling on the ratio).

    python analysis/benchmarks/trial_timing.py [--seeds 10] [--focals 25,45]
    LP_NUM_THREADS=1 python analysis/benchmarks/trial_timing.py   # one render thread,
                                                         # as a campaign worker has
"""

import argparse
import os
import time

import numpy as np
from pydrake.geometry import ClippingRange, ColorRenderCamera, RenderCameraCore
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from activeeye_drake.diagram import RENDERER_NAME, build_rig
from activeeye_drake.resources import scenario_path
from activeeye_drake.scenario import load_scenario
from activeeye_drake.sensor import render_camera_info
from activeeye_drake.timing import PARTS
from activeeye_drake.trial import build_trial, draw_setup, run_trial, set_up_context


def raw_render_ms(repeats: int = 20, look_up: bool = False) -> float:
    """One 640 x 480 colour render of the default scene through the
    QueryObject, nothing else (the cost floor of a full frame); with
    ``look_up`` the camera is turned to the empty space above the rig, so
    every pixel is background (what the cheapest possible background costs)."""
    rig = build_rig(load_scenario(scenario_path("default.yaml")))
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    camera = rig.cameras["left_camera"]
    camera_context = camera.GetMyContextFromRoot(context)
    K = camera.intrinsics(camera_context)
    core = RenderCameraCore(RENDERER_NAME, render_camera_info(K, 640, 480, 1),
                            ClippingRange(0.1, 10.0), RigidTransform())
    query = camera.GetInputPort("geometry_query").Eval(camera_context)
    parent = rig.plant.GetBodyFrameIdOrThrow(
        rig.plant.GetBodyByName("tilt_link", rig.models.pan_tilt["left_camera"]).index())
    X_PC = camera.GetMountPose(camera_context)
    if look_up:
        # The optical axis (+z) along the tilt link's +z, nearly straight up:
        # nothing of the rig is in view.
        X_PC = RigidTransform()

    def render():
        query.RenderColorImage(ColorRenderCamera(core, False), parent, X_PC)

    render()
    start = time.perf_counter()
    for _ in range(repeats):
        render()
    return 1e3 * (time.perf_counter() - start) / repeats


def idle_physics_s(collision: bool, seconds: float = 2.0) -> float:
    """Wall time of one simulated second of the rig holding still, cameras idle."""
    scenario = load_scenario(scenario_path("default.yaml"),
                             f"{{sensor: {{frame_period_s: 100.0}}, "
                             f"collision_geometry: {str(collision).lower()}}}")
    rig = build_rig(scenario)
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    simulator = Simulator(rig.diagram, context)
    simulator.AdvanceTo(0.0)
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return (time.perf_counter() - start) / seconds


def physics_floor_s(seconds: float = 4.0) -> float:
    """Wall time of one simulated second of the trial's Diagram with every
    Python event pushed out of reach (cameras, trackers, lenses, supervisor):
    what is left is what both fidelity levels share and neither can shed, the
    5 ms SAP plant with its servos, gravity compensation and differential IK at
    100 Hz, holding seed 0's start."""
    scenario = load_scenario(
        scenario_path("default.yaml"),
        "{sensor: {fidelity: projected, frame_period_s: 100.0}, "
        "lens: {update_period_s: 100.0}, servo: {tick_s: 100.0}}")
    trial = build_trial(scenario)
    context = trial.diagram.CreateDefaultContext()
    set_up_context(trial, context, draw_setup(trial, 0))
    simulator = Simulator(trial.diagram, context)
    simulator.AdvanceTo(0.0)
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return (time.perf_counter() - start) / seconds


def run_level(fidelity: str, seeds: int, focals: list[float]) -> list[dict]:
    records = []
    for fixate in (False, True):
        for focal in focals:
            scenario = load_scenario(scenario_path("default.yaml"),
                                     f"{{sensor: {{fidelity: {fidelity}}}}}")
            scenario.servo.final_focal_length_mm = focal
            scenario.servo.fixate = fixate
            trial = build_trial(scenario)
            records += [run_trial(trial, seed) for seed in range(seeds)]
    return records


def print_table(fidelity: str, records: list[dict]) -> None:
    def median(key: str) -> float:
        return float(np.median([r[key] for r in records]))

    parts = {p: float(np.median([r["timing_s"][p] for r in records])) for p in PARTS}
    sums = [sum(r["timing_s"].values()) / r["wall_time_s"] for r in records]
    converged = sum(r["converged"] for r in records)
    print(f"{fidelity}: {len(records)} trials, {converged} converged; median wall "
          f"{median('wall_time_s'):.2f} s (min {min(r['wall_time_s'] for r in records):.2f}, "
          f"max {max(r['wall_time_s'] for r in records):.2f}); median {median('looks'):.0f} "
          f"looks, {median('sim_time_s'):.2f} s simulated")
    print("  median per trial, s: " + ", ".join(f"{p} {v:.3f}" for p, v in parts.items()))
    print(f"  render calls {median('render_calls'):.0f}, pixels rendered "
          f"{median('pixels_rendered') / 1e6:.2f} M per trial (medians); parts sum to "
          f"{min(sums):.3f}-{max(sums):.3f} of the wall time")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--focals", default="25,45")
    parser.add_argument("--limits", action="store_true", help="print the limits only")
    args = parser.parse_args()
    focals = [float(f) for f in args.focals.split(",")]
    print(f"LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}")
    print(f"raw 640x480 render of this scene: {raw_render_ms():.1f} ms; of background only "
          f"(the camera turned to the empty space above): {raw_render_ms(look_up=True):.1f} ms")
    print(f"one simulated second, cameras idle: {idle_physics_s(False):.3f} s wall, "
          f"{idle_physics_s(True):.3f} s with collision geometry")
    floor = physics_floor_s()
    print(f"one simulated second of the trial's plant, servos and differential IK alone "
          f"(no Python events): {floor:.4f} s wall")
    if args.limits:
        return
    levels = {}
    for fidelity in ("rendered", "projected"):
        levels[fidelity] = run_level(fidelity, args.seeds, focals)
        print_table(fidelity, levels[fidelity])
    rendered = {(r["seed"], r["focal_mm"], r["fixate"]): r["wall_time_s"]
                for r in levels["rendered"]}
    ratios = [rendered[(r["seed"], r["focal_mm"], r["fixate"])] / r["wall_time_s"]
              for r in levels["projected"]]
    print(f"rendered / projected wall time on the same trials: median {np.median(ratios):.1f}x "
          f"(min {min(ratios):.1f}x, max {max(ratios):.1f}x)")
    # No projected trial can cost less than its share of the floor: the
    # largest ratio any projected level on this plant could reach.
    ceilings = [rendered[(r["seed"], r["focal_mm"], r["fixate"])] / (floor * r["sim_time_s"])
                for r in levels["projected"]]
    print(f"rendered wall time / the physics floor over the same simulated time: median "
          f"{np.median(ceilings):.1f}x (the ceiling of that ratio)")


if __name__ == "__main__":
    main()
