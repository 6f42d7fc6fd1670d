"""The one-pixel bounds the paper calculated, and what in a rig can make its
vertical bound smaller than its horizontal one, as the paper's were ("the
calculated values show the opposite" of its measured vertical-above-horizontal).

The paper's bound (``referee.paper.one_pixel_error_mm``) spans one pixel at
the target's depth: Z w / f horizontally, Z h / f vertically and Z^2 w / (f B)
in depth, for pixels w wide and h tall. Three things could set vertical below
horizontal, and each is computed here:

* the pixels: a 4:3 sensor read into a square grid (a 1/2-inch CCD as
  512 x 512, the frame grabbers of the paper's time) has pixels shorter than
  they are wide, h / w = 0.75 (``sensor.pixel_height_mm``);
* the baseline's orientation and the head's geometry: the two verged,
  tilted cameras of the rig, a pixel of error in their images triangulated
  (OpenCV) into the robot's axes, with the head level with the target, as
  the rig stands, and higher.

    python -m activeeye_drake.analysis.paper_bounds --out docs/paper_bounds.md \\
        [--campaigns docs/paper_bounds]

``--campaigns``: a directory of two campaigns of the paper's lab at the same
seeds, ``square`` and ``grabbed`` (512 x 512 pixels, 12.5 x 9.375 um); the
page then compares their measured errors with each camera's own bounds.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.formatting import page_text
from activeeye_drake.analysis.pages import command_line, records_provenance, written_by
from activeeye_drake.referee.paper import BASELINE_MM, DEPTH_MM, one_pixel_error_mm
from activeeye_drake.rig.optics import intrinsics_matrix, pan_tilt_towards
from activeeye_drake.servo_math import triangulate

FOCALS_MM = (25.0, 35.0, 45.0)
# (name, scenario text): the project's square pixels, and a 1/2-inch CCD
# (6.4 x 4.8 mm) read as 512 x 512.
PIXELS = (("square, 640 x 480, 10 x 10 um", "{}"),
          ("grabbed, 512 x 512, 12.5 x 9.375 um",
           "{sensor: {width_px: 512, height_px: 512, pixel_pitch_mm: 0.0125, "
           "pixel_height_mm: 0.009375}}"))
# How high the head's tilt axes stand above the target corner, m: level with
# it, as the rig stands (sims/default.yaml), and higher.
HEAD_HEIGHTS_M = (0.0, None, 0.8)
AXES = ("X (depth)", "Y (horizontal)", "Z (vertical)")


def stereo_one_pixel_error_mm(cameras: list[tuple[np.ndarray, np.ndarray]],
                              p_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far the point triangulated from two cameras' images of ``p_W``
    moves, per world axis, mm, when its image coordinates are off by a pixel:
    (one coordinate at a time, the worst of u_l, v_l, u_r, v_r either way;
    all four at once, the worst of the 16 sign combinations). ``cameras``:
    (K, X_WC) of the left and the right camera (X_WC 4 x 4, +z the optical
    axis)."""
    projections, uv = [], []
    for K, X_WC in cameras:
        R_CW = X_WC[:3, :3].T
        P = K @ np.hstack([R_CW, (-R_CW @ X_WC[:3, 3]).reshape(3, 1)])
        projections.append(P)
        h = P @ np.append(p_W, 1.0)
        uv.append(h[:2] / h[2])
    uv = np.concatenate(uv)
    exact = triangulate(*projections, uv[:2], uv[2:])

    def moved(delta: np.ndarray) -> np.ndarray:
        seen = uv + delta
        return np.abs(triangulate(*projections, seen[:2], seen[2:]) - exact) * 1000.0

    one = np.max([moved(sign * np.eye(4)[i]) for i in range(4) for sign in (1, -1)], axis=0)
    every = np.max([moved(np.array(signs, float))
                    for signs in itertools.product((1, -1), repeat=4)], axis=0)
    return one, every


def head_cameras(scenario, p_W: np.ndarray, focal_mm: float) -> list[tuple[np.ndarray,
                                                                            np.ndarray]]:
    """(K, X_WC) of the rig's two cameras, each pan-tilt unit turned to look
    at ``p_W`` (the plant's own kinematics, models/pan_tilt_unit.sdf), at
    this focal length on the scenario's sensor."""
    from pydrake.multibody.plant import MultibodyPlant

    from activeeye_drake.rig.scene import (CAMERA_NAMES, TILT_AXIS_HEIGHT_M, X_H_pan_tilt_base,
                                           X_W_head_mount, add_rig_models)
    plant = MultibodyPlant(0.0)
    models = add_rig_models(plant, scenario)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    sensor = scenario.sensor
    K = intrinsics_matrix(focal_mm, sensor.pixel_pitch_mm, sensor.width_px, sensor.height_px,
                          sensor.pixel_height_mm)
    out = []
    for camera in CAMERA_NAMES:
        unit = models.pan_tilt[camera]
        X_WU = X_W_head_mount(scenario) @ X_H_pan_tilt_base(camera, scenario.head.baseline_m)
        pan, tilt = pan_tilt_towards(X_WU.inverse() @ p_W, TILT_AXIS_HEIGHT_M)
        plant.GetJointByName("pan", unit).set_angle(context, pan)
        plant.GetJointByName("tilt", unit).set_angle(context, tilt)
        X_WC = plant.GetFrameByName("camera_optical", unit).CalcPoseInWorld(context)
        out.append((K, X_WC.GetAsMatrix4()))
    return out


def far_point_W(scenario) -> np.ndarray:
    """The paper's far target: DEPTH_MM in front of the cameras' baseline,
    midway between them, at the target corner's height."""
    head = np.asarray(scenario.head.position_W_m, float)
    # The target corner: the top of the 94 mm face (models/target_disk.sdf).
    corner_z = scenario.target_disk_pose.xyz_m[2] + 0.047
    # The head faces -x, towards the robot.
    return np.array([head[0] - DEPTH_MM / 1000.0, head[1], corner_z])


def geometry_rows() -> list[tuple[str, str, float, str, np.ndarray]]:
    """(pixels, head, tilt deg, reading, bound mm) at 25 mm: the paper's
    formula and the rig's triangulated bounds."""
    from activeeye_drake.rig.scene import TILT_AXIS_HEIGHT_M
    from activeeye_drake.scenario import load_scenario
    rows = []
    for name, text in PIXELS:
        scenario = load_scenario(scenario_text=text)
        width, height = scenario.sensor.pixel_size_mm()
        rows.append((name, "-", float("nan"), "the paper's formula",
                     one_pixel_error_mm(25.0, width, pixel_height_mm=height)))
        p_W = far_point_W(scenario)
        for rise in HEAD_HEIGHTS_M:
            head = np.array(scenario.head.position_W_m, float)
            if rise is not None:
                head[2] = p_W[2] + rise - TILT_AXIS_HEIGHT_M
            cameras = head_cameras(_with_head_at(text, head), p_W, 25.0)
            centre = np.mean([X[:3, 3] for _, X in cameras], axis=0)
            tilt = float(np.degrees(np.arctan2(centre[2] - p_W[2], centre[0] - p_W[0])))
            one, every = stereo_one_pixel_error_mm(cameras, p_W)
            above = float(centre[2] - p_W[2])
            where = (f"as the rig stands, {above:.2f} m above the corner" if rise is None
                     else "level with the corner" if rise == 0 else
                     f"{above:.2f} m above the corner")
            rows.append((name, where, tilt, "triangulated, one coordinate 1 px off", one))
            rows.append((name, where, tilt, "triangulated, all four 1 px off", every))
    return rows


def _with_head_at(text: str, head_W_m: np.ndarray):
    from activeeye_drake.scenario import load_scenario
    scenario = load_scenario(scenario_text=text)
    scenario.head.position_W_m = [float(x) for x in head_W_m]
    return scenario


def bounds_figure(path: Path, measured: dict | None = None) -> None:
    """Each axis's one-pixel bound against the focal length, for both
    pixels (the paper's formula), with the measured RMS of each camera's
    campaign where given (``measured``: pixels name -> {(head, focal): RMS})."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from activeeye_drake.scenario import load_scenario
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=False)
    colours = ("tab:blue", "tab:orange")
    for (name, text), colour in zip(PIXELS, colours):
        width, height = load_scenario(scenario_text=text).sensor.pixel_size_mm()
        bounds = np.array([one_pixel_error_mm(f, width, pixel_height_mm=height)
                           for f in FOCALS_MM])
        for i, ax in enumerate(axes):
            ax.plot(FOCALS_MM, bounds[:, i], "--", color=colour, marker="_", markersize=18,
                    label=f"1 px bound, {name.split(',')[0]} pixels")
            for head, marker in (("static", "o"), ("fixating", "s")):
                rms = [(measured or {}).get(name, {}).get((head, f)) for f in FOCALS_MM]
                if any(r is not None for r in rms):
                    ax.plot(FOCALS_MM, [np.nan if r is None else r[i] for r in rms], marker,
                            color=colour, ls="-", alpha=0.7,
                            label=f"RMS, {name.split(',')[0]}, {head} head")
    for i, ax in enumerate(axes):
        ax.set_title(AXES[i])
        ax.set_xlabel("focal length (mm)")
        ax.set_ylabel("mm")
        ax.set_xticks(FOCALS_MM)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("The one-pixel bounds of the paper's formula, square and grabbed pixels"
                 + (", and the lab's measured RMS (kinematic)" if measured else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _mm3(v: np.ndarray) -> str:
    return " / ".join(f"{x:.3f}" for x in v)


def campaign_rows(directory: Path) -> tuple[list[dict], dict]:
    """The records of a campaign of the lab and its RMS by (head, focal)."""
    from activeeye_drake.campaigns.results import RESULTS_FILE, read_results
    records = read_results(Path(directory) / RESULTS_FILE)
    rms = {}
    for head in ("static", "fixating"):
        for focal in FOCALS_MM:
            e = np.array([r["error_mm"] for r in records if r["converged"]
                          and r["head"] == head and float(r["focal_mm"]) == focal], float)
            if len(e):
                rms[(head, focal)] = np.sqrt(np.mean(e ** 2, axis=0))
    return records, rms


def page(command: str, figure: str, campaigns: Path | None) -> tuple[str, dict | None]:
    """The page's text, and the measured RMS it quotes (for the figure)."""
    from activeeye_drake.analysis.paper_findings import TEST_NAMED, short_verdict, verdicts
    from activeeye_drake.analysis.statistics import campaign_statistics
    from activeeye_drake.scenario import load_scenario
    lines = ["# The paper's calculated bounds: why its vertical bound is below its horizontal "
             "one", "", written_by(command), "",
             "The paper computes the error one pixel causes \"from the specification of the "
             f"camera\", with a baseline of {BASELINE_MM:g} mm and the target {DEPTH_MM:g} mm "
             "from it, and shows it in its Figs. 3 and 4; of those values its text says only "
             "that the calculated vertical bound is below the horizontal one (\"though the "
             "calculated values show the opposite\" of its measured errors, vertical above "
             "horizontal). The figures' values are not in the copy of the paper this project "
             "holds, so they are not compared here number by number: what is compared is "
             "that ordering, against each thing in a rig that could give it.", "",
             "## The paper's formula and the pixels", "",
             "The bound spans one pixel at the target's depth Z: Z w / f horizontally, Z h / f "
             "vertically, Z² w / (f B) in depth (the disparity is horizontal), for pixels w "
             "wide and h tall. With square pixels (this project's default camera, "
             "`sensor.pixel_pitch_mm` 0.010) the vertical and horizontal bounds are equal. The "
             "paper's eq. (3) keeps the two apart (α_u, α_v, the inverse horizontal and "
             "vertical pixel sizes): cameras of its time were read by frame grabbers into "
             "their own grid, and a 1/2-inch CCD (6.4 x 4.8 mm) read as 512 x 512 has pixels "
             "12.5 µm wide and 9.375 µm tall, h / w = 0.75. The scenario option "
             "`sensor: {width_px: 512, height_px: 512, pixel_pitch_mm: 0.0125, "
             "pixel_height_mm: 0.009375}` is that camera; the renderer, the projected "
             "observations and the bound take it (tests/test_pixel_convention.py renders "
             "it).", "",
             "| focal | pixels | X bound | Y bound | Z bound | Z / Y |", "|---|---|---|---|---|---|"]
    for focal in FOCALS_MM:
        for name, text in PIXELS:
            width, height = load_scenario(scenario_text=text).sensor.pixel_size_mm()
            b = one_pixel_error_mm(focal, width, pixel_height_mm=height)
            lines.append(f"| {focal:g} mm | {name} | {b[0]:.3f} | {b[1]:.3f} | {b[2]:.3f} | "
                         f"{b[2] / b[1]:.2f} |")
    lines += ["", "## The head's geometry and the baseline's orientation", "",
              "The formula treats each axis on its own. Through the rig's own head (two "
              "pan-tilt units 0.94 m apart along the robot's Y, the paper's orientation, each "
              "verged on the far target, models/pan_tilt_unit.sdf), a pixel of error in the "
              "images moves the triangulated point (OpenCV) along the robot's axes by the "
              "amounts below, at 25 mm: one image coordinate one pixel off (the worst of "
              "u and v of either camera, either way), or all four at once (the worst of the 16 "
              "sign combinations). Three heads: level with the target corner, as the rig "
              "stands (sims/default.yaml), and higher; the cameras' tilt is the angle they "
              "look down at the corner.", "",
              "| pixels | head | cameras' tilt | reading | X | Y | Z | Z / Y |",
              "|---|---|---|---|---|---|---|---|"]
    for name, where, tilt, reading, b in geometry_rows():
        tilt_text = "-" if not np.isfinite(tilt) else f"{tilt:.1f} deg"
        lines.append(f"| {name} | {where} | {tilt_text} | {reading} | {b[0]:.3f} | "
                     f"{b[1]:.3f} | {b[2]:.3f} | {b[2] / b[1]:.2f} |")
    lines += ["", "Through a level head the verged cameras make the vertical bound a few per "
              "cent below the horizontal (the horizontal error grows as 1 / cos of the half "
              "vergence angle); a head that looks down at the target mixes the depth error, "
              "the largest, into the vertical, which then exceeds the horizontal when the "
              "coordinates err together. So square pixels cannot give the paper's ordering by "
              "more than a few per cent, and the head's height works against it. The paper's "
              "text describes its calculation as this page's formula (the camera's "
              "specification, a baseline, a depth, each axis on its own), and there pixels "
              "shorter than they are wide give the ordering at once, by their aspect: 0.75 for "
              "a 1/2-inch CCD read as 512 x 512. Its baseline lies along Y, as here. The likely "
              "reason is the camera's pixels; the paper does not give its camera's pixel "
              "sizes, so the grabbed CCD is an example of the kind, not its camera.", ""]
    measured = None
    if campaigns is not None:
        square_dir, grabbed_dir = campaigns / "square", campaigns / "grabbed"
        square, square_rms = campaign_rows(square_dir)
        grabbed, grabbed_rms = campaign_rows(grabbed_dir)
        measured = {PIXELS[0][0]: square_rms, PIXELS[1][0]: grabbed_rms}
        lines += ["## The lab with each camera", "",
                  "The paper's lab (sims/paper_lab.yaml: its arm's repeatability, joint "
                  "offsets and backlash, its rounded corners) at the kinematic level, the same "
                  "seeds with each camera; every trial scored against its own camera's bound. "
                  "Whether the vertical error exceeds the horizontal is tested as on the "
                  f"paper's page ({TEST_NAMED}).", "",
                  records_provenance(square_dir, square, "Square pixels"), "",
                  records_provenance(grabbed_dir, grabbed, "Grabbed pixels"), "",
                  "| head | focal | RMS Y / Z, square | inside bound Y / Z, square | "
                  "RMS Y / Z, grabbed | inside bound Y / Z, grabbed |",
                  "|---|---|---|---|---|---|"]
        cells = {name: {(c.head, c.focal_mm): c for c in campaign_statistics(records)}
                 for name, records in (("square", square), ("grabbed", grabbed))}
        for head in ("static", "fixating"):
            for focal in FOCALS_MM:
                a, b = cells["square"].get((head, focal)), cells["grabbed"].get((head, focal))
                if a is None or b is None:
                    continue
                lines.append(
                    f"| {head} | {focal:g} mm | {_mm3(a.rms_mm[1:])} | "
                    f"{a.inside_bound[1]:.0%} / {a.inside_bound[2]:.0%} | "
                    f"{_mm3(b.rms_mm[1:])} | {b.inside_bound[1]:.0%} / "
                    f"{b.inside_bound[2]:.0%} |")
        claim = "Vertical error usually larger than horizontal"
        said = {name: verdicts(records)[0].get(claim, "not tested")
                for name, records in (("square", square), ("grabbed", grabbed))}
        lines += ["", f"Vertical above horizontal (ground truth), square pixels: "
                  f"**{short_verdict(said['square'])}**; grabbed: "
                  f"**{short_verdict(said['grabbed'])}**.", ""]
    lines += [f"![bounds]({figure})", ""]
    return "\n".join(lines), measured


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/paper_bounds.md"))
    parser.add_argument("--campaigns", type=Path, default=None)
    args = parser.parse_args(argv)
    figure = args.out.with_suffix(".png")
    text, measured = page(command_line("python -m activeeye_drake.analysis.paper_bounds", argv),
                          figure.name, args.campaigns)
    bounds_figure(figure, measured)
    args.out.write_text(page_text(text))
    print(f"wrote {args.out} and {figure}")


if __name__ == "__main__":
    main()
