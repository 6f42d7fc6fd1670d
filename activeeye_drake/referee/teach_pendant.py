"""The paper's reading of a trial's error: by hand, with a teach pendant,
until the two rounded corners touch.

Section 4 of the paper: "any position error ... was recorded by manually
offsetting the error using a teach pendant", and "the actual corners of the
floppy disks are rounded. During manual alignment, the corners are aligned
such that the two rounded corners touch each other ... This causes some
offset as the corners detected are extrapolated." The servo brings the
extrapolated corners together (where the straight edges would meet, the
corner frames of models/*_disk.sdf); the person aligns the rounded ones.

The model of that reading, as plain geometry (:func:`teach_pendant_reading`):

- the operator jogs the arm in pure translation (a teach pendant's base-frame
  jog), so the reference disk keeps its orientation;
- *aligned* is: in depth, the reference corner flush with the target's face
  plane (the target's face normal, as the corners meet face to face); in that
  plane, the two corners' arcs touching on the corners' diagonal, that is the
  arcs' centres 2 r apart along the target corner's outward diagonal (the
  bisector of its two edges), the symmetric way to make two rounded corners of
  disks that meet corner to corner "touch each other";
- the reading is where the servo left the reference minus where the operator
  aligned it, in the robot frame: what the paper calls the error, positive
  where the reference overshoots (the ground truth's sign, reference corner
  minus target corner).

With sharp corners (r = 0) the reading is the ground truth. With two parallel
disks whose extrapolated corners meet exactly, the arcs' centres are 2 sqrt(2)
r apart, so the operator moves the reference 2 (sqrt(2) - 1) r along the
diagonal towards the target: the reading is (2 - sqrt(2)) r on each in-plane
axis of the target's face and nothing in depth (1.46 mm at r = 2.5 mm). The
reading leaves out the person: how finely they see the arcs touch and the
pendant's jog increment.
"""

from __future__ import annotations

import numpy as np

# Where the rounded corners' arcs touch in the model above, beyond the
# extrapolated corners meeting: the offset on each in-plane axis of the
# target's face per millimetre of corner radius.
IN_PLANE_OFFSET_PER_RADIUS = 2.0 - np.sqrt(2.0)


def arc_centre(p_W_corner: np.ndarray, R_W_disk: np.ndarray, p_D_corner: np.ndarray,
               radius_m: float) -> np.ndarray:
    """The centre of a rounded corner's arc in the world: ``radius_m`` in from
    the extrapolated corner along both of its edges. ``p_D_corner`` is the
    corner in its disk's frame (centre at the origin, face along y and z), which
    says on which side of the centre each edge lies."""
    inward = -np.sign(np.asarray(p_D_corner, float)) * np.array([0.0, 1.0, 1.0])
    return np.asarray(p_W_corner, float) + radius_m * (np.asarray(R_W_disk, float) @ inward)


def teach_pendant_reading(p_W_target: np.ndarray, R_W_target: np.ndarray,
                          p_T_target: np.ndarray, p_W_reference: np.ndarray,
                          R_W_reference: np.ndarray, p_R_reference: np.ndarray,
                          radius_m: float) -> np.ndarray:
    """The error a person reads off the teach pendant (see the module's
    docstring), robot frame, metres: the reference disk's position as the
    servo left it minus the position at which its rounded corner touches the
    target's on the diagonal, flush in depth.

    ``p_W_*`` are the extrapolated corners in the world, ``R_W_*`` the disks'
    orientations, ``p_T_target`` and ``p_R_reference`` the corners in their
    own disks' frames."""
    R_T = np.asarray(R_W_target, float)
    normal = R_T[:, 0]
    in_plane = np.eye(3) - np.outer(normal, normal)
    outward = R_T @ (np.sign(np.asarray(p_T_target, float)) * np.array([0.0, 1.0, 1.0]))
    outward /= np.linalg.norm(outward)
    c_target = arc_centre(p_W_target, R_T, p_T_target, radius_m)
    c_reference = arc_centre(p_W_reference, R_W_reference, p_R_reference, radius_m)
    # The jog that aligns: flush along the normal, arcs 2 r apart on the diagonal.
    jog = (normal * (normal @ (np.asarray(p_W_target, float) - np.asarray(p_W_reference, float)))
           + in_plane @ (c_target + 2.0 * radius_m * outward - c_reference))
    return -jog
