"""Meshcat markers for the balance experiment (the 3-D counterpart of Fig. 4).

Draws the quantities Fig. 4 plots: the CoG and its desired position (Fig. 4 top), and, on
each sole, its support polygon with the measured and the predicted centre of pressure
(Fig. 4 bottom; Sect. IV-B: "the CoPs remained inside of the support polygons", "CoP
predictions are approximately correct (within 2cm error)").

Recording and replay
--------------------
Since Drake 1.2x the animation lives in :class:`pydrake.geometry.Meshcat`:
``meshcat.StartRecording(frames_per_second)`` makes every later ``SetTransform`` /
``SetProperty`` call that passes ``time_in_recording`` also store a key frame (at
``round(time * fps)``) in ``meshcat.get_mutable_recording()`` (a ``MeshcatAnimation``);
``meshcat.PublishRecording()`` sends that animation to the browser, which then shows
play/pause/time controls in its "Animations" panel.  ``MeshcatVisualizer.StartRecording()``
/ ``PublishRecording()`` are conveniences that forward to the Meshcat with
``fps = 1 / publish_period``.  Objects (``SetObject``/``SetLine``) are not animated, only
transforms and properties, so all shapes are created once up front.

:class:`BalanceVisualizer` passes ``time_in_recording = context.get_time()`` on every
publish, so its markers are recorded into the same animation as the robot drawn by the
``MeshcatVisualizer``.  Typical use::

    vis = add_balance_visualization(builder, plant, meshcat, desc.contacts)
    builder.Connect(sensor.GetOutputPort("centers_of_pressure"),
                    vis.GetInputPort("centers_of_pressure"))
    ...
    vis.start_recording()          # before AdvanceTo
    simulator.AdvanceTo(T)
    vis.publish_recording()        # replay in the browser
    html = meshcat.StaticHtml()    # or save a self-contained replay file
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from pydrake.geometry import (Cylinder, MeshcatVisualizer, MeshcatVisualizerParams, Rgba,
                              Role, SceneGraph, Sphere)
from pydrake.math import RigidTransform
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from hid_drake.drake_log import drop_drake_message
from hid_drake.systems.foot_wrench_sensor import _lookup_frame

__all__ = ["BalanceVisualizer", "add_balance_visualization", "add_station_visualization",
           "contact_force_arrow_params", "drop_meshcat_half_space_warning"]

#: A contact force equal to the robot's weight is drawn as an arrow this long [m] (a foot
#: carrying half the weight: half of it), so that the arrows stay in the view of a robot
#: of any size; moments: the weight times 5 cm as long.
WEIGHT_ARROW_LENGTH_M = 0.3

#: What Drake logs once per Meshcat run for the ground's collision half space (the
#: proximity view cannot draw it; the ground has a box visual instead).
MESHCAT_HALF_SPACE_WARNING = "Meshcat does not display HalfSpace geometry"

COM_RGBA = Rgba(0.85, 0.1, 0.1, 1.0)
COM_REFERENCE_RGBA = Rgba(0.1, 0.75, 0.1, 0.8)
COP_MEASURED_RGBA = Rgba(0.1, 0.2, 0.9, 1.0)
COP_PREDICTED_RGBA = Rgba(0.95, 0.6, 0.0, 1.0)
POLYGON_RGBA = Rgba(0.05, 0.05, 0.05, 1.0)


class BalanceVisualizer(LeafSystem):
    """Publishes CoM, CoM reference, measured/predicted CoPs and support polygons to Meshcat.

    Meshcat paths (``prefix`` defaults to ``/hid``):
      - ``{prefix}/com``: sphere at the CoM of the simulated plant (red).
      - ``{prefix}/com_ground``: disk at the CoM's projection on z = ``ground_height``.
      - ``{prefix}/com_reference``: sphere at the desired CoM p_ref (green; hidden while
        the input is unconnected).
      - ``{prefix}/feet/<contact name>``: a frame at the sole pose X_WS, holding
        ``support_polygon`` (closed line through the polygon vertices),
        ``cop_measured`` (blue) and ``cop_predicted`` (orange) spheres on the sole plane.
        A CoP marker is hidden while its input is NaN (unloaded foot) or unconnected.

    Input ports:
      - ``plant_state`` (vector, ``plant.num_multibody_states()``): the simulated plant.
      - ``centers_of_pressure`` (vector, 2 c): measured CoPs in each sole frame
        (``FootWrenchSensor.centers_of_pressure``); optional.
      - ``predicted_centers_of_pressure`` (vector, 2 c): CoPs predicted by the
        controller's contact forces, sole frames; optional.
      - ``com_reference`` (vector, 9): [p; v; a] of the desired CoM, world frame; only p
        is drawn; optional.

    No output ports.  Publishes periodically (``publish_period``), on
    ``ForcedPublish``, and at initialization.  Every SetTransform/SetProperty passes
    ``time_in_recording``, so a ``Meshcat.StartRecording()`` recording includes the
    markers (see the module docstring).
    """

    def __init__(self, meshcat, plant, contacts: Sequence, publish_period: float = 1 / 60,
                 prefix: str = "/hid", model_instances=None, ground_height: float = 0.0,
                 model_instance=None):
        super().__init__()
        if not (publish_period > 0 and np.isfinite(publish_period)):
            raise ValueError(f"BalanceVisualizer: publish_period must be > 0, "
                             f"got {publish_period}")
        contacts = tuple(contacts)
        if not plant.is_finalized():
            raise ValueError("BalanceVisualizer: the plant must be finalized")
        names = [c.name for c in contacts]
        if len(set(names)) != len(names):
            raise ValueError(f"BalanceVisualizer: duplicate contact names {names}")
        self._meshcat = meshcat
        self._plant = plant
        self._contacts = contacts
        self._publish_period = float(publish_period)
        self._prefix = prefix.rstrip("/")
        self._model_instances = (None if model_instances is None
                                 else list(model_instances))
        self._ground_height = float(ground_height)
        self._frames = [_lookup_frame(plant, c.frame, model_instance, "BalanceVisualizer")
                        for c in contacts]
        self._polygons = []
        for c in contacts:
            poly = np.asarray(c.support_polygon, dtype=float)
            if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
                raise ValueError(f"BalanceVisualizer: contact {c.name!r} support_polygon "
                                 f"must be (k >= 3, 2), got {poly.shape}")
            self._polygons.append(poly)
        # per-context scratch plant context (marker poses), not state
        self._scratch_entry = self.DeclareCacheEntry(
            "scratch plant context",
            ValueProducer(allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                          calc=lambda context, value: None),
            {self.nothing_ticket()})
        # Set by add_balance_visualization (None when built standalone).
        self.meshcat_visualizer = None
        self.contact_visualizer = None

        nc = len(contacts)
        self._state_port = self.DeclareVectorInputPort("plant_state",
                                                       plant.num_multibody_states())
        self._cop_port = self.DeclareVectorInputPort("centers_of_pressure", 2 * nc)
        self._cop_pred_port = self.DeclareVectorInputPort("predicted_centers_of_pressure",
                                                          2 * nc)
        self._com_ref_port = self.DeclareVectorInputPort("com_reference", 9)

        self.DeclarePeriodicPublishEvent(self._publish_period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        self.DeclareInitializationPublishEvent(self._initialize)
        self._set_objects()

    # -- paths -----------------------------------------------------------------

    @property
    def prefix(self) -> str:
        return self._prefix

    @property
    def meshcat(self):
        return self._meshcat

    @property
    def publish_period(self) -> float:
        return self._publish_period

    def foot_path(self, contact_name: str) -> str:
        return f"{self._prefix}/feet/{contact_name}"

    def _set_objects(self):
        mc, p = self._meshcat, self._prefix
        mc.SetObject(f"{p}/com", Sphere(0.025), COM_RGBA)
        mc.SetObject(f"{p}/com_ground", Cylinder(0.02, 0.002), COM_RGBA)
        mc.SetObject(f"{p}/com_reference", Sphere(0.02), COM_REFERENCE_RGBA)
        for c, poly in zip(self._contacts, self._polygons):
            fp = self.foot_path(c.name)
            closed = np.vstack([poly, poly[:1]])
            verts = np.vstack([closed.T, np.full(len(closed), 0.001)])
            mc.SetLine(f"{fp}/support_polygon", verts, 2.0, POLYGON_RGBA)
            mc.SetObject(f"{fp}/cop_measured", Sphere(0.008), COP_MEASURED_RGBA)
            mc.SetObject(f"{fp}/cop_predicted", Sphere(0.006), COP_PREDICTED_RGBA)

    def _initialize(self, context):
        self._meshcat.Delete(self._prefix)
        self._set_objects()
        self._publish(context)

    # -- computation -------------------------------------------------------------

    def _optional(self, port, context):
        return port.Eval(context) if port.HasValue(context) else None

    def calc_marker_poses(self, context) -> dict[str, RigidTransform | None]:
        """Meshcat path → transform relative to its parent path (None = hide).

        Foot paths get the sole pose X_WS; CoP paths (children of the foot path) get the
        translation (x, y, 0.002) in the sole frame.
        """
        plant = self._plant
        ctx = self._scratch_entry.get_mutable_cache_entry_value(context).GetMutableValueOrThrow()
        plant.SetPositionsAndVelocities(ctx, self._state_port.Eval(context))
        if self._model_instances is None:
            p_WCom = plant.CalcCenterOfMassPositionInWorld(ctx)
        else:
            p_WCom = plant.CalcCenterOfMassPositionInWorld(ctx, self._model_instances)
        p = self._prefix
        poses: dict[str, RigidTransform | None] = {
            f"{p}/com": RigidTransform(p_WCom),
            f"{p}/com_ground": RigidTransform(
                [p_WCom[0], p_WCom[1], self._ground_height + 0.001]),
        }
        com_ref = self._optional(self._com_ref_port, context)
        poses[f"{p}/com_reference"] = (
            RigidTransform(np.asarray(com_ref[:3]))
            if com_ref is not None and np.all(np.isfinite(com_ref[:3])) else None)
        cops = self._optional(self._cop_port, context)
        cops_pred = self._optional(self._cop_pred_port, context)
        for i, (c, frame) in enumerate(zip(self._contacts, self._frames)):
            fp = self.foot_path(c.name)
            poses[fp] = frame.CalcPoseInWorld(ctx)
            for name, values in (("cop_measured", cops), ("cop_predicted", cops_pred)):
                xy = None if values is None else values[2 * i:2 * i + 2]
                poses[f"{fp}/{name}"] = (
                    RigidTransform([xy[0], xy[1], 0.002])
                    if xy is not None and np.all(np.isfinite(xy)) else None)
        return poses

    def _publish(self, context):
        t = context.get_time()
        mc = self._meshcat
        for path, X in self.calc_marker_poses(context).items():
            if X is None:
                mc.SetProperty(path, "visible", False, t)
            else:
                mc.SetTransform(path, X, t)
                mc.SetProperty(path, "visible", True, t)

    # -- recording -----------------------------------------------------------------

    def start_recording(self):
        """Start a Meshcat recording (robot, contact forces and these markers)."""
        if self.meshcat_visualizer is not None:
            return self.meshcat_visualizer.StartRecording()
        self._meshcat.StartRecording(frames_per_second=1.0 / self._publish_period)
        return self._meshcat.get_mutable_recording()

    def publish_recording(self):
        """Stop recording and send the animation to the browser for replay."""
        self._meshcat.StopRecording()
        self._meshcat.PublishRecording()


def drop_meshcat_half_space_warning() -> None:
    """Filter `MESHCAT_HALF_SPACE_WARNING` out of the "drake" logger (once)."""
    drop_drake_message(MESHCAT_HALF_SPACE_WARNING)


def contact_force_arrow_params(plant, publish_period: float, model_instances=None
                               ) -> ContactVisualizerParams:
    """ContactVisualizer settings that scale the force arrows to the robot: its weight
    (the mass of ``model_instances``, default every body of the finalized ``plant``) is
    `WEIGHT_ARROW_LENGTH_M` long. (Drake's default, 10 N per metre, draws a 51 kg
    robot's foot force as a 25 m line.)"""
    context = plant.CreateDefaultContext()
    mass = (plant.CalcTotalMass(context) if model_instances is None else
            plant.CalcTotalMass(context, list(model_instances)))
    weight = max(mass, 1e-3) * 9.81
    params = ContactVisualizerParams()
    params.publish_period = publish_period
    params.newtons_per_meter = weight / WEIGHT_ARROW_LENGTH_M
    params.newton_meters_per_meter = 0.05 * weight / WEIGHT_ARROW_LENGTH_M
    params.radius = 0.004
    return params


def add_station_visualization(builder, plant, scene_graph, meshcat, config, lcm,
                              model_instances=None) -> None:
    """Drake's ``ApplyVisualizationConfig(config, ...)`` with the contact force arrows
    scaled to the robot (`contact_force_arrow_params`) instead of Drake's fixed scale,
    and without Drake's warning that Meshcat cannot draw the ground's half space."""
    import copy

    from pydrake.visualization import ApplyVisualizationConfig
    drop_meshcat_half_space_warning()
    own = copy.copy(config)
    own.publish_contacts = False
    ApplyVisualizationConfig(own, builder, plant=plant, scene_graph=scene_graph,
                             meshcat=meshcat, lcm=lcm)
    if config.publish_contacts:
        ContactVisualizer.AddToBuilder(builder, plant, meshcat, contact_force_arrow_params(
            plant, config.publish_period, model_instances))


def _find_scene_graph(builder) -> SceneGraph:
    graphs = [s for s in builder.GetSystems() if isinstance(s, SceneGraph)]
    if len(graphs) != 1:
        raise ValueError(f"add_balance_visualization: found {len(graphs)} SceneGraphs in "
                         f"the builder; pass scene_graph")
    return graphs[0]


def add_balance_visualization(builder, plant, meshcat, contacts: Sequence,
                              scene_graph: SceneGraph | None = None,
                              publish_period: float = 1 / 60,
                              show_contact_forces: bool = True,
                              contact_params: ContactVisualizerParams | None = None,
                              connect_plant_state: bool = True,
                              prefix: str = "/hid",
                              model_instances=None) -> BalanceVisualizer:
    """Adds the whole balance visualization to ``builder`` and returns the
    :class:`BalanceVisualizer` (caller connects ``centers_of_pressure``,
    ``predicted_centers_of_pressure``, ``com_reference``).

    Adds: a ``MeshcatVisualizer`` of ``scene_graph`` (illustration role; found in the
    builder if not given), a ``ContactVisualizer`` for the plant's contact forces (arrows
    scaled to the robot's weight, `contact_force_arrow_params`, unless
    ``show_contact_forces=False``), and the
    BalanceVisualizer, whose ``plant_state`` is connected to ``plant.get_state_output_port()``
    when ``connect_plant_state``.  All three publish every ``publish_period``.

    For recording/replay the returned system exposes ``.meshcat_visualizer``,
    ``.contact_visualizer``, ``.meshcat`` and ``start_recording()`` /
    ``publish_recording()`` (see the module docstring).
    """
    if scene_graph is None:
        scene_graph = _find_scene_graph(builder)
    mv = MeshcatVisualizer.AddToBuilder(
        builder, scene_graph, meshcat,
        MeshcatVisualizerParams(publish_period=publish_period, role=Role.kIllustration))
    cv = None
    if show_contact_forces:
        if contact_params is None:
            contact_params = contact_force_arrow_params(plant, publish_period, model_instances)
        cv = ContactVisualizer.AddToBuilder(builder, plant, meshcat, contact_params)
    vis = builder.AddSystem(BalanceVisualizer(meshcat, plant, contacts,
                                              publish_period=publish_period,
                                              prefix=prefix,
                                              model_instances=model_instances))
    if connect_plant_state:
        builder.Connect(plant.get_state_output_port(), vis.GetInputPort("plant_state"))
    vis.meshcat_visualizer = mv
    vis.contact_visualizer = cv
    return vis
