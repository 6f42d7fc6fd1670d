"""What the sensor's oversampling factor buys, and what it costs.

Renders fronto-parallel 15 mm squares, turned in their plane, at random places 1.5-2.5 m in front of
a 640x480, 10 um, 25 mm camera, and compares each square's intensity-weighted
centroid with the pinhole projection of its centre (exact for a
fronto-parallel square), for oversampling 1..4; prints the error and the time
to render one full frame.

    python analysis/benchmarks/oversampling.py [--squares 60]
"""

import argparse
import time

import cv2
import numpy as np
from pydrake.geometry import (Box, ClippingRange, ColorRenderCamera, MakeRenderEngineVtk,
                              RenderCameraCore, RenderEngineVtkParams)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from activeeye_drake.rig.optics import intrinsics_matrix, project_points
from activeeye_drake.rig.sensor import integrate_pixels, render_camera_info


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--squares", type=int, default=60)
    args = parser.parse_args()
    for turned in (False, True):
        print("squares with edges along the pixel grid (as the disks' edges nearly are)"
              if not turned else "squares turned 10-75 degrees in their plane")
        measure(args.squares, turned)


def measure(n_squares: int, turned: bool):
    rng = np.random.default_rng(0)
    depth = rng.uniform(1.5, 2.5, n_squares)
    # Spread over the field of view, kept 30 px inside the border, on a grid
    # of cells so that no two squares touch.
    cells = rng.permutation(10 * 8)[: n_squares]
    u = (cells % 10 + rng.uniform(0.3, 0.7, n_squares)) * 58 + 30
    v = (cells // 10 + rng.uniform(0.3, 0.7, n_squares)) * 52 + 30
    K = intrinsics_matrix(25.0, 0.010, 640, 480)
    centres = np.column_stack([(u - K[0, 2]) * depth / K[0, 0],
                               (v - K[1, 2]) * depth / K[1, 1], depth])

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(
        RenderEngineVtkParams(default_clear_color=[0, 0, 0])))
    for i, p in enumerate(centres):
        # Turned in their plane, an edge crosses pixels at every phase and its
        # sampling errors average out; along the grid they do not.
        plant.RegisterVisualGeometry(plant.world_body(),
                                     RigidTransform(RotationMatrix.MakeZRotation(
                                         rng.uniform(0.17, 1.3) if turned else 0.0), p),
                                     Box(0.015, 0.015, 0.001), f"square_{i}",
                                     np.array([1.0, 1.0, 1.0, 1.0]))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    expected = project_points(K, np.eye(4), centres)

    print("oversampling  centroid error px (RMS / max)  full-frame render + integrate")
    for s in (1, 2, 3, 4):
        camera = ColorRenderCamera(RenderCameraCore(
            "vtk", render_camera_info(K, 640, 480, s), ClippingRange(0.1, 10.0),
            RigidTransform()), False)
        query.RenderColorImage(camera, scene_graph.world_frame_id(), RigidTransform())
        start = time.perf_counter()
        for _ in range(5):
            fine = query.RenderColorImage(camera, scene_graph.world_frame_id(),
                                          RigidTransform()).data[:, :, :3]
            image = integrate_pixels(fine, s)
        elapsed = (time.perf_counter() - start) / 5
        weight = image[:, :, 0].astype(float)
        count, labels = cv2.connectedComponents((weight > 0).astype(np.uint8))
        rows, cols = np.mgrid[0:480, 0:640]
        found = []
        for label in range(1, count):
            w = weight * (labels == label)
            found.append([(w * cols).sum() / w.sum(), (w * rows).sum() / w.sum()])
        found = np.array(found)
        errors = np.array([np.abs(found[np.argmin(np.linalg.norm(found - e, axis=1))] - e)
                           for e in expected]).ravel()
        print(f"{s:>12}  {np.sqrt(np.mean(errors ** 2)):>14.3f} / {errors.max():.3f}"
              f"  {1e3 * elapsed:>22.1f} ms")


if __name__ == "__main__":
    main()
