"""The pixel convention, pinned down once: a known point lands where the
intrinsics say, within 0.1 px, at every oversampling factor, with either of
Drake's render engines."""

import numpy as np
import pytest
from pydrake.geometry import Box, ClippingRange, ColorRenderCamera, RenderCameraCore
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from activeeye_drake.rig_diagram import make_render_engine
from activeeye_drake.rig.optics import intrinsics_matrix, project_points
from activeeye_drake.rig.sensor import integrate_pixels, render_camera_info

# Fronto-parallel squares (side 20 mm) 1.5 m in front of a camera at the world
# origin looking along +z; their images are similar squares, so the
# intensity-weighted centroid of each is exactly the image of its centre. Each
# is turned in its plane so that its edges cross pixels at every phase (along
# the pixel grid, sampling errors do not average out: see
# analysis/benchmarks/oversampling.py).
CENTRES = [(0.0, 0.0), (0.11, -0.07), (-0.16, 0.05), (0.023, 0.131)]
TURNS_RAD = [0.0, 0.35, 0.8, 1.1]
DEPTH_M = 1.5


@pytest.fixture(scope="module", params=["vtk", "gl"])
def square_scene(request):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    scene_graph.AddRenderer("vtk", make_render_engine(request.param, (0.0, 0.0, 0.0), ()))
    for i, ((x, y), turn) in enumerate(zip(CENTRES, TURNS_RAD)):
        plant.RegisterVisualGeometry(plant.world_body(), RigidTransform(
            RotationMatrix.MakeZRotation(turn), [x, y, DEPTH_M]),
                                     Box(0.02, 0.02, 0.001), f"square_{i}",
                                     np.array([1.0, 1.0, 1.0, 1.0]))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    # The QueryObject refers into the context: keep the diagram and context alive.
    yield query, scene_graph.world_frame_id()
    del query, context, diagram


def centroids(image: np.ndarray) -> list[np.ndarray]:
    """Intensity-weighted centroid of each lit blob (pixel-centre coordinates)."""
    import cv2
    weight = image[:, :, 0].astype(float)
    count, labels = cv2.connectedComponents((weight > 0).astype(np.uint8))
    rows, cols = np.mgrid[0:image.shape[0], 0:image.shape[1]]
    out = []
    for label in range(1, count):
        w = weight * (labels == label)
        out.append(np.array([(w * cols).sum(), (w * rows).sum()]) / w.sum())
    return out


# Point sampling (oversampling 1) quantises each edge to whole pixels, so a
# centroid can be off by a few tenths of a pixel there; integrating over the
# pixel area (oversampling >= 2) brings it within 0.1 px.
@pytest.mark.parametrize("oversampling, tolerance_px", [(1, 0.25), (2, 0.1), (3, 0.1),
                                                        (4, 0.1)])
@pytest.mark.parametrize("focal_mm", [25.0, 45.0])
def test_known_points_land_where_the_intrinsics_say(square_scene, oversampling,
                                                    tolerance_px, focal_mm):
    query, world = square_scene
    width, height = 640, 480
    K = intrinsics_matrix(focal_mm, 0.010, width, height)
    info = render_camera_info(K, width, height, oversampling)
    camera = ColorRenderCamera(RenderCameraCore("vtk", info, ClippingRange(0.1, 10.0),
                                                RigidTransform()), False)
    fine = query.RenderColorImage(camera, world, RigidTransform()).data[:, :, :3]
    image = integrate_pixels(fine, oversampling)
    assert image.shape == (height, width, 3)
    expected = project_points(K, np.eye(4), np.array([[x, y, DEPTH_M] for x, y in CENTRES]))
    visible = [e for e in expected if 40 < e[0] < width - 40 and 40 < e[1] < height - 40]
    assert visible
    found = centroids(image)
    for e in visible:
        nearest = min(found, key=lambda c: np.linalg.norm(c - e))
        assert np.abs(nearest - e).max() < tolerance_px, (nearest, e)


def test_the_on_axis_square_sits_on_the_image_centre(square_scene):
    # Independent of K's arithmetic: the centre of a 640 x 480 sensor is pixel
    # (319.5, 239.5) in pixel-centre coordinates.
    query, world = square_scene
    K = intrinsics_matrix(25.0, 0.010, 640, 480)
    camera = ColorRenderCamera(RenderCameraCore(
        "vtk", render_camera_info(K, 640, 480, 1), ClippingRange(0.1, 10.0),
        RigidTransform()), False)
    image = query.RenderColorImage(camera, world, RigidTransform()).data[:, :, :3]
    on_axis = min(centroids(image), key=lambda c: np.linalg.norm(c - [319.5, 239.5]))
    np.testing.assert_allclose(on_axis, [319.5, 239.5], atol=0.1)


# A 1/2-inch CCD (6.4 x 4.8 mm) read as 512 x 512 pixels, as frame grabbers of
# the paper's time did: pixels 12.5 um wide and 9.375 um tall.
GRABBED_PIXEL_MM = (0.0125, 0.009375)


def test_non_square_pixels_render_where_the_intrinsics_say(square_scene):
    query, world = square_scene
    size, oversampling = 512, 2
    K = intrinsics_matrix(25.0, GRABBED_PIXEL_MM[0], size, size, GRABBED_PIXEL_MM[1])
    np.testing.assert_allclose([K[0, 0], K[1, 1]], [25.0 / 0.0125, 25.0 / 0.009375])
    camera = ColorRenderCamera(RenderCameraCore(
        "vtk", render_camera_info(K, size, size, oversampling), ClippingRange(0.1, 10.0),
        RigidTransform()), False)
    fine = query.RenderColorImage(camera, world, RigidTransform()).data[:, :, :3]
    image = integrate_pixels(fine, oversampling)
    expected = project_points(K, np.eye(4), np.array([[x, y, DEPTH_M] for x, y in CENTRES]))
    found = centroids(image)
    for e in expected:
        if 40 < e[0] < size - 40 and 40 < e[1] < size - 40:
            nearest = min(found, key=lambda c: np.linalg.norm(c - e))
            assert np.abs(nearest - e).max() < 0.1, (nearest, e)
    # Independent of K: the unturned square on the axis (20 mm at 1.5 m) is
    # 25 x 20 / 1500 = 0.333 mm on the sensor each way: 26.7 pixels of 12.5 um
    # across and 35.6 of 9.375 um down. Its extent through its centre, by
    # the light the pixels there took in (each pixel integrated), px:
    grey = image[:, :, 0].astype(float) / 255.0
    c = size // 2
    width_px = grey[c, c - 40:c + 40].sum()
    height_px = grey[c - 40:c + 40, c].sum()
    np.testing.assert_allclose([width_px, height_px],
                               [25.0 * 20 / 1500 / 0.0125, 25.0 * 20 / 1500 / 0.009375],
                               atol=0.6)
    assert height_px / width_px == pytest.approx(0.0125 / 0.009375, rel=0.03)
