"""The recorded signals of one balance run (the data behind Fig. 4 and the summary metrics).

Filled by the experiment after simulation from Drake ``VectorLogSink`` s; plain numpy, no
Drake types, so metrics and plots can be computed from a saved ``.npz`` alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["BalanceLog"]


@dataclass
class BalanceLog:
    """Time series of a balance experiment (T samples, c contacts, n actuators).

    Attributes (SI units; world frame W: Drake's x forward, y left, z up):
      time: (T,) [s].
      com: (T, 3) CoM position, ground truth [m].
      com_reference: (T, 3) desired CoM position [m].
      momentum: (T, 6) centroidal momentum [h_lin; h_ang] about the CoM (Eq. 16 order)
        [kg m/s; kg m^2/s].
      cop_measured: contact name → (T, 2) CoP in the sole frame [m], NaN when unloaded.
      cop_predicted: contact name → (T, 2) CoP predicted by the controller, sole frame.
      sole_position: contact name → (T, 3) sole-frame origin in W [m].
      sole_rotation: contact name → (T, 3, 3) R_WS.
      support_polygon: contact name → (k, 2) CCW polygon in the sole frame [m].
      pelvis_height: (T,) floating-base z [m].
      joint_torque: (T, n) applied joint torques [N m] (the station's true_joint_torque:
        with hydraulics what the actuators deliver, with ideal actuation the command).
      torque_limit: (n,) |τ| limits [N m].
      controller_tick_s: (K,) wall-clock time of each controller tick [s].
      pushes: list of (start [s], duration [s], force_world (3,) [N]); ``Push`` objects
        are accepted and converted.
      contact_names: contact order (defaults to the keys of support_polygon).
      joint_torque_command: (T, n) the controller's torque command [N m], or None.
      joint_names: (n,) actuated joint names, actuator order (the columns of the torques).
      base_velocity_true, base_velocity_estimated: (T, 3) floating-base origin velocity in
        world [m/s], true and as estimated; None without an estimator.
      base_orientation_error: (T,) angle of R_est R_trueᵀ of the floating base [rad];
        None without an estimator.
    """

    time: np.ndarray
    com: np.ndarray
    com_reference: np.ndarray
    momentum: np.ndarray
    cop_measured: dict[str, np.ndarray]
    cop_predicted: dict[str, np.ndarray]
    sole_position: dict[str, np.ndarray]
    sole_rotation: dict[str, np.ndarray]
    support_polygon: dict[str, np.ndarray]
    pelvis_height: np.ndarray
    joint_torque: np.ndarray
    torque_limit: np.ndarray
    controller_tick_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pushes: list = field(default_factory=list)
    contact_names: tuple[str, ...] = ()
    joint_torque_command: np.ndarray | None = None
    joint_names: tuple[str, ...] = ()
    base_velocity_true: np.ndarray | None = None
    base_velocity_estimated: np.ndarray | None = None
    base_orientation_error: np.ndarray | None = None

    def __post_init__(self):
        self.time = np.asarray(self.time, dtype=float).reshape(-1)
        T = self.time.shape[0]

        def arr(x, shape, what):
            a = np.asarray(x, dtype=float)
            if a.shape != shape:
                raise ValueError(f"BalanceLog.{what}: expected shape {shape}, got {a.shape}")
            return a

        self.com = arr(self.com, (T, 3), "com")
        self.com_reference = arr(self.com_reference, (T, 3), "com_reference")
        self.momentum = arr(self.momentum, (T, 6), "momentum")
        self.pelvis_height = arr(self.pelvis_height, (T,), "pelvis_height")
        self.joint_torque = np.asarray(self.joint_torque, dtype=float)
        if self.joint_torque.ndim != 2 or self.joint_torque.shape[0] != T:
            raise ValueError(f"BalanceLog.joint_torque: expected (T={T}, n), got "
                             f"{self.joint_torque.shape}")
        n = self.joint_torque.shape[1]
        self.torque_limit = arr(self.torque_limit, (n,), "torque_limit")
        self.controller_tick_s = np.asarray(self.controller_tick_s, dtype=float).reshape(-1)
        if self.joint_torque_command is not None:
            self.joint_torque_command = arr(self.joint_torque_command, (T, n), "joint_torque_command")
        self.joint_names = tuple(str(j) for j in self.joint_names)
        if self.joint_names and len(self.joint_names) != n:
            raise ValueError(f"BalanceLog.joint_names: expected {n} names, got {len(self.joint_names)}")
        estimator = (self.base_velocity_true, self.base_velocity_estimated, self.base_orientation_error)
        if any(x is not None for x in estimator):
            if any(x is None for x in estimator):
                raise ValueError("BalanceLog: base_velocity_true, base_velocity_estimated and "
                                 "base_orientation_error go together")
            self.base_velocity_true = arr(self.base_velocity_true, (T, 3), "base_velocity_true")
            self.base_velocity_estimated = arr(self.base_velocity_estimated, (T, 3), "base_velocity_estimated")
            self.base_orientation_error = arr(self.base_orientation_error, (T,), "base_orientation_error")
        if not self.contact_names:
            self.contact_names = tuple(self.support_polygon.keys())
        self.contact_names = tuple(self.contact_names)
        for name in self.contact_names:
            self.support_polygon[name] = np.asarray(self.support_polygon[name], dtype=float)
            if self.support_polygon[name].ndim != 2 or self.support_polygon[name].shape[1] != 2:
                raise ValueError(f"BalanceLog.support_polygon[{name!r}] must be (k, 2)")
            for what, d, shape in (("cop_measured", self.cop_measured, (T, 2)),
                                   ("cop_predicted", self.cop_predicted, (T, 2)),
                                   ("sole_position", self.sole_position, (T, 3)),
                                   ("sole_rotation", self.sole_rotation, (T, 3, 3))):
                if name not in d:
                    raise ValueError(f"BalanceLog.{what} has no entry for {name!r}")
                d[name] = arr(d[name], shape, f"{what}[{name!r}]")
        pushes = []
        for p in self.pushes:  # (start, duration, force) tuples or systems.Push objects
            if hasattr(p, "start_time"):
                p = (p.start_time, p.duration, p.force_world)
            s, d, f = p
            pushes.append((float(s), float(d), np.asarray(f, dtype=float).reshape(3)))
        self.pushes = pushes

    _OPTIONAL_ARRAYS = ("joint_torque_command", "base_velocity_true", "base_velocity_estimated",
                        "base_orientation_error")

    @property
    def num_samples(self) -> int:
        return self.time.shape[0]

    # -- persistence ----------------------------------------------------------------

    def save_npz(self, path) -> Path:
        path = Path(path)
        data = {
            "time": self.time, "com": self.com, "com_reference": self.com_reference,
            "momentum": self.momentum, "pelvis_height": self.pelvis_height,
            "joint_torque": self.joint_torque, "torque_limit": self.torque_limit,
            "controller_tick_s": self.controller_tick_s,
            "contact_names": np.array(self.contact_names, dtype=str),
            "pushes": np.array([[s, d, *f] for s, d, f in self.pushes],
                               dtype=float).reshape(-1, 5),
            "joint_names": np.array(self.joint_names, dtype=str),
        }
        for name in self._OPTIONAL_ARRAYS:
            if getattr(self, name) is not None:
                data[name] = getattr(self, name)
        for i, name in enumerate(self.contact_names):
            for what in ("cop_measured", "cop_predicted", "sole_position", "sole_rotation",
                         "support_polygon"):
                data[f"{what}__{i}"] = getattr(self, what)[name]
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **data)
        return path

    @classmethod
    def load_npz(cls, path) -> "BalanceLog":
        with np.load(Path(path), allow_pickle=False) as z:
            names = tuple(str(n) for n in z["contact_names"])
            per = {what: {name: z[f"{what}__{i}"] for i, name in enumerate(names)}
                   for what in ("cop_measured", "cop_predicted", "sole_position",
                                "sole_rotation", "support_polygon")}
            pushes = [(row[0], row[1], row[2:5]) for row in z["pushes"]]
            optional = {name: z[name] for name in cls._OPTIONAL_ARRAYS if name in z.files}
            joint_names = tuple(str(j) for j in z["joint_names"]) if "joint_names" in z.files else ()
            return cls(time=z["time"], com=z["com"], com_reference=z["com_reference"],
                       momentum=z["momentum"], pelvis_height=z["pelvis_height"],
                       joint_torque=z["joint_torque"], torque_limit=z["torque_limit"],
                       controller_tick_s=z["controller_tick_s"], pushes=pushes,
                       contact_names=names, joint_names=joint_names, **optional, **per)
