"""The two decision layouts of the paper (Sect. II-A and II-C).

*Full* layout (de Lasa et al., the paper's Eq. 3/4):
    y = [q̈ (nv); λ (6c); τ (n)],        size 2n + 6 + 6c  (nv = n + 6)
The actuated rows of the equations of motion, Eq. (12), stay in the hierarchy
as an equality task and τ is a decision variable.

*Decomposed* layout (the paper's contribution, Sect. II-C):
    y = [q̈ (nv); λ (6c)],               size n + 6 + 6c
τ is eliminated with Eq. (14),
    τ = M_u q̈ + N_u − J_{c,u}ᵀ λ,
so every task on τ is written through the affine map τ = T y + t₀ that
`torque_map` returns, and only the floating-base rows, Eq. (13), remain as
the physical constraint.

λ stacks one 6D wrench per *active* contact, in the order of
``active_contacts``; each wrench is [f; m] (force, then moment), applied at
the contact frame's origin and expressed in the world frame (the convention
of `hid_drake.model`).
"""

from __future__ import annotations

import numpy as np

FULL = "full"
DECOMPOSED = "decomposed"
FORMULATIONS = (FULL, DECOMPOSED)


class DecisionLayout:
    """Index bookkeeping for the decision vector y of one contact situation.

    Args:
        formulation: ``"full"`` or ``"decomposed"``.
        num_velocities: nv of the robot (n + 6).
        num_actuators: n.
        active_contacts: names of the contacts that carry a wrench, in order.
    """

    def __init__(self, formulation: str, num_velocities: int, num_actuators: int,
                 active_contacts: tuple[str, ...]):
        if formulation not in FORMULATIONS:
            raise ValueError(
                f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
        self.formulation = formulation
        self.num_velocities = int(num_velocities)
        self.num_actuators = int(num_actuators)
        self.active_contacts = tuple(active_contacts)
        nv, n, c = self.num_velocities, self.num_actuators, len(self.active_contacts)
        self.qdd = slice(0, nv)
        self.wrench = slice(nv, nv + 6 * c)
        if formulation == FULL:
            self.tau = slice(nv + 6 * c, nv + 6 * c + n)
            self.size = nv + 6 * c + n
        else:
            self.tau = None
            self.size = nv + 6 * c
        self._contact_slices = {
            name: slice(nv + 6 * i, nv + 6 * (i + 1))
            for i, name in enumerate(self.active_contacts)}

    @property
    def is_full(self) -> bool:
        return self.formulation == FULL

    @property
    def num_contacts(self) -> int:
        return len(self.active_contacts)

    def contact_slice(self, name: str) -> slice:
        """Columns of y that hold the wrench [f; m] of contact ``name``."""
        return self._contact_slices[name]

    def torque_map(self, quantities, actuated_rows: np.ndarray,
                   contact_jacobian: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(T, t₀) with τ = T y + t₀.

        Full layout: τ is a variable, T = [0 0 I], t₀ = 0.
        Decomposed layout: Eq. (14), T = [M_u, −J_{c,u}ᵀ], t₀ = N_u.
        ``contact_jacobian``: J_c of ``active_contacts`` when the caller has it
        stacked already (else it is stacked here).
        """
        n = self.num_actuators
        T = np.zeros((n, self.size))
        if self.is_full:
            T[:, self.tau] = np.eye(n)
            return T, np.zeros(n)
        T[:, self.qdd] = quantities.M_actuated
        if self.num_contacts:
            Jc = contact_jacobian
            if Jc is None:
                Jc = quantities.stacked_contact_jacobian(self.active_contacts)
            np.negative(Jc[:, actuated_rows].T, out=T[:, self.wrench])
        return T, quantities.N_actuated.copy()

    def split(self, y: np.ndarray, torque_map) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q̈, λ, τ) from a solution y; ``torque_map`` is `torque_map`'s (T, t₀)
        (τ = T y + t₀, Eq. 14 in the decomposed layout)."""
        if self.is_full:
            tau = y[self.tau]
        else:
            T, t0 = torque_map
            tau = T @ y + t0
        return y[self.qdd], y[self.wrench], tau
