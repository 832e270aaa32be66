"""Joint references for the two-link arm: ``t -> (q, qd, qdd)``.

Every reference is a :class:`Reference` whose :meth:`~Reference.evaluate` takes a 1-D
array of times (s) and returns the angles (rad), rates (rad/s) and accelerations (rad/s^2),
each of shape ``(len(t), 2)``, with exact derivatives.

=====================  ==============  ===============================================
class                  ``kind``        what
=====================  ==============  ===============================================
ExpressionReference    ``expression``  ``q1(t)``, ``q2(t)`` as expressions (:mod:`armlab.expr`)
Setpoint               ``setpoint``    constant angles
Step                   ``step``        a set-point that changes at ``t_step``
QuinticMove            ``quintic``     minimum-jerk point-to-point move
CartesianPath          ``cartesian``   tip path ``x(t)``, ``y(t)`` through inverse kinematics
=====================  ==============  ===============================================

:func:`reference_from_dict` builds any of them from its ``to_dict()`` description.
:data:`THESIS_SLOW` and :data:`THESIS_FAST` are the references of thesis eqs. 6.1-6.4.
"""

from armlab.trajectory.cartesian import CartesianPath
from armlab.trajectory.expression import THESIS_FAST, THESIS_SLOW, ExpressionReference
from armlab.trajectory.quintic import QuinticMove
from armlab.trajectory.reference import REFERENCE_KINDS, Reference, reference_from_dict
from armlab.trajectory.setpoint import Setpoint, Step

__all__ = [
    "REFERENCE_KINDS",
    "THESIS_FAST",
    "THESIS_SLOW",
    "CartesianPath",
    "ExpressionReference",
    "QuinticMove",
    "Reference",
    "Setpoint",
    "Step",
    "reference_from_dict",
]
