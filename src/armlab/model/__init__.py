"""The two-link arm model: parameters, dynamics, kinematics and the regressor.

See :class:`armlab.model.arm.TwoLinkArm` for the equation of motion and the conventions
(joint axis last, SI units, angles in rad).
"""

from armlab.model.arm import TwoLinkArm

__all__ = ["TwoLinkArm"]
