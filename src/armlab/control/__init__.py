"""Controllers: the interface, the registry and one module per controller.

>>> from armlab.control import make_controller
>>> smc = make_controller("smc", K=(17, 15), switch="sign")
"""

from armlab.control.base import (
    Controller,
    available,
    controller_class,
    make_controller,
    register,
)
from armlab.control.computed_torque import ComputedTorque
from armlab.control.pd_gravity import PDGravity
from armlab.control.smc import SlidingModeController

__all__ = [
    "Controller",
    "ComputedTorque",
    "PDGravity",
    "SlidingModeController",
    "available",
    "controller_class",
    "make_controller",
    "register",
]
