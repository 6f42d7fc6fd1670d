"""Contact between the task's bodies, named: the disk the arm holds, the
target disk and its post.

The disks carry collision geometry, so a contact is real physics (the plant
pushes them apart); this module only says, from the penetrating pairs the
geometry engine reports, whether one of them is a contact the task forbids
and what touched what.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Hashable

import numpy as np
from pydrake.geometry import Box, Cylinder, Shape, Sphere
from pydrake.math import RigidTransform


def name_task_contact(pairs: Iterable[tuple[Hashable, Hashable]],
                      labels: Mapping[Hashable, str],
                      task_bodies: frozenset[str]) -> str:
    """The first penetrating pair with a side on one of ``task_bodies``,
    as ``"<label A> with <label B>"`` (a task body's first, then in
    alphabetical order; '' when there is none).

    ``labels`` maps each geometry to ``"<body>"`` or ``"<body>: <part>"``;
    a geometry it does not hold is named ``"unnamed geometry"``.
    """
    for a, b in pairs:
        label_a, label_b = (labels.get(g, "unnamed geometry") for g in (a, b))
        if _body(label_a) in task_bodies or _body(label_b) in task_bodies:
            # Task bodies first, then by name: one pair has one name.
            first, second = sorted((label_a, label_b),
                                   key=lambda s: (_body(s) not in task_bodies, s))
            return f"{first} with {second}"
    return ""


def _body(label: str) -> str:
    return label.split(":")[0]


def bounding_radius_m(shape: Shape, X_BG: RigidTransform) -> float:
    """The radius about body B's origin of a ball that holds ``shape`` posed
    at ``X_BG`` in B (a box's half diagonal, a cylinder's corner circle, a
    sphere's radius, each plus its centre's distance from the origin)."""
    if isinstance(shape, Box):
        half = 0.5 * float(np.linalg.norm([shape.width(), shape.depth(), shape.height()]))
    elif isinstance(shape, Cylinder):
        half = math.hypot(shape.radius(), 0.5 * shape.length())
    elif isinstance(shape, Sphere):
        half = shape.radius()
    else:
        raise TypeError(f"no bounding radius for a {type(shape).__name__}")
    return float(np.linalg.norm(X_BG.translation())) + half


def displacement_bound_m(X_W_start: RigidTransform, X_W_now: RigidTransform,
                         radius_m: float) -> float:
    """How far any point within ``radius_m`` of a rigid body's origin has
    moved between two of its poses, at most: the origin's displacement plus
    the radius times the angle turned (a chord is never longer than its arc)."""
    # In plain floats (a call per tick of a move): the turn's angle from
    # the trace of R_now R_start^T, the sum of the two rotations' element-wise
    # product.
    s = X_W_start.GetAsMatrix34().ravel().tolist()
    n = X_W_now.GetAsMatrix34().ravel().tolist()
    trace = sum(n[i] * s[i] for i in (0, 1, 2, 4, 5, 6, 8, 9, 10))
    cos_angle = min(1.0, max(-1.0, 0.5 * (trace - 1.0)))
    shift = math.dist((n[3], n[7], n[11]), (s[3], s[7], s[11]))
    return shift + radius_m * math.acos(cos_angle)
