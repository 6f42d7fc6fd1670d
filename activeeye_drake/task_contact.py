"""Contact between the task's bodies, named: the disk the arm holds, the
target disk and its post.

The disks carry collision geometry, so a contact is real physics (the plant
pushes them apart); this module only says, from the penetrating pairs the
geometry engine reports, whether one of them is a contact the task forbids
and what touched what.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Hashable


def name_task_contact(pairs: Iterable[tuple[Hashable, Hashable]],
                      labels: Mapping[Hashable, str],
                      task_bodies: frozenset[str]) -> str:
    """The first penetrating pair with a side on one of ``task_bodies``,
    as ``"<label A> with <label B>"`` ('' when there is none).

    ``labels`` maps each geometry to ``"<body>"`` or ``"<body>: <part>"``;
    a geometry it does not hold is named ``"unnamed geometry"``.
    """
    for a, b in pairs:
        label_a, label_b = (labels.get(g, "unnamed geometry") for g in (a, b))
        if _body(label_a) in task_bodies or _body(label_b) in task_bodies:
            first, second = sorted((label_a, label_b), key=lambda s: _body(s) not in task_bodies)
            return f"{first} with {second}"
    return ""


def _body(label: str) -> str:
    return label.split(":")[0]
