"""One hierarchical inverse dynamics solve (Herzog et al. 2014, Sect. II), outside
any Drake system: robot model + task hierarchy + references -> joint torques.

`HierarchicalInverseDynamics` is what the controller LeafSystem
(`hid_drake.systems.hid_controller`) runs at every tick, and what tests,
benchmarks, experiments and tools call directly at a state (q, v):

1. the whole-body quantities at (q, v) (`hid_drake.model.WholeBodyModel`: M, N,
   contact Jacobians, centroidal momentum, Eqs. 1, 2, 16-19);
2. every task of the hierarchy writes its rows (`hid_drake.tasks`) in the decision
   layout of the active contacts (`hid_drake.formulation`: y = [q̈, λ, τ] or the
   decomposed y = [q̈, λ] of Sect. II-C);
3. the priorities are solved as a cascade of QPs (`hid_drake.hqp`, Eqs. 5-11),
   warm-started from the working sets of an earlier solve;
4. y is split into (q̈, λ, τ), τ from Eq. (14) in the decomposed layout.

An instance holds scratch only (a plant context and one QP cascade per contact
situation, overwritten by every solve): give each thread or Drake Context its own
(`fresh`). The result is a pure function of the arguments of `solve`; the warm
start goes in and out explicitly.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from hid_drake.formulation import DECOMPOSED, DecisionLayout
from hid_drake.hierarchy import Hierarchy, build_levels, load_hierarchy
from hid_drake.hqp import HierarchicalQpSolver, HqpResult, HqpWarmStart
from hid_drake.model import WholeBodyModel
from hid_drake.tasks import (
    ControlReferences,
    FrictionCone,
    JointAccelerationLimits,
    Posture,
    TaskProblem,
    TorqueLimits,
)
from hid_drake.tasks.physics import yaw_moment_rows

__all__ = ["HierarchicalInverseDynamics", "InverseDynamicsSolution", "quaternion_to_rotation"]


def quaternion_to_rotation(wxyz) -> np.ndarray:
    """The rotation matrix of a quaternion [w, x, y, z] (normalised first)."""
    w, x, y, z = (float(c) for c in wxyz)
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return np.array([
        [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
        [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
        [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)]])


@dataclass(frozen=True)
class InverseDynamicsSolution:
    """The outcome of one `HierarchicalInverseDynamics.solve`.

    tau: (n,) joint torques in actuator order (not clipped to the limits; NaN-free
        only when ``hqp.success`` or the failed level is below the applied ones).
    qdd: (nv,) the predicted generalized accelerations.
    contact_wrenches: (6 c,) the predicted wrenches [f; m] of the active contacts,
        world frame, at each contact frame's origin, in ``layout.active_contacts``
        order.
    layout: the `DecisionLayout` of the active contacts.
    hqp: the cascade's `HqpResult` (per-level statuses and norms; per-level details
        only when solved with ``details=True``).
    quantities: the `WholeBodyQuantities` at (q, v).
    """
    tau: np.ndarray
    qdd: np.ndarray
    contact_wrenches: np.ndarray
    layout: DecisionLayout
    hqp: HqpResult
    quantities: object

    @property
    def warm_start(self) -> HqpWarmStart:
        """The working sets to seed the next solve with (same contact situation)."""
        return self.hqp.warm_start


def check_hierarchy_against_model(hierarchy: Hierarchy, model: WholeBodyModel,
                                  nominal_base_position=None) -> None:
    """Configuration-time errors (ValueError) for tasks whose data the model lacks:
    finite torque limits, finite joint position limits, a sole with a contact wrench
    cone, a base position reference for a posture task with a base position gain."""
    actuated = [model.plant.get_joint_actuator(i).joint().name()
                for i in model.plant.GetJointActuatorIndices()]
    if hierarchy.find(TorqueLimits) and not np.all(np.isfinite(model.torque_limit)):
        bad = [j for j, lim in zip(actuated, model.torque_limit) if not np.isfinite(lim)]
        raise ValueError(f"hierarchy {hierarchy.name!r} has torque limits but the model has no finite "
                         f"effort limit for {bad}")
    if hierarchy.find(JointAccelerationLimits):
        finite = np.isfinite(model.joint_position_lower) & np.isfinite(model.joint_position_upper)
        if not np.all(finite):
            bad = [j for j, ok in zip(actuated, finite) if not ok]
            raise ValueError(f"hierarchy {hierarchy.name!r} has joint acceleration limits but the model "
                             f"has no finite position limits for {bad}")
    for entry in hierarchy.find(FrictionCone):
        if entry.task.yaw_moment_bounds:
            for name, polygon in model.support_polygons.items():
                try:
                    yaw_moment_rows(polygon, entry.task.friction_coefficient)
                except ValueError as e:
                    raise ValueError(f"hierarchy {hierarchy.name!r}, task {entry.name!r}, contact "
                                     f"{name!r}: {e}") from None
    for entry in hierarchy.find(Posture):
        if np.any(np.asarray(entry.task.kp_base_position, dtype=float) != 0) and nominal_base_position is None:
            raise ValueError(f"task {entry.name!r} has a base position gain but no "
                             f"nominal_base_position was given")


class HierarchicalInverseDynamics:
    """Robot model + hierarchy -> τ at a state (Sect. II), outside any Drake system.

    Args:
        model: the `WholeBodyModel` (the controller's own plant and contacts).
        hierarchy: a `Hierarchy`, a preset name or a YAML path.
        formulation: "decomposed" (default, Eq. 14) or "full".
        solver_options: keyword arguments of `HierarchicalQpSolver`.

    Raises ValueError for a bad formulation, hierarchy or solver option. (The
    checks of the hierarchy against the model are `check_hierarchy_against_model`.)
    """

    def __init__(self, model: WholeBodyModel, hierarchy, formulation: str = DECOMPOSED,
                 solver_options: dict | None = None):
        self.model = model
        self.hierarchy: Hierarchy = load_hierarchy(hierarchy)
        DecisionLayout(formulation, 1, 0, ())  # validates the name
        self.formulation = formulation
        self.solver_options = dict(solver_options or {})
        HierarchicalQpSolver(1, **self.solver_options)  # bad options fail here, not in a solve
        # the decision layout of every contact subset (contact order), built once
        self._layouts = {subset: DecisionLayout(formulation, model.nv, model.num_actuators, subset)
                         for r in range(len(model.contact_names) + 1)
                         for subset in itertools.combinations(model.contact_names, r)}
        q_start = model.floating_joint.position_start()
        self._base_quaternion = slice(q_start, q_start + 4)
        self._base_translation = slice(q_start + 4, q_start + 7)
        # scratch, overwritten by every solve
        self._plant_context = model.create_scratch_context()
        self._solvers: dict = {}

    def fresh(self) -> "HierarchicalInverseDynamics":
        """A new instance with the same configuration and its own scratch."""
        return HierarchicalInverseDynamics(self.model, self.hierarchy, self.formulation,
                                           self.solver_options)

    def __deepcopy__(self, memo):
        return self.fresh()

    @property
    def contact_names(self) -> tuple:
        return self.model.contact_names

    def layout(self, active_contacts) -> DecisionLayout:
        """The decision layout of a contact set (a prebuilt one in contact order)."""
        active_contacts = tuple(active_contacts)
        layout = self._layouts.get(active_contacts)
        if layout is None:
            layout = DecisionLayout(self.formulation, self.model.nv, self.model.num_actuators,
                                    active_contacts)
        return layout

    def base_pose(self, q: np.ndarray):
        """(R_WB, p_WB) of the floating base at q (its quaternion normalised)."""
        return quaternion_to_rotation(q[self._base_quaternion]), q[self._base_translation].copy()

    def qp_solver(self, active_contacts) -> HierarchicalQpSolver:
        """The cascade (with its QP programs) of a contact situation."""
        active_contacts = tuple(active_contacts)
        solver = self._solvers.get(active_contacts)
        if solver is None:
            solver = self._solvers[active_contacts] = HierarchicalQpSolver(
                num_variables=self.layout(active_contacts).size, **self.solver_options)
        return solver

    def problem(self, q, v, references: ControlReferences, active_contacts=None) -> TaskProblem:
        """The TaskProblem at (q, v): the quantities, the layout and what the tasks read."""
        if active_contacts is None:
            active_contacts = self.model.contact_names
        quantities = self.model.compute(q, v, self._plant_context)
        layout = self.layout(active_contacts)
        base_rotation, base_position = self.base_pose(quantities.q)
        return TaskProblem(quantities, self.model, layout, references, base_position,
                           base_rotation)

    def solve(self, q, v, references: ControlReferences, active_contacts=None,
              warm_start: HqpWarmStart | None = None, *, details: bool = False,
              prepare: bool = False) -> InverseDynamicsSolution:
        """One hierarchical solve at (q, v) with ``active_contacts`` (default: all)
        carrying wrenches, seeded by ``warm_start`` (None, or the ``warm_start`` of an
        earlier solution; y does not depend on it). ``details``: keep the per-level
        results (`HqpResult.levels`). ``prepare``: first build (and run once) every QP
        program of this contact situation, so a control loop never pays for a build.

        ValueError for a bad state (sizes, NaN/inf, a quaternion far from unit norm)
        or non-finite rows (naming the level and task field)."""
        problem = self.problem(q, v, references, active_contacts)
        layout = problem.layout
        levels = build_levels(self.hierarchy, problem)
        solver = self.qp_solver(layout.active_contacts)
        if prepare:
            solver.prepare(levels)
        # build_levels writes well-formed levels: the solver only checks them for
        # NaN/inf (which still raises ValueError)
        result = solver.solve(levels, warm_start, validate=False, details=details)
        qdd, wrenches, tau = layout.split(result.y, problem.torque_map)
        return InverseDynamicsSolution(tau, qdd, wrenches, layout, result, problem.quantities)
