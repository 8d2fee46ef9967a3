"""Whole-body quantities (M, N, Eq. 12/13 split, contact Jacobians, CoM,
centroidal momentum H_G and Hdot_G v, Eq. 19) from a Drake MultibodyPlant.

See :mod:`hid_drake.model.whole_body_model` for the math and conventions.
"""

from hid_drake.model.quantities import ContactKinematics, WholeBodyQuantities
from hid_drake.model.whole_body_model import WholeBodyModel, skew, validate_support_polygon

__all__ = [
    "ContactKinematics",
    "WholeBodyModel",
    "WholeBodyQuantities",
    "skew",
    "validate_support_polygon",
]
