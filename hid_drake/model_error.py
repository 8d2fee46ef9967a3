"""Model error: the controller's model of the robot differs from the simulated robot.

The paper (Sect. IV-B) runs its controller on a CAD model that lacks the hoses, the
electronics and the joint friction of the real robot, and still predicts the measured
CoPs to about 2 cm. `ModelErrorConfig` reproduces that in simulation:

- the controller's plant gets wrong inertial parameters (`model_error_urdf`, a URDF
  rewrite like `hid_drake.robots.scaled_mass_urdf`): every link mass × ``mass_scale``
  (× ``link_mass_scales[link]`` where given), every rotational inertia about the link's
  CoM additionally × ``inertia_scale``, and the CoM of the links in ``com_offsets``
  moved by the given vector (link frame, m);
- the simulated robot gets unmodelled joint friction (`JointFriction`, a generalized
  force on every actuated joint): τ_f = −b v − μ_c tanh(v / v_s), viscous
  ``viscous_friction`` b [N m s/rad] and Coulomb ``coulomb_friction`` μ_c [N m],
  smoothed over ``coulomb_velocity_scale`` v_s [rad/s]. The controller knows nothing of it.

The dataclass defaults are a perfect model (no error); `ModelErrorConfig.documented()`
is the error of the model-error experiment (`hid_drake.experiments.model_error`), as
on the paper's robot the model is LIGHTER than the robot (its CAD model lacked the
hoses and the electronics): masses −10 %, inertias −13 % on top (−22 % in all), the
pelvis and torso CoMs 1 cm forward, friction 2 N m s/rad + 1 N m.
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types.
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["ModelErrorConfig", "model_error_urdf", "JointFriction"]


@dataclass
class ModelErrorConfig:
    """How the controller's model and the simulated robot differ (module docstring).

    mass_scale: every link mass (and, with it, inertia) of the controller's model × this.
    link_mass_scales: link name -> a further mass (and inertia) factor for that link.
    inertia_scale: every rotational inertia about the link CoM × this (mass unchanged).
    com_offsets: link name -> [x, y, z] m added to that link's CoM (link frame).
    viscous_friction: N m s/rad, unmodelled viscous friction of each actuated joint
        of the SIMULATED robot (on top of the URDF's joint damping).
    coulomb_friction: N m, unmodelled Coulomb friction of each actuated joint.
    coulomb_velocity_scale: rad/s, the tanh smoothing of the Coulomb friction
        (explicit in the 1 ms discrete plant: its slope μ_c / v_s must stay moderate).
    """
    mass_scale: float = 1.0
    link_mass_scales: dict[str, float] = field(default_factory=dict)
    inertia_scale: float = 1.0
    com_offsets: dict[str, list[float]] = field(default_factory=dict)
    viscous_friction: float = 0.0
    coulomb_friction: float = 0.0
    coulomb_velocity_scale: float = 0.05

    @classmethod
    def documented(cls) -> "ModelErrorConfig":
        """The experiment's error, a model lighter than the robot (the paper's CAD model
        without the hoses and electronics): masses −10 % (× 0.90), inertias × 0.87 on
        top, pelvis and torso CoM 1 cm forward, 2 N m s/rad viscous + 1 N m Coulomb
        joint friction in the simulated robot."""
        return cls(mass_scale=0.90, inertia_scale=0.87,
                   com_offsets={"pelvis": [0.01, 0.0, 0.0], "torso": [0.01, 0.0, 0.0]},
                   viscous_friction=2.0, coulomb_friction=1.0)

    @property
    def has_inertial_error(self) -> bool:
        return (self.mass_scale != 1.0 or self.inertia_scale != 1.0
                or any(s != 1.0 for s in self.link_mass_scales.values())
                or any(np.any(np.asarray(d) != 0.0) for d in self.com_offsets.values()))

    @property
    def has_friction(self) -> bool:
        return self.viscous_friction != 0.0 or self.coulomb_friction != 0.0

    def validate(self) -> None:
        """ValueError on non-positive scales, negative friction or a CoM offset that is
        not a finite 3-vector."""
        for name in ("mass_scale", "inertia_scale", "coulomb_velocity_scale"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"model_error.{name} must be a positive number, got {value}")
        for link, value in self.link_mass_scales.items():
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"model_error.link_mass_scales[{link!r}] must be a positive number, got {value}")
        for link, offset in self.com_offsets.items():
            d = np.asarray(offset, dtype=float)
            if d.shape != (3,) or not np.all(np.isfinite(d)):
                raise ValueError(f"model_error.com_offsets[{link!r}] must be 3 finite numbers (m), got {offset}")
        for name in ("viscous_friction", "coulomb_friction"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"model_error.{name} must be >= 0, got {value}")


def scale_urdf_inertial(inertial, mass_scale: float, inertia_scale: float = 1.0) -> None:
    """Scale one URDF ``<inertial>`` element in place: its mass by ``mass_scale``, its
    inertia (about the link CoM) by ``mass_scale * inertia_scale``."""
    mass = inertial.find("mass")
    if mass is not None:
        mass.set("value", repr(float(mass.get("value")) * mass_scale))
    inertia = inertial.find("inertia")
    if inertia is not None:
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            if inertia.get(key) is not None:
                inertia.set(key, repr(float(inertia.get(key)) * mass_scale * inertia_scale))


def model_error_urdf(urdf_text: str, error: ModelErrorConfig) -> str:
    """The URDF text with the inertial errors of ``error`` applied (module docstring).

    URDF inertias are about the link CoM in the <inertial> frame, so scaling them and
    moving the <origin> xyz (link frame) is exactly "mass × s, I_cm × s × k, CoM + d".
    ValueError if a link named in ``link_mass_scales`` or ``com_offsets`` has no
    <inertial> in the URDF.
    """
    error.validate()
    root = ET.fromstring(urdf_text)
    inertials = {link.get("name"): link.find("inertial") for link in root.iter("link")}
    for what in ("link_mass_scales", "com_offsets"):
        missing = [n for n in getattr(error, what) if inertials.get(n) is None]
        if missing:
            raise ValueError(f"model_error.{what}: no link with an <inertial> named {missing} "
                             f"(links: {sorted(n for n, i in inertials.items() if i is not None)})")
    for name, inertial in inertials.items():
        if inertial is None:
            continue
        scale_urdf_inertial(inertial, error.mass_scale * error.link_mass_scales.get(name, 1.0),
                            error.inertia_scale)
        if name in error.com_offsets:
            origin = inertial.find("origin")
            if origin is None:
                origin = ET.SubElement(inertial, "origin")
            xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
            origin.set("xyz", " ".join(repr(float(v)) for v in xyz + np.asarray(error.com_offsets[name], float)))
    return ET.tostring(root, encoding="unicode")


class JointFriction(LeafSystem):
    """Unmodelled joint friction of the simulated robot (`ModelErrorConfig`).

    τ_f,j = −b v_j − μ_c tanh(v_j / v_s) on every actuated joint j (zero on the floating
    base), as a generalized force for the plant's ``applied_generalized_force`` input.

    Input ports:
      plant_state (nq + nv): the plant's [q; v] (its state output).
    Output ports:
      generalized_force (nv) [N m, N]: τ_f in the plant's velocity layout (direct
        feedthrough: a function of the state input only).
    """

    def __init__(self, plant, error: ModelErrorConfig, model_instance=None):
        super().__init__()
        error.validate()
        nq, nv = plant.num_positions(), plant.num_velocities()
        actuators = (plant.GetJointActuatorIndices() if model_instance is None
                     else plant.GetJointActuatorIndices(model_instance))
        self._v_rows = np.array([plant.get_joint_actuator(a).joint().velocity_start() for a in actuators], int)
        self._nq, self._nv = nq, nv
        self._b, self._mu, self._vs = error.viscous_friction, error.coulomb_friction, error.coulomb_velocity_scale
        self.DeclareVectorInputPort("plant_state", nq + nv)
        self.DeclareVectorOutputPort("generalized_force", nv, self._calc)

    def friction(self, joint_velocity: np.ndarray) -> np.ndarray:
        """τ_f (n) [N m] for the actuated joints' velocities (actuator order)."""
        v = np.asarray(joint_velocity, float)
        return -self._b * v - self._mu * np.tanh(v / self._vs)

    def _calc(self, context, output: BasicVector) -> None:
        x = self.get_input_port().Eval(context)
        tau = np.zeros(self._nv)
        tau[self._v_rows] = self.friction(x[self._nq + self._v_rows])
        output.SetFromVector(tau)
