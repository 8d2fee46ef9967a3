"""Simulated 6-axis force/torque sensors in the feet, and the measured centres of pressure.

The Sarcos biped measures the ground-reaction wrench of each foot with a 6-axis load cell;
the paper compares the CoP computed from it with the CoP the controller predicts (Fig. 4,
Sect. IV-B: "the CoP predictions are approximately correct (within 2cm error)").  Here the
wrench is read off the simulated plant's contact results instead.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from hid_drake import _core

__all__ = ["FootWrenchSensor", "center_of_pressure", "DEFAULT_MIN_NORMAL_FORCE"]

DEFAULT_MIN_NORMAL_FORCE = 1.0  # [N]; below this the CoP is reported as NaN
_NO_MOMENT = np.zeros(3)        # a point contact's moment about its point


def center_of_pressure(wrench_S: np.ndarray, min_normal_force: float = DEFAULT_MIN_NORMAL_FORCE
                       ) -> np.ndarray:
    """CoP (2,) in the sole frame S from the wrench [f; m] about S's origin, expressed in S.

    For contact forces acting on the sole plane z_S = 0 the moment about the origin is
    m = Σ p × f with p = (x, y, 0), so m_x = Σ y f_z, m_y = −Σ x f_z, hence
    ``CoP = (−m_y / f_z, m_x / f_z)``.  Returns ``[nan, nan]`` when f_z < min_normal_force
    (an unloaded or lifted foot has no CoP).
    """
    w = np.asarray(wrench_S, dtype=float)
    fz = w[2]
    if not fz >= min_normal_force:
        return np.full(2, np.nan)
    return np.array([-w[4] / fz, w[3] / fz])


class FootWrenchSensor(LeafSystem):
    """Ground-reaction wrench and centre of pressure of each foot (the foot F/T sensors).

    For each contact C (a ``ContactSpec``: ``name``, ``frame`` = the sole frame S, origin at
    the sole centre on the sole plane, z up) the wrench is the sum of all contact forces
    acting on the bodies rigidly welded to S's body (the foot link and the sole link, so
    collision geometry on either counts), shifted to S's origin and expressed in S, in the
    paper's order [f; m] (Drake's SpatialForce is [m; f]).  The contact forces are read
    from the results in Python; their sums and the change of frame are the compiled
    core's (`_core.sole_wrenches`).

    Handles both contact-result flavours: point pairs (``point_pair_contact_info``; this is
    what a discrete SAP plant with point contact, e.g. spheres on a half-space, reports in
    Drake 1.51) and hydroelastic contact (``hydroelastic_contact_info``, force applied at
    the contact surface centroid).  Contacts between two bodies of the same foot are
    ignored; a contact between two different feet counts for both, with opposite signs.

    Input ports:
      - ``contact_results`` (abstract ``ContactResults``): from the simulated plant's
        ``get_contact_results_output_port()``.
      - ``plant_state`` (vector, ``plant.num_multibody_states()``): [q; v] of that plant
        (only q is used: the sole poses).

    Output ports:
      - ``foot_wrenches`` (vector, 6 c): per contact, in ``contacts`` order,
        [f_S (3); m_S (3)] [N, N m] in the sole frame, about the sole origin.
      - ``centers_of_pressure`` (vector, 2 c): per contact the CoP (x, y) [m] in the sole
        frame, ``(−m_y/f_z, m_x/f_z)``; NaN for both entries when f_z < min_normal_force
        (default 1 N) so an unloaded foot is visible in logs.
      - ``foot_normal_forces`` (vector, c): per contact f_z [N] (sole-frame normal force).

    Raises ValueError at construction for an unknown frame, an empty contact list,
    duplicate names, or a non-positive threshold.
    """

    def __init__(self, plant, contacts: Sequence, model_instance=None,
                 min_normal_force: float = DEFAULT_MIN_NORMAL_FORCE):
        super().__init__()
        contacts = tuple(contacts)
        if not contacts:
            raise ValueError("FootWrenchSensor: need at least one contact")
        names = [c.name for c in contacts]
        if len(set(names)) != len(names):
            raise ValueError(f"FootWrenchSensor: duplicate contact names {names}")
        if not (np.isfinite(min_normal_force) and min_normal_force > 0):
            raise ValueError("FootWrenchSensor: min_normal_force must be > 0")
        if not plant.is_finalized():
            raise ValueError("FootWrenchSensor: the plant must be finalized")
        self._plant = plant
        self._contacts = contacts
        self._min_fz = float(min_normal_force)
        self._frames = []
        self._body_to_contact: dict[int, int] = {}
        self._geometry_to_contact = {}
        for i, c in enumerate(contacts):
            frame = _lookup_frame(plant, c.frame, model_instance, "FootWrenchSensor")
            self._frames.append(frame)
            for body in plant.GetBodiesWeldedTo(frame.body()):
                if body.index() == plant.world_body().index():
                    raise ValueError(f"FootWrenchSensor: contact {c.name!r} frame "
                                     f"{c.frame!r} is welded to the world")
                if int(body.index()) in self._body_to_contact:
                    raise ValueError(f"FootWrenchSensor: contacts share body "
                                     f"{body.name()!r}")
                self._body_to_contact[int(body.index())] = i
                if plant.geometry_source_is_registered():
                    for g in plant.GetCollisionGeometriesForBody(body):
                        self._geometry_to_contact[g] = i
        c = len(contacts)
        # per-context scratch plant context (for the sole poses), not state
        self._scratch_entry = self.DeclareCacheEntry(
            "scratch plant context",
            ValueProducer(allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                          calc=lambda context, value: None),
            {self.nothing_ticket()})

        self._results_port = self.DeclareAbstractInputPort("contact_results",
                                                           Value(ContactResults()))
        self._state_port = self.DeclareVectorInputPort("plant_state",
                                                       plant.num_multibody_states())
        inputs = {self.all_input_ports_ticket()}
        self._wrench_cache = self.DeclareCacheEntry(
            "sole-frame foot wrenches",
            ValueProducer(allocate=lambda: Value(np.zeros(6 * c)),
                          calc=self._calc_wrench_cache),
            prerequisites_of_calc=inputs)
        self._wrench_ticket = self._wrench_cache.ticket()
        deps = {self._wrench_ticket}
        self.DeclareVectorOutputPort("foot_wrenches", 6 * c, self._calc_wrenches,
                                     prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("centers_of_pressure", 2 * c, self._calc_cops,
                                     prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("foot_normal_forces", c, self._calc_normal_forces,
                                     prerequisites_of_calc=deps)

    @property
    def contacts(self):
        return self._contacts

    @property
    def min_normal_force(self) -> float:
        return self._min_fz

    # -- computation ----------------------------------------------------------------

    def _world_forces(self, results: ContactResults):
        """(owners, forces f_W, application points p_W, moments about the points) of every
        contact force on a foot: lists, one entry per (contact, foot) pair."""
        owners, forces, points, moments = [], [], [], []
        b2c = self._body_to_contact
        for k in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(k)
            ia = b2c.get(int(info.bodyA_index()))
            ib = b2c.get(int(info.bodyB_index()))
            if ia == ib:
                continue  # unrelated contact, or internal to one foot
            f_B = info.contact_force()  # force on body B, world frame
            p = info.contact_point()
            for owner, f in ((ib, f_B), (ia, -f_B)):
                if owner is not None:
                    owners.append(owner)
                    forces.append(f)
                    points.append(p)
                    moments.append(_NO_MOMENT)
        g2c = self._geometry_to_contact
        for k in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(k)
            surface = info.contact_surface()
            ia = g2c.get(surface.id_M())  # body A owns geometry M
            ib = g2c.get(surface.id_N())
            if ia == ib:
                continue
            F_Ac_W = info.F_Ac_W()
            p = np.asarray(surface.centroid())
            tau, f = np.asarray(F_Ac_W.rotational()), np.asarray(F_Ac_W.translational())
            for owner, sign in ((ia, 1.0), (ib, -1.0)):
                if owner is not None:
                    owners.append(owner)
                    forces.append(sign * f)
                    points.append(p)
                    moments.append(sign * tau)
        return owners, forces, points, moments

    def _calc_wrench_cache(self, context, value):
        plant = self._plant
        scratch = self._scratch_entry.get_mutable_cache_entry_value(context) \
            .GetMutableValueOrThrow()
        plant.SetPositionsAndVelocities(scratch, self._state_port.Eval(context))
        poses = [fr.CalcPoseInWorld(scratch) for fr in self._frames]
        owners, forces, points, moments = self._world_forces(self._results_port.Eval(context))
        out = np.zeros(6 * len(self._contacts))
        if owners:
            _core.sole_wrenches(np.array(owners, dtype=np.int32), np.array(forces), np.array(points),
                                np.array(moments), np.array([X.rotation().matrix() for X in poses]),
                                np.array([X.translation() for X in poses]), out)
        value.set_value(out)

    def _wrenches(self, context) -> np.ndarray:
        return self._wrench_cache.Eval(context)

    def _calc_wrenches(self, context, output: BasicVector):
        output.SetFromVector(self._wrenches(context))

    def _calc_cops(self, context, output: BasicVector):
        w = self._wrenches(context)
        cops = [center_of_pressure(w[6 * i:6 * i + 6], self._min_fz)
                for i in range(len(self._contacts))]
        output.SetFromVector(np.concatenate(cops))

    def _calc_normal_forces(self, context, output: BasicVector):
        w = self._wrenches(context)
        output.SetFromVector(w[2::6].copy())


def _lookup_frame(plant, frame, model_instance, who):
    """A Frame from a name (optionally in ``model_instance``) or a Frame object."""
    if not isinstance(frame, str):
        return frame
    try:
        if model_instance is None:
            return plant.GetFrameByName(frame)
        return plant.GetFrameByName(frame, model_instance)
    except RuntimeError as e:
        raise ValueError(f"{who}: no unique frame named {frame!r}: {e}") from None
