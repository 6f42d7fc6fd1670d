"""Where Meshcat's camera starts: a view that frames the arm, both disks and
the stereo head, computed from the scenario's geometry."""

from __future__ import annotations

import numpy as np

from activeeye_drake.scenario import Scenario

# Meshcat's default perspective camera: vertical field of view, degrees.
MESHCAT_FOV_DEG = 75.0
# The direction Meshcat looks from (towards the scene's centre): from the
# arm's right side (-Y), a little behind the arm and above.
VIEW_FROM = np.array([-0.35, -1.0, 0.45])


def scene_points(scenario: Scenario) -> np.ndarray:
    """Points (N x 3, world) a first view must hold: the robot's base and the
    top of its reach, the target disk, and both cameras of the head."""
    head = np.asarray(scenario.head.position_W_m, float)
    half = 0.5 * scenario.head.baseline_m
    target = np.asarray(scenario.target_disk_pose.xyz_m, float)
    return np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.3], target + [0, 0, 0.15],
                     target - [0, 0, 0.15], head + [0, half, 0.1], head - [0, half, 0.1],
                     head + [0, half, -0.75], head - [0, half, -0.75]])


def look_at_rotation(camera: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rows: right, up, backward (a GL camera looking along -z)."""
    back = camera - target
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    return np.vstack([right, np.cross(back, right), back])


def in_view(points: np.ndarray, camera: np.ndarray, target: np.ndarray,
            fov_deg: float = MESHCAT_FOV_DEG, aspect: float = 16 / 9,
            margin: float = 0.9) -> np.ndarray:
    """Which points a perspective camera at ``camera`` looking at ``target``
    shows within ``margin`` of its half-extents."""
    R = look_at_rotation(camera, target)
    p = (R @ (np.asarray(points, float) - camera).T).T
    depth = -p[:, 2]
    tan_v = np.tan(np.radians(fov_deg) / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = p[:, 0] / depth, p[:, 1] / depth
    return (depth > 0) & (np.abs(x) <= margin * tan_v * aspect) & \
        (np.abs(y) <= margin * tan_v)


def framing_camera_pose(points: np.ndarray, direction: np.ndarray = VIEW_FROM,
                        fov_deg: float = MESHCAT_FOV_DEG,
                        aspect: float = 16 / 9) -> tuple[np.ndarray, np.ndarray]:
    """(camera, target) in the world: looking at the points' bounding-box
    centre from ``direction``, as near as lets every point into the view."""
    points = np.asarray(points, float)
    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    for distance in np.arange(0.5, 20.0, 0.05):
        camera = target + distance * direction
        if np.all(in_view(points, camera, target, fov_deg, aspect)):
            return camera, target
    raise ValueError("no distance up to 20 m frames the scene")


def frame_the_scene(meshcat, scenario: Scenario) -> None:
    """Points Meshcat's camera so the first view holds the arm, the disks and the head."""
    camera, target = framing_camera_pose(scene_points(scenario))
    meshcat.SetCameraPose(camera_in_world=camera, target_in_world=target)


# The colours Meshcat draws paths in (RGBA): the moving target's corner, and
# the reference corner's.
TARGET_PATH_RGBA = (1.0, 0.6, 0.0, 1.0)
REFERENCE_PATH_RGBA = (0.2, 0.5, 1.0, 1.0)


def draw_path(meshcat, name: str, points_W: np.ndarray, rgba=TARGET_PATH_RGBA) -> None:
    """A polyline through ``points_W`` (N x 3, world, m) in Meshcat, under
    ``/paths/<name>`` (nothing for fewer than two points)."""
    from pydrake.geometry import Rgba
    points = np.asarray(points_W, float).reshape(-1, 3)
    if len(points) < 2:
        return
    meshcat.SetLine(f"/paths/{name}", points.T, 2.0, Rgba(*rgba))
