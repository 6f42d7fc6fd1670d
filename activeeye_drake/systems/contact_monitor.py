"""Watches the scene for contact between the task's bodies."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from activeeye_drake.rig.task_contact import name_task_contact


class TaskContactMonitor(LeafSystem):
    """Input ``geometry_query`` (QueryObject); output ``contact`` (str): the
    first pair of penetrating collision geometries that involves one of
    ``task_bodies``, named from ``labels`` (geometry id -> "body" or
    "body: part"), or '' when nothing touches. Computed when asked (the
    supervisor asks once per tick)."""

    def __init__(self, labels: dict, task_bodies: frozenset[str]):
        super().__init__()
        self._labels = dict(labels)
        self._task_bodies = frozenset(task_bodies)
        self._query = self.DeclareAbstractInputPort("geometry_query",
                                                    AbstractValue.Make(QueryObject()))
        self.DeclareAbstractOutputPort("contact", lambda: AbstractValue.Make(""), self._calc)

    def _calc(self, context, output):
        query_object = self._query.Eval(context)
        pairs = ((p.id_A, p.id_B) for p in query_object.ComputePointPairPenetration())
        output.set_value(name_task_contact(pairs, self._labels, self._task_bodies))
