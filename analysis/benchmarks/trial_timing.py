"""Where a trial's time goes at each level, on the same seeds.

Runs seeds 0..N-1 of the default scenario at each final focal length, static
and fixating, once at each fidelity level, and prints the median of each part
of the trials' ``timing_s`` (setup, physics, render, sensor, tracking,
control, other), render calls and pixels rendered per trial, and the median
wall time. Before that it measures the limits: with each render engine, one
raw 640 x 480 render of this scene, of background only and of a window on a
disk, and what a trial's own render calls cost with parts of the scene taken
out (render_cost_by_geometry); one simulated second of the rig with the cameras idle, with
and without the arm's and the room's collision geometry, and the physics
floor: a simulated second of the trial's plant and differential IK with no
Python events, which bounds how much faster than rendered any projected
trial on this plant can be (printed last, as a ceiling on the ratio; the
kinematic level has no plant to step).

    python analysis/benchmarks/trial_timing.py [--seeds 10] [--focals 25,45] [--page docs/speed.md]
    LP_NUM_THREADS=1 python analysis/benchmarks/trial_timing.py   # one render thread,
                                                         # as a campaign worker has
"""

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import ClippingRange, ColorRenderCamera, RenderCameraCore
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from activeeye_drake.rig_diagram import RENDERER_NAME, build_rig
from activeeye_drake.registry import render_engine
from activeeye_drake.rig.resources import scenario_path
from activeeye_drake.scenario import load_scenario
from activeeye_drake.rig.sensor import render_camera_info
from activeeye_drake.timing import PARTS
from activeeye_drake import trial as trial_module
from activeeye_drake.trial import build_trial, draw_setup, run_trial, set_up_context


def raw_render_ms(repeats: int = 20, look_up: bool = False, engine: str = "vtk",
                  size: tuple[int, int] = (640, 480), at_centre: bool = False) -> float:
    """One colour render of the default scene through the QueryObject,
    nothing else (the cost floor of a frame): 640 x 480 by default, or
    ``size`` centred on the target disk's tracked corner (a window filled by
    the disk and what lies behind it), or with ``at_centre`` on the image's
    centre (a 4 x 4 there is what a call costs whatever its pixels); with
    ``look_up`` the camera is turned
    to the empty space above the rig, so every pixel is background (what the
    cheapest possible frame costs)."""
    rig = build_rig(load_scenario(scenario_path("default.yaml"),
                                  f"{{sensor: {{renderer: {engine}}}}}"))
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    camera = rig.cameras["left_camera"]
    camera_context = camera.GetMyContextFromRoot(context)
    K = camera.intrinsics(camera_context)
    width, height = size
    if at_centre:
        K = K.copy()
        K[:2, 2] -= (np.array([640, 480]) - np.array(size)) / 2
    elif size != (640, 480):
        # The window's own camera: the principal point shifted so that the
        # corner lies at the window's centre.
        corner = camera.render(camera_context, windows=()).truth.tracked[0].corner_px
        K = K.copy()
        K[:2, 2] += np.array([width / 2, height / 2]) - corner
    core = RenderCameraCore(RENDERER_NAME, render_camera_info(K, width, height, 1),
                            ClippingRange(0.1, 10.0), RigidTransform())
    query = camera.GetInputPort("geometry_query").Eval(camera_context)
    parent = rig.plant.GetBodyFrameIdOrThrow(
        rig.plant.GetBodyByName("tilt_link", rig.models.pan_tilt["left_camera"]).index())
    X_PC = camera.GetMountPose(camera_context)
    if look_up:
        # The optical axis (+z) along the tilt link's +z, nearly straight up:
        # nothing of the rig is in view.
        X_PC = RigidTransform()

    before = render_engine(engine).before_render

    def render():
        before()
        query.RenderColorImage(ColorRenderCamera(core, False), parent, X_PC)

    render()
    start = time.perf_counter()
    for _ in range(repeats):
        render()
    return 1e3 * (time.perf_counter() - start) / repeats


# The scene's geometry in groups, by the model instance that owns it.
GEOMETRY_GROUPS = (("the arm", ("iiwa14",)),
                   ("the room (floor and back wall)", ("lab",)),
                   ("the head (mount, pan-tilt units)",
                    ("stereo_head_mount", "left_camera_pan_tilt", "right_camera_pan_tilt")))


def render_cost_by_geometry(engine: str, seed: int = 0, repeats: int = 2) -> dict:
    """What a trial's render calls cost, and what each part of the scene adds:
    seed ``seed`` at the default focal length on ideal motion with ``engine``;
    each of its calls (the same cameras, sizes and poses) is made again with
    the rig where the trial ended, first with the whole scene, then with the
    perception role taken from one more group of ``GEOMETRY_GROUPS`` at a
    time, down to the two disks alone (the best of ``repeats`` runs each)."""
    from pydrake.geometry import Role

    from activeeye_drake.systems.camera import ZoomCamera

    calls, seen = [], {}
    rendered = ZoomCamera._rendered

    def logged(self, query_object, K, width, height, oversampling, X_PV, kind):
        seen.update(query=query_object, parent=self._parent)
        start = time.perf_counter()
        image = rendered(self, query_object, K, width, height, oversampling, X_PV, kind)
        calls.append((K.copy(), width, height, oversampling, RigidTransform(X_PV),
                      time.perf_counter() - start))
        return image

    scenario = load_scenario(scenario_path("default.yaml"),
                             f"{{sensor: {{renderer: {engine}}}, motion: ideal}}")
    trial = build_trial(scenario)
    ZoomCamera._rendered = logged
    try:
        run_trial(trial, seed, on_context=lambda _, context: seen.update(root=context))
    finally:
        ZoomCamera._rendered = rendered
    pixels = sum(w * h * s * s for _, w, h, s, _, _ in calls)
    camera = trial.rig.cameras["left_camera"]
    root = seen["root"]

    def replay() -> float:
        query = camera.GetInputPort("geometry_query").Eval(camera.GetMyContextFromRoot(root))
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            for K, w, h, s, X_PV, _ in calls:
                core = RenderCameraCore(RENDERER_NAME, render_camera_info(K, w, h, s),
                                        ClippingRange(0.1, 10.0), RigidTransform())
                render_engine(engine).before_render()
                query.RenderColorImage(ColorRenderCamera(core, False), seen["parent"], X_PV)
            best = min(best, time.perf_counter() - start)
        return best

    result = dict(calls=len(calls), pixels_m=pixels / 1e6,
                  in_trial_s=sum(c[-1] for c in calls), steps=[("the whole scene", replay())])
    scene_graph, plant = trial.rig.scene_graph, trial.rig.plant
    scene_context = scene_graph.GetMyMutableContextFromRoot(root)
    inspector = scene_graph.model_inspector()
    for label, owners in GEOMETRY_GROUPS:
        for geometry in inspector.GetAllGeometryIds(Role.kPerception):
            if inspector.GetName(geometry).split("::")[0] in owners:
                scene_graph.RemoveRole(scene_context, plant.get_source_id(), geometry,
                                       Role.kPerception)
        result["steps"].append((f"without {label}", replay()))
    return result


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


def run_levels(levels: dict[str, str], seeds: int, focals: list[float]) -> dict[str, list]:
    """Each seed of each cell at every one of ``levels`` (name: scenario
    text), the levels taking turns trial by trial (the first in turn
    changing with the seed), so that a drift of the host's speed falls on
    them alike. They solve their starts together (the first cell of a seed
    pays, whichever level runs it first; the cells after it reuse them, as
    a campaign worker's do)."""
    trial_module._starts.clear()
    records = {name: [] for name in levels}
    for fixate in (False, True):
        for focal in focals:
            trials = {}
            for name, text in levels.items():
                scenario = load_scenario(scenario_path("default.yaml"), text)
                scenario.servo.final_focal_length_mm = focal
                scenario.servo.fixate = fixate
                trials[name] = build_trial(scenario)
            names = list(levels)
            for seed in range(seeds):
                turn = seed % len(names)
                for name in names[turn:] + names[:turn]:
                    trial = trials[name]
                    record = run_trial(trial, seed)
                    # The render's split between the tracked rectangles and
                    # the fine windows (the trial's counters, not in its record).
                    counters = trial.timing.counters
                    record["render_by_kind"] = {
                        kind: {what: counters.get(f"{kind}_{what}", 0.0)
                               for what in RENDER_COUNTERS}
                        for kind in RENDER_KINDS}
                    record["region_box_pixels"] = counters.get("region_box_pixels", 0.0)
                    records[name].append(record)
    return records


# What a frame renders: the rectangles holding the tracked disks at
# sensor.oversampling, and the windows along their edges at
# sensor.window_oversampling.
RENDER_KINDS = {"region": "the tracked rectangles", "window": "the fine edge windows"}
RENDER_COUNTERS = ("render_calls", "pixels_rendered", "render_s")


def level_summary(records: list[dict]) -> dict:
    """Medians of one level's trials: the parts of the wall time and the rest."""
    def median(key: str) -> float:
        return float(np.median([r[key] for r in records]))

    sums = [sum(r["timing_s"].values()) / r["wall_time_s"] for r in records]
    return dict(trials=len(records), converged=sum(r["converged"] for r in records),
                wall=median("wall_time_s"), wall_min=min(r["wall_time_s"] for r in records),
                wall_max=max(r["wall_time_s"] for r in records),
                parts={p: float(np.median([r["timing_s"][p] for r in records])) for p in PARTS},
                render_calls=median("render_calls"), pixels_m=median("pixels_rendered") / 1e6,
                looks=median("looks"), sim_time=median("sim_time_s"),
                region_box_pixels_m=median("region_box_pixels") / 1e6,
                parts_sum=(min(sums), max(sums)),
                by_kind={kind: {what: float(np.median([r["render_by_kind"][kind][what]
                                                       for r in records]))
                                for what in RENDER_COUNTERS}
                         for kind in RENDER_KINDS})


def print_level(fidelity: str, s: dict) -> None:
    print(f"{fidelity}: {s['trials']} trials, {s['converged']} converged; median wall "
          f"{s['wall']:.2f} s (min {s['wall_min']:.2f}, max {s['wall_max']:.2f}); median "
          f"{s['looks']:.0f} looks, {s['sim_time']:.2f} s simulated")
    print("  median per trial, s: " + ", ".join(f"{p} {v:.3f}" for p, v in s["parts"].items()))
    print(f"  render calls {s['render_calls']:.0f}, pixels rendered {s['pixels_m']:.2f} M per "
          f"trial (medians); parts sum to {s['parts_sum'][0]:.3f}-{s['parts_sum'][1]:.3f} of "
          "the wall time")
    for kind, c in s["by_kind"].items():
        print(f"  {RENDER_KINDS[kind]}: {c['render_calls']:.0f} render calls, "
              f"{c['pixels_rendered'] / 1e6:.2f} M pixels, {c['render_s']:.3f} s (medians)")


PART_NAMES = {
    "setup": "setup (the seed's draw, the start's IK, a fresh Context)",
    "physics": "physics (plant, differential IK, the framework)",
    "render": "render (`QueryObject.RenderColorImage`)",
    "sensor": "sensor (integrating, warping, compositing)",
    "tracking": "tracking (the corner trackers)",
    "control": "control (the supervisor's ticks)",
    "other": "other (scoring, the record)",
}


def machine() -> str:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores ({model or platform.processor() or 'CPU unknown'})"


# The levels measured: the rendered level with each render engine on each
# motion, the rendered level with its edge windows sampled once a pixel along
# their edges (sensor.window_along_edge_oversampling), the projected and the
# kinematic level. The rendered ones take turns trial by trial.
ALONG_EDGE = "rendered, windows coarse along edges"
GL_IDEAL = "rendered (gl), ideal motion"
GL_IDEAL_ALONG_EDGE = "rendered (gl), ideal motion, windows coarse along edges"
LEVEL_SCENARIOS = {
    "rendered": "{sensor: {fidelity: rendered}}",
    "rendered (gl)": "{sensor: {fidelity: rendered, renderer: gl}}",
    "rendered, ideal motion": "{sensor: {fidelity: rendered}, motion: ideal}",
    GL_IDEAL: "{sensor: {fidelity: rendered, renderer: gl}, motion: ideal}",
    ALONG_EDGE: "{sensor: {fidelity: rendered, window_along_edge_oversampling: 1}}",
    GL_IDEAL_ALONG_EDGE: "{sensor: {fidelity: rendered, renderer: gl, "
                         "window_along_edge_oversampling: 1}, motion: ideal}",
    "projected": "{sensor: {fidelity: projected}}",
    "kinematic": "{sensor: {fidelity: kinematic}}",
}
LEVELS = tuple(LEVEL_SCENARIOS)
RENDERED_LEVELS = LEVELS[:6]


def speed_page(command: str, args, limits: dict, levels: dict, ratios: dict, ceilings,
               load: tuple[float, float], costs: dict) -> str:
    from activeeye_drake.analysis.pages import written_by

    def row(name, cell):
        return (name, *(cell(levels[level]) for level in LEVELS))

    regions, windows = (levels["rendered"]["by_kind"][kind] for kind in ("region", "window"))
    along = levels[ALONG_EDGE]["by_kind"]["window"]
    default_converged = levels["rendered"]["converged"]

    rows = [row("wall time", lambda s: f"**{s['wall']:.2f} s** ({s['wall_min']:.2f}-"
                                       f"{s['wall_max']:.2f})")]
    rows += [row(PART_NAMES[p], lambda s, p=p: f"{s['parts'][p]:.3f} s") for p in PARTS]
    rows.append(row("render calls / pixels rendered",
                    lambda s: f"{s['render_calls']:.0f} / {s['pixels_m']:.2f} M"))
    rows += [row(f"of which {name}: calls / pixels / render time",
                 lambda s, kind=kind: "{render_calls:.0f} / {m:.2f} M / {render_s:.3f} s".format(
                     m=s["by_kind"][kind]["pixels_rendered"] / 1e6, **s["by_kind"][kind]))
             for kind, name in RENDER_KINDS.items()]
    rows += [row("looks / simulated time", lambda s: f"{s['looks']:.0f} / {s['sim_time']:.2f} s"),
             row("converged", lambda s: f"{s['converged']} of {s['trials']}")]
    lines = ["# Speed", "", written_by(command), "",
             f"Measured on {machine()}, `LP_NUM_THREADS` {os.environ.get('LP_NUM_THREADS', 'unset')}"
             f" (the renderer's threads); the 1-minute load average was {load[0]:.2f} before "
             f"the run and {load[1]:.2f} at its end. "
             f"Trials: seeds {'0' if args.seeds == 1 else f'0-{args.seeds - 1}'} of "
             "`sims/default.yaml` at "
             f"{', '.join(args.focals.split(','))} mm, static and fixating, once at each "
             "level. Each record's `timing_s` splits its wall time into parts "
             "that add up to it; the table gives each part's median.", "",
             "The columns (`activeeye_drake/fidelity/levels.py`): the rendered level as published "
             "(VTK, the plant's dynamics); with Drake's GL engine (`{sensor: {renderer: gl}}`); "
             "on ideal motion (`{motion: ideal}`: the arm, head and lenses posed from event to "
             "event, each capture rendered at the instant the runner poses the rig); both; "
             "with its edge windows sampled once a pixel along the pixel axis nearest their "
             "edge (`{sensor: {window_along_edge_oversampling: 1}}`, more where the edge is "
             "tilted, six times across it); those windows with the GL engine on ideal "
             "motion; the projected level; the kinematic level "
             "(projected on ideal motion). The six rendered columns take turns trial by "
             "trial, the first in turn changing with the seed.", "",
             "| median per trial | " + " | ".join(LEVELS) + " |",
             "|---|" + "---|" * len(LEVELS)]
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
    lines += ["", "Rendered (VTK, dynamic) against each on the same trials (the median of the "
              "per-trial ratios of wall time, and their range):", ""]
    lines += [f"- {level}: **{np.median(r):.1f}x** ({min(r):.1f}-{max(r):.1f}x)"
              + ("" if level not in RENDERED_LEVELS
                 else f"; {levels[level]['converged']} of {levels[level]['trials']} converged "
                      f"where the default converged {default_converged}")
              for level, r in ratios.items()]
    lines += ["", "On ideal motion *physics* is the ideal arm's and head's motion "
              "(the flange IK of each command, the contact check along a move), the event "
              "runner and the framework; its *setup* is small where a seed's start IK was "
              "solved for an earlier cell in the same process (several cells share each seed "
              "here, as the cells of a campaign do).", "",
              "## The limits, measured in the same run", "",
              "| one render through the QueryObject, ms | VTK | GL |", "|---|---|---|",
              "| 640 x 480 of this scene | {:.1f} | {:.1f} |".format(
                  limits["render_ms"]["vtk"], limits["render_ms"]["gl"]),
              "| 640 x 480 of background only (turned to the empty space above the rig) "
              "| {:.1f} | {:.1f} |".format(limits["background_ms"]["vtk"],
                                             limits["background_ms"]["gl"]),
              "| a 150 x 160 window on the target disk's corner | {:.2f} | {:.2f} |".format(
                  limits["window_ms"]["vtk"], limits["window_ms"]["gl"]),
              "| 4 x 4 at the image's centre (what a call costs whatever its pixels) "
              "| {:.2f} | {:.2f} |".format(limits["call_ms"]["vtk"], limits["call_ms"]["gl"]),
              "",
              f"- one simulated second of the rig holding still, cameras idle: "
              f"{limits['idle_s']:.3f} s of wall time ({limits['idle_collision_s']:.3f} s with "
              "the arm's and the room's collision geometry in the plant);",
              f"- the physics floor: one simulated second of the trial's plant, servos and "
              f"differential IK with every Python event pushed out of reach: "
              f"{limits['floor_s']:.4f} s. The levels on dynamic motion run it; a rendered "
              f"trial's wall time is {np.median(ceilings):.1f}x the floor over its simulated "
              "time (median), which bounds how much faster than rendered any level on this "
              "plant can be; ideal motion does not run it.", "",
              "## What a render call costs", ""]
    lines += _render_cost_lines(costs)
    lines += ["## Where the time goes, and why", "",
              "- A frame renders only the rectangles that hold the two disks, and the fine "
              "windows are thin strips along the edges the tracker fits "
              "(`sensor.render_region: tracked`); `render_region: full` renders every pixel.",
              "- Of a rendered trial's render time, the fine edge windows take {:.2f} s in {:.0f} "
              "calls of {:.1f} k pixels each and the tracked rectangles {:.2f} s in {:.0f} calls "
              "(medians): a window renders `sensor.window_oversampling` squared pixels for each "
              "of the sensor's.".format(
                  windows["render_s"], windows["render_calls"],
                  windows["pixels_rendered"] / max(windows["render_calls"], 1.0) / 1e3,
                  regions["render_s"], regions["render_calls"]),
              "- Sampled once a pixel along their edges "
              "(`sensor.window_along_edge_oversampling: 1`), the edge windows take {:.2f} s "
              "in {:.0f} calls of {:.1f} k pixels each. What it does to the accuracy: [the "
              "paper's campaign so rendered](window_along_edge_report/report.md), against the "
              "default cell by cell.".format(
                  along["render_s"], along["render_calls"],
                  along["pixels_rendered"] / max(along["render_calls"], 1.0) / 1e3),
              "- With the GL engine on ideal motion as well, a trial is {:.1f}x faster than "
              "the default (median, on the same trials), its tracked rectangles now the "
              "larger part of its render ({:.2f} s of {:.2f} s). What it does to the "
              "accuracy: [the paper's campaign so rendered](gl_ideal_along_edge_report/"
              "report.md), against the default cell by cell.".format(
                  np.median(ratios[GL_IDEAL_ALONG_EDGE]),
                  levels[GL_IDEAL_ALONG_EDGE]["by_kind"]["region"]["render_s"],
                  levels[GL_IDEAL_ALONG_EDGE]["parts"]["render"]),
              "- The tracked rectangles hold {:.2f} M pixels of the disks' boxes a trial and "
              "render {:.2f} M (medians, rendered): each is grown to hold the principal "
              "point, since Drake's CameraInfo refuses one outside the image it describes "
              "(and two are merged where that renders fewer pixels, counting a call's fixed "
              "cost). A rectangle rendered by a camera turned towards its box, as the fine "
              "windows are, would hold the box alone, but at one sample a pixel its pixels "
              "would be resampled, not rendered.".format(
                  levels["rendered"]["region_box_pixels_m"],
                  regions["pixels_rendered"] / 1e6),
              "- The plant steps at 5 ms without collision geometry: no contact queries and "
              "no renderer pose updates at each step.",
              "- Frames, observations and pseudo-images are frozen values shared on copy "
              "(`values.SharedOnCopy`): pydrake deep-copies a Python value whenever Drake "
              "copies a state or an output.",
              "- No Python runs at the physics rate: the lens motor updates at 50 Hz, the "
              "trackers once a capture on the physics step's grid, and the supervisor stops "
              "the simulator itself when the trial ends.",
              "- The contact check queries a SceneGraph of the disks' twins alone: a query on "
              "the rig's SceneGraph also poses every visual in the renderer.",
              "- Ideal motion (`activeeye_drake/fidelity/kinematic.py`) steps nothing: it runs the "
              "systems' updates only at the instants where one of them has work (a capture, an "
              "observation, a tick that can act, a learning step), poses the arm and head "
              "along their profiles there, and checks contact at a move's ticks only where "
              "one distance query says the disks can meet.", "",
              "`python analysis/benchmarks/campaign_scaling.py` measures campaigns on 1 and 2 "
              "workers and on a Dask cluster, and `--limits` prints this page's limits alone."]
    return "\n".join(lines) + "\n"


def _render_cost_lines(costs: dict) -> list[str]:
    """The page's account of a render call's cost, from render_cost_by_geometry."""
    if not costs:
        return []
    first = next(iter(costs.values()))
    lines = [f"Seed 0 at 25 mm on ideal motion renders {first['calls']} times, "
             f"{first['pixels_m']:.2f} M pixels in all. Each of its calls (the same camera, "
             "size and pose) is made again where the trial ended, with the whole scene and "
             "then with the perception role taken from one more part of the scene at a "
             "time, down to the two disks (best of two runs each):", "",
             "| the trial's calls made again | " + " | ".join(
                 f"{e.upper()}: s / ns a pixel" for e in costs) + " |",
             "|---|" + "---|" * len(costs)]
    in_trial = " | ".join(f"{c['in_trial_s']:.2f} / {1e3 * c['in_trial_s'] / c['pixels_m']:.0f}"
                          for c in costs.values())
    lines.append(f"| in the trial itself | {in_trial} |")
    labels = [label for label, _ in first["steps"]]
    for i, label in enumerate(labels):
        shown = label if i < 2 else "and " + label
        cells = " | ".join(f"{c['steps'][i][1]:.2f} / {1e3 * c['steps'][i][1] / c['pixels_m']:.0f}"
                           for c in costs.values())
        lines.append(f"| {shown} | {cells} |")
    whole = {e: c["steps"][0][1] for e, c in costs.items()}
    disks = {e: c["steps"][-1][1] for e, c in costs.items()}
    lines += ["", "So a call costs what its pixels cost, and a pixel what the surfaces drawn "
              "at it cost: the fine windows look at the disks' edges, and past each the "
              "window shows the back wall, the floor or, beside the held disk, the arm's "
              "links, which the rasteriser shades (llvmpipe, Mesa's CPU rasteriser, does "
              "for both engines what a GPU would), where the bare disks leave background, "
              "which it only clears. Without the rest of the scene the same "
              "calls cost " + ", ".join(f"{disks[e]:.2f} s with {e.upper()} "
                                        f"({whole[e] / disks[e]:.1f}x less)" for e in costs)
              + ". The poses updated between calls are not what costs (the calls made again "
              "at one pose cost about what they cost in the trial), and GL's fixed cost a "
              "call is small (its background-only frame above); VTK's is not. Leaving "
              "geometry out would change what a window shows wherever it is seen, so the "
              "scene renders whole.", ""]
    return lines


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--focals", default="25,45")
    parser.add_argument("--limits", action="store_true", help="print the limits only")
    parser.add_argument("--page", type=Path, help="also write the speed page here")
    args = parser.parse_args()
    focals = [float(f) for f in args.focals.split(",")]
    load_start = os.getloadavg()[0]
    print(f"LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}; {machine()}")
    engines = ("vtk", "gl")
    limits = dict(render_ms={e: raw_render_ms(engine=e) for e in engines},
                  background_ms={e: raw_render_ms(look_up=True, engine=e) for e in engines},
                  window_ms={e: raw_render_ms(engine=e, size=(150, 160)) for e in engines},
                  call_ms={e: raw_render_ms(engine=e, size=(4, 4), at_centre=True)
                           for e in engines},
                  idle_s=idle_physics_s(False), idle_collision_s=idle_physics_s(True),
                  floor_s=physics_floor_s())
    for e in engines:
        print(f"{e}: raw 640x480 render of this scene: {limits['render_ms'][e]:.1f} ms; of "
              f"background only: {limits['background_ms'][e]:.1f} ms; a 150x160 window on "
              f"the target's corner: {limits['window_ms'][e]:.2f} ms")
    print(f"one simulated second, cameras idle: {limits['idle_s']:.3f} s wall, "
          f"{limits['idle_collision_s']:.3f} s with collision geometry")
    print(f"one simulated second of the trial's plant, servos and differential IK alone "
          f"(no Python events): {limits['floor_s']:.4f} s wall")
    if args.limits:
        return
    costs = {e: render_cost_by_geometry(e) for e in engines}
    for e, c in costs.items():
        print(f"{e}: seed 0's {c['calls']} calls, {c['pixels_m']:.2f} M px: in the trial "
              f"{c['in_trial_s']:.2f} s; made again: "
              + "; ".join(f"{label} {t:.2f} s" for label, t in c["steps"]))
    # The rendered levels take turns; the others run in turn, each
    # solving its own starts.
    records = run_levels({name: LEVEL_SCENARIOS[name] for name in RENDERED_LEVELS},
                         args.seeds, focals)
    for name in LEVELS[len(RENDERED_LEVELS):]:
        records.update(run_levels({name: LEVEL_SCENARIOS[name]}, args.seeds, focals))
    levels = {f: level_summary(r) for f, r in records.items()}
    for fidelity, summary in levels.items():
        print_level(fidelity, summary)
    rendered = {(r["seed"], r["focal_mm"], r["fixate"]): r["wall_time_s"]
                for r in records["rendered"]}
    ratios = {level: [rendered[(r["seed"], r["focal_mm"], r["fixate"])] / r["wall_time_s"]
                      for r in records[level]] for level in LEVELS[1:]}
    for level, r in ratios.items():
        print(f"rendered / {level} wall time on the same trials: median {np.median(r):.1f}x "
              f"(min {min(r):.1f}x, max {max(r):.1f}x)")
    # No projected trial can cost less than its share of the floor: the
    # largest ratio any projected level on this plant could reach.
    ceilings = [rendered[(r["seed"], r["focal_mm"], r["fixate"])] / (limits["floor_s"]
                                                                     * r["sim_time_s"])
                for r in records["projected"]]
    print(f"rendered wall time / the physics floor over the same simulated time: median "
          f"{np.median(ceilings):.1f}x (the ceiling of that ratio)")
    if args.page is not None:
        from activeeye_drake.analysis.pages import command_line
        args.page.write_text(speed_page(
            command_line("python analysis/benchmarks/trial_timing.py"), args, limits, levels,
            ratios, ceilings, (load_start, os.getloadavg()[0]), costs))
        print(f"wrote {args.page}")


if __name__ == "__main__":
    main()
