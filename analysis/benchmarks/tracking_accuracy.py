"""Corner-tracking accuracy and cost over random rendered views, and the
error model the projected fidelity level takes from it.

Each view draws a random arm pose, target pose, head aim and focal length
(25-45 mm; see tests/rig_helpers.random_tracking_view); each camera detects
the corners in a frame without fine windows, then tracks them in the next
frame, which integrates the windows around the corners finely, as in a
trial. Errors are against the ground-truth projection of the corner frames
(and, for the apparent size, of the face's vertices).

    python analysis/benchmarks/tracking_accuracy.py [--views 100] [--scenario_text YAML] \
        [--page docs/tracking.md]
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))

from activeeye_drake.rig.corner_tracking import observe_image, tracker_config_for  # noqa: E402
from activeeye_drake.rig_diagram import build_rig  # noqa: E402
from activeeye_drake.referee.ground_truth import frame_pixel  # noqa: E402
from activeeye_drake.scenario import load_scenario  # noqa: E402
from activeeye_drake.rig.scene import CAMERA_NAMES  # noqa: E402
from rig_helpers import random_tracking_view  # noqa: E402


def random_view_errors(rig, views: int, scenario_text: str):
    """The two corners' errors over ``views`` random views, printed; the
    page's table rows, the images not tracked, and the per-pair timings."""
    perception = rig.scenario.perception
    config = tracker_config_for(perception.min_area_px, perception.window_half_size_px)
    errors = {"target": [], "reference": []}
    size_errors = {"target": [], "reference": []}
    failures = []
    render_s, track_s, detect_s = [], [], []
    for view in range(views):
        context = rig.diagram.CreateDefaultContext()
        random_tracking_view(rig, context, np.random.default_rng(1000 + view))
        pair_render, pair_track, pair_detect = 0.0, 0.0, 0.0
        for camera in CAMERA_NAMES:
            system = rig.cameras[camera]
            camera_context = system.GetMyContextFromRoot(context)
            frame = system.render(camera_context, windows=())
            start = time.perf_counter()
            first = observe_image(frame.rgb, 0.0, frame.principal_point_px, config)
            pair_detect += time.perf_counter() - start
            start = time.perf_counter()
            frame = system.render(camera_context)
            pair_render += time.perf_counter() - start
            start = time.perf_counter()
            observation = observe_image(frame.rgb, 0.0, frame.principal_point_px, config, first)
            pair_track += time.perf_counter() - start
            if not observation.valid:
                failures.append((view, camera, observation.reason))
                continue
            errors["target"].append(observation.target_uv
                                    - frame_pixel(rig, context, camera, "target_corner"))
            errors["reference"].append(observation.reference_uv
                                       - frame_pixel(rig, context, camera, "reference_corner"))
            for name, disk, truth in (("target", observation.target, frame.truth.tracked[0]),
                                      ("reference", observation.reference,
                                       frame.truth.tracked[1])):
                if np.isfinite(disk.size_px):
                    true_size = np.sqrt(abs(_area(truth.face_px)))
                    size_errors[name].append(disk.size_px / true_size - 1.0)
        render_s.append(pair_render)
        track_s.append(pair_track)
        detect_s.append(pair_detect)
    print(f"{views} views x 2 cameras, focal length 25-45 mm, scenario {scenario_text}")
    rows, stats = [], {}
    for name, e in errors.items():
        e = np.array(e)
        rms, worst, mean = np.sqrt(np.mean(e ** 2, axis=0)), np.abs(e).max(axis=0), e.mean(axis=0)
        sigma = e.std(axis=0)
        sizes = np.array(size_errors[name])
        print(f"  {name:9s} corner, {len(e)} images: RMS u {rms[0]:.3f} v {rms[1]:.3f} px, "
              f"worst u {worst[0]:.3f} v {worst[1]:.3f} px, mean u {mean[0]:+.3f} "
              f"v {mean[1]:+.3f} px, sigma u {sigma[0]:.3f} v {sigma[1]:.3f} px; "
              f"apparent size ({len(sizes)} whole faces): mean {sizes.mean():+.4f}, "
              f"sigma {sizes.std():.4f} (relative)")
        stats[name] = dict(rms=rms, mean=mean, sigma=sigma)
        model = getattr(perception.error_model, name)
        rows.append(f"| {name} | {len(e)} | {rms[0]:.3f} / {rms[1]:.3f} | {worst[0]:.3f} / "
                    f"{worst[1]:.3f} | {mean[0]:+.3f} / {mean[1]:+.3f} | {sigma[0]:.3f} / "
                    f"{sigma[1]:.3f} | {sizes.std():.4f} | {model.bias_px[0]:+.3f} / "
                    f"{model.bias_px[1]:+.3f}, {model.sigma_px[0]:.3f} / {model.sigma_px[1]:.3f}, "
                    f"{model.size_sigma_fraction:.4f} |")
    print(f"  not tracked: {len(failures)} {failures[:5]}")
    return rows, failures, render_s, track_s, detect_s, stats


# How finely the edge windows integrate, against the default (6 x 6 samples
# a pixel): finer on both axes, and once a pixel along their edges.
WINDOW_SAMPLINGS = {
    "10 x 10": "{sensor: {window_oversampling: 10, window_along_edge_oversampling: 10}}",
    "12 x 12": "{sensor: {window_oversampling: 12, window_along_edge_oversampling: 12}}",
    "6 across, 1 along the edge": "{sensor: {window_along_edge_oversampling: 1}}",
}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--views", type=int, default=100)
    parser.add_argument("--scenario_text", default="{sensor: {oversampling: 1}}")
    parser.add_argument("--page", type=Path, help="also write the tracking page here")
    parser.add_argument("--in_trials", type=int, default=0, metavar="SEEDS",
                        help="also measure the errors in rendered trials' own looks: seeds "
                             "0..SEEDS-1 of sims/default.yaml at 25 and 45 mm, static")
    parser.add_argument("--correlation", action="store_true",
                        help="instead: how alike the reference corner's errors are in two "
                             "views with the arm moved about a millimetre between them")
    args = parser.parse_args()
    rig = build_rig(load_scenario(scenario_text=args.scenario_text))
    if args.correlation:
        return error_correlation(rig, args.views)
    rows, failures, render_s, track_s, detect_s, stats = random_view_errors(
        rig, args.views, args.scenario_text)
    # The same views with the edge windows integrated otherwise.
    samplings = [("6 x 6 (the default)", stats, failures, render_s)]
    for label, text in WINDOW_SAMPLINGS.items():
        _, other_failures, other_render_s, _, _, other = random_view_errors(
            build_rig(load_scenario(None, args.scenario_text, text)), args.views,
            f"{args.scenario_text} + {text}")
        samplings.append((label, other, other_failures, other_render_s))
    in_trials = errors_in_trials(args.in_trials) if args.in_trials else []
    # The same views, and the trials' looks, with Drake's GL engine.
    gl_text = f"{args.scenario_text} + {{sensor: {{renderer: gl}}}}"
    gl_rows, gl_failures, gl_render_s, _, _, gl_stats = random_view_errors(
        build_rig(load_scenario(None, args.scenario_text, "{sensor: {renderer: gl}}")),
        args.views, gl_text)
    gl_in_trials = errors_in_trials(args.in_trials, "gl") if args.in_trials else []
    if args.page is not None:
        from activeeye_drake.analysis.pages import command_line, written_by
        lines = ["# Corner tracking", "",
                 written_by(command_line("python analysis/benchmarks/tracking_accuracy.py")), "",
                 f"{args.views} random views (arm pose, target pose, head aim, focal length "
                 "25-45 mm) x 2 cameras. Each camera detects the corners in a frame without fine "
                 "windows, then tracks them in the next frame, which integrates the windows "
                 "along the tracked edges finely, as in a trial. Errors are the tracked corner "
                 "minus the ground-truth projection of the corner frame, in px; the apparent "
                 "size (what the zoom factor k comes from) against the true face's. The last "
                 "column is the error model the projected level draws from "
                 "(`perception.error_model`: bias, sigma, relative size sigma), to be compared "
                 "with the measured mean, sigma and size sigma.", "",
                 "| corner | images | RMS u / v | worst u / v | mean u / v | sigma u / v | "
                 "size sigma (relative) | error model: bias, sigma, size sigma |",
                 "|---|---|---|---|---|---|---|---|", *rows, "",
                 f"Not tracked: {len(failures)} of {2 * args.views} images"
                 + (f" ({', '.join(sorted({r for _, _, r in failures}))})" if failures else "")
                 + ".", "",
                 f"Per stereo pair (medians): rendering the tracked regions and the edge "
                 f"windows {1e3 * np.median(render_s):.1f} ms, tracking in the windows "
                 f"{1e3 * np.median(track_s):.1f} ms, a full-image detection "
                 f"{1e3 * np.median(detect_s):.1f} ms.", "",
                 "## How finely the edge windows integrate", "",
                 "The same views with the edge windows sampled otherwise: finer on both axes "
                 "(`sensor.window_oversampling`, with `window_along_edge_oversampling` as "
                 "large), and once a pixel along the pixel axis nearest each window's edge "
                 "(more where the edge is tilted from it) and six times across it "
                 "(`window_along_edge_oversampling: 1`). Where the errors still fall as the "
                 "windows grow finer, part of them is the sampling's, not the tracker's.", "",
                 "| window samples a pixel | corner | RMS u / v | mean u / v | sigma u / v "
                 "| not tracked | render per stereo pair |", "|---|---|---|---|---|---|---|",
                 *(f"| {label} | {name} | {c['rms'][0]:.3f} / {c['rms'][1]:.3f} | "
                   f"{c['mean'][0]:+.3f} / {c['mean'][1]:+.3f} | {c['sigma'][0]:.3f} / "
                   f"{c['sigma'][1]:.3f} | {len(lost)} | {1e3 * np.median(times):.0f} ms |"
                   for label, corners, lost, times in samplings
                   for name, c in corners.items())]
        lines += engine_comparison(stats, failures, render_s, gl_stats, gl_failures,
                                   gl_render_s)
        if in_trials:
            lines += ["", "## In the trials' own looks", "",
                      f"Seeds 0-{args.in_trials - 1} of `sims/default.yaml`, rendered, static "
                      "head, at each final focal length: every look's tracked corners against "
                      "the ground truth of the frame they were measured in. *Near* looks are "
                      "those whose two corners lie within 5 px of each other in both axes, "
                      "where the servo ends. The servo drives the corners' difference to zero, "
                      "so what its error comes from is the spread of the difference T - F: "
                      "the columns give it beside what independent errors of the two corners "
                      "would give and the correlation of the two corners' errors (pooled over "
                      "the seeds' looks, so a trial's own bias counts).", "",
                      "| focal length | looks | sigma u / v, target | sigma u / v, reference | "
                      "correlation of T and F u / v | sigma of T - F u / v | independent u / v "
                      "| the error model's T - F u / v |", "|---|---|---|---|---|---|---|---|",
                      *in_trials, "",
                      "The error model's column is the spread of T - F the projected level "
                      "draws (its two corners' sigmas, independent), from the random views "
                      "above.", "",
                      "The same trials with Drake's GL engine (`{sensor: {renderer: gl}}`; "
                      "their looks fall where that trial's servo put them, so the looks "
                      "differ):", "",
                      "| focal length | looks | sigma u / v, target | sigma u / v, reference | "
                      "correlation of T and F u / v | sigma of T - F u / v | independent u / v "
                      "| the error model's T - F u / v |", "|---|---|---|---|---|---|---|---|",
                      *gl_in_trials]
        args.page.write_text("\n".join(lines) + "\n")
        print(f"wrote {args.page}")
    print(f"  per stereo pair: render (tracked regions + edge windows) "
          f"{1e3 * np.median(render_s):.1f} ms, track in windows "
          f"{1e3 * np.median(track_s):.1f} ms, full-image detection "
          f"{1e3 * np.median(detect_s):.1f} ms (medians)")


def engine_comparison(vtk: dict, vtk_lost: list, vtk_render_s: list, gl: dict, gl_lost: list,
                      gl_render_s: list) -> list[str]:
    """The page's section on the GL engine: both engines' errors on the same
    views, and the ratio of each RMS to VTK's."""
    lines = ["", "## With Drake's GL engine", "",
             "The same views rendered by `RenderEngineGl` (`{sensor: {renderer: gl}}`, on a "
             "virtual X display) instead of `RenderEngineVtk`, the same lights and colours. "
             "The last column is GL's RMS over VTK's.", "",
             "| corner | engine | RMS u / v | mean u / v | sigma u / v | not tracked | render "
             "per stereo pair | RMS, GL / VTK u / v |", "|---|---|---|---|---|---|---|---|"]
    worst = 0.0
    for name in vtk:
        ratio = gl[name]["rms"] / vtk[name]["rms"]
        worst = max(worst, float(np.abs(ratio - 1.0).max()))
        for engine, c, lost, times in (("vtk", vtk[name], vtk_lost, vtk_render_s),
                                       ("gl", gl[name], gl_lost, gl_render_s)):
            last = f"{ratio[0]:.2f} / {ratio[1]:.2f}" if engine == "gl" else ""
            lines.append(f"| {name} | {engine} | {c['rms'][0]:.3f} / {c['rms'][1]:.3f} | "
                         f"{c['mean'][0]:+.3f} / {c['mean'][1]:+.3f} | {c['sigma'][0]:.3f} / "
                         f"{c['sigma'][1]:.3f} | {len(lost)} | {1e3 * np.median(times):.0f} ms "
                         f"| {last} |")
    verdict = ("within 10 % of VTK's on every axis of both corners" if worst <= 0.10 else
               f"up to {100 * worst:.0f} % from VTK's (more than 10 %)")
    print(f"  GL against VTK: the RMS corner errors are {verdict}")
    lines += ["", f"The GL engine's corner errors are {verdict}. The two engines put every "
              "point where the intrinsics say (`tests/test_pixel_convention.py` runs with "
              "both) and shade faces alike; they differ along silhouettes, where a pixel's "
              "centre falls on one side of an edge or the other, and a window integrates "
              "36 such samples a pixel, so what reaches the tracker differs by a fraction of "
              "a grey level along the edge."]
    return lines


def errors_in_trials(seeds: int, engine: str = "vtk") -> list[str]:
    """The tracked corners' errors in rendered trials' own looks (sampled
    between simulator advances: a look is the two trackers' observations of
    the frames each camera holds, both taken at one time), printed and as the
    tracking page's table rows."""
    from activeeye_drake.rig.resources import scenario_path
    from activeeye_drake.trial import build_trial, run_trial
    rows = []
    for focal in (25.0, 45.0):
        scenario = load_scenario(scenario_path("default.yaml"),
                                 f"{{servo: {{final_focal_length_mm: {focal}, fixate: false}}, "
                                 f"sensor: {{renderer: {engine}}}}}")
        trial = build_trial(scenario)
        looks = {}  # (seed, camera, time) -> (target error, reference error, T - F true)

        def record_looks(trial, context, seed: int) -> None:
            for camera in CAMERA_NAMES:
                tracker, system = trial.rig.trackers[camera], trial.rig.cameras[camera]
                observation = tracker.GetOutputPort("observation").Eval(
                    tracker.GetMyContextFromRoot(context))
                frame = system.GetOutputPort("frame").Eval(system.GetMyContextFromRoot(context))
                if not (observation.valid and observation.time_s == frame.time_s):
                    continue
                target, reference = frame.truth.tracked
                looks[(seed, camera, frame.time_s)] = (
                    observation.target_uv - target.corner_px,
                    observation.reference_uv - reference.corner_px,
                    target.corner_px - reference.corner_px)

        for seed in range(seeds):
            run_trial(trial, seed, during=lambda trial, context, seed=seed: record_looks(
                trial, context, seed))
        e = np.array(list(looks.values()))  # (looks, 3, 2)
        near = np.all(np.abs(e[:, 2]) < 5.0, axis=1)
        model = scenario.perception.error_model
        model_spread = np.hypot(model.target.sigma_px, model.reference.sigma_px)
        for which, chosen in (("all", np.ones(len(e), bool)), ("near", near)):
            t, f = e[chosen, 0], e[chosen, 1]
            rho = [np.corrcoef(t[:, i], f[:, i])[0, 1] for i in (0, 1)]
            spread, independent = (t - f).std(axis=0), np.sqrt(t.var(axis=0) + f.var(axis=0))
            sigma_t, sigma_f = t.std(axis=0), f.std(axis=0)
            print(f"  in trials ({engine}), {focal:.0f} mm, {which} looks ({len(t)}): sigma target u "
                  f"{sigma_t[0]:.3f} v {sigma_t[1]:.3f}, reference u {sigma_f[0]:.3f} v "
                  f"{sigma_f[1]:.3f} px; correlation u {rho[0]:+.2f} v {rho[1]:+.2f}; sigma of "
                  f"T - F u {spread[0]:.3f} v {spread[1]:.3f} px (independent "
                  f"{independent[0]:.3f} / {independent[1]:.3f}, the error model "
                  f"{model_spread[0]:.3f} / {model_spread[1]:.3f})")
            rows.append(f"| {focal:.0f} mm | {which} ({len(t)}) | {sigma_t[0]:.3f} / "
                        f"{sigma_t[1]:.3f} | {sigma_f[0]:.3f} / {sigma_f[1]:.3f} | "
                        f"{rho[0]:+.2f} / {rho[1]:+.2f} | {spread[0]:.3f} / {spread[1]:.3f} | "
                        f"{independent[0]:.3f} / {independent[1]:.3f} | {model_spread[0]:.3f} / "
                        f"{model_spread[1]:.3f} |")
    return rows


def error_correlation(rig, views: int) -> None:
    """The reference corner's tracking error in a view and again after the
    arm's first joint turns by 1.5 mrad (the corner moves about 1 mm, a
    servo step near the target): the correlation of the two errors per axis
    over the views and cameras, and the spread of their difference against
    what independent errors would give (sqrt 2 times the spread)."""
    from rig_helpers import set_arm
    perception = rig.scenario.perception
    config = tracker_config_for(perception.min_area_px, perception.window_half_size_px)
    pairs = []
    stereo = {"target": [], "reference": []}  # (left error, right error) in one view
    for view in range(views):
        context = rig.diagram.CreateDefaultContext()
        random_tracking_view(rig, context, np.random.default_rng(2000 + view))
        q = rig.plant.GetPositions(rig.plant.GetMyContextFromRoot(context), rig.models.arm)
        errors = []
        for dq in (0.0, 0.0015):
            set_arm(rig, context, q + np.array([dq, 0, 0, 0, 0, 0, 0]))
            per_camera, per_camera_target = [], []
            for camera in CAMERA_NAMES:
                system = rig.cameras[camera]
                camera_context = system.GetMyContextFromRoot(context)
                frame = system.render(camera_context, windows=())
                first = observe_image(frame.rgb, 0.0, frame.principal_point_px, config)
                frame = system.render(camera_context)
                observation = observe_image(frame.rgb, 0.0, frame.principal_point_px, config,
                                            first)
                per_camera.append(observation.reference_uv - frame_pixel(
                    rig, context, camera, "reference_corner") if observation.reference.found
                    else np.full(2, np.nan))
                per_camera_target.append(observation.target_uv - frame_pixel(
                    rig, context, camera, "target_corner") if observation.target.found
                    else np.full(2, np.nan))
            errors.append(per_camera)
            if dq == 0.0:
                stereo["reference"].append(per_camera)
                stereo["target"].append(per_camera_target)
        pairs += [(a, b) for a, b in zip(*errors)]
    a = np.array([p[0] for p in pairs])
    b = np.array([p[1] for p in pairs])
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    a, b = a[ok], b[ok]
    print(f"{views} views x 2 cameras ({len(a)} pairs tracked), the arm's first joint "
          f"turned 1.5 mrad between the two looks")
    for axis, name in enumerate("uv"):
        r = np.corrcoef(a[:, axis], b[:, axis])[0, 1]
        print(f"  reference corner {name}: correlation of the two errors {r:.2f}; spread of "
              f"their difference {np.std(a[:, axis] - b[:, axis]):.3f} px against "
              f"{np.sqrt(2) * np.std(a[:, axis]):.3f} px for independent errors")
    for name, e in stereo.items():
        e = np.array(e)  # (views, camera, axis)
        e = e[np.all(np.isfinite(e), axis=(1, 2))]
        r = [np.corrcoef(e[:, 0, axis], e[:, 1, axis])[0, 1] for axis in (0, 1)]
        print(f"  {name} corner, left against right camera in the same view "
              f"({len(e)} views): correlation u {r[0]:.2f}, v {r[1]:.2f}")


def _area(polygon) -> float:
    x, y = np.asarray(polygon, float).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


if __name__ == "__main__":
    main()
