"""A proximity-only geometry world for the task's contact check.

Every query on the rig's SceneGraph first brings each geometry's pose up to
date in every engine it holds, the renderer's too: about 0.13 ms for the
rig's hundred-odd visuals, against 0.02 ms for the proximity engine alone
(measured with and without the renderer), which a check at each supervisor
tick pays hundreds of times a trial. So when contact is only detected, not
felt (``scenario.collision_geometry`` false), the task bodies' collision
twins live in a SceneGraph of their own, with no renderer, posed from the
plant's body poses by ``TaskBodyTwins``.
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.geometry import (FramePoseVector, GeometryFrame, GeometryInstance,
                              ProximityProperties, Role, SceneGraph)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem

from activeeye_drake.rig.task_contact import bounding_radius_m


class TaskBodyTwins(LeafSystem):
    """A geometry source for ``contact_world``: one frame per body of
    ``bodies``, carrying a proximity twin of each of the body's illustration
    geometries in ``scene_graph`` (the rig's). Input ``body_poses`` (the
    plant's, a list of RigidTransform); output ``geometry_pose``
    (FramePoseVector for ``contact_world``'s source port ``source_id``).
    ``labels`` names each twin for contact reports: the body's name, with
    ``: post`` for the target's stand post. ``radius_m`` gives, for each
    body, the radius about its origin of a ball holding all its twins."""

    def __init__(self, plant: MultibodyPlant, scene_graph: SceneGraph,
                 contact_world: SceneGraph, bodies: frozenset[str]):
        super().__init__()
        inspector = scene_graph.model_inspector()
        self.source_id = contact_world.RegisterSource("task_body_twins")
        self.labels: dict = {}
        self.radius_m: dict[str, float] = {}
        self._frames = []           # (FrameId in contact_world, plant body index)
        for name in sorted(bodies):
            body = plant.GetBodyByName(name)
            frame_id = contact_world.RegisterFrame(self.source_id, GeometryFrame(name))
            self._frames.append((frame_id, int(body.index())))
            for geometry in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()),
                                                    Role.kIllustration):
                geometry_name = inspector.GetName(geometry).split("::")[-1]
                X_BG, shape = inspector.GetPoseInFrame(geometry), inspector.GetShape(geometry)
                twin = GeometryInstance(X_BG, shape, geometry_name)
                twin.set_proximity_properties(ProximityProperties())
                twin_id = contact_world.RegisterGeometry(self.source_id, frame_id, twin)
                self.labels[twin_id] = name + (": post" if "post" in geometry_name else "")
                self.radius_m[name] = max(self.radius_m.get(name, 0.0),
                                          bounding_radius_m(shape, X_BG))
        self._body_poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        # A function of the body poses alone (not of time): the contact
        # world's geometry is posed again only when a body has moved.
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: AbstractValue.Make(FramePoseVector()), self._calc_poses,
            prerequisites_of_calc={self.input_port_ticket(self._body_poses.get_index())})

    def _calc_poses(self, context, output):
        poses = self._body_poses.Eval(context)
        frame_poses = output.get_mutable_value()
        frame_poses.clear()
        for frame_id, body_index in self._frames:
            frame_poses.set_value(frame_id, poses[body_index])
