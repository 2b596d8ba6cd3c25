"""Control methods: device state + robot state -> mixed-frame twist.

Importing this package registers the built-in controllers in
:data:`hitl_study.registry.CONTROLLERS`; plugins register through the ``hitl_study.controllers``
entry-point group. Build one with :func:`make_controller`.
"""

from hitl_study.control.base import (
    ANGULAR_CAP,
    DOFS,
    LINEAR_CAP,
    Controller,
    ControllerConfig,
    describe_controllers,
    make_controller,
    param,
)
from hitl_study.control.cartesian import CartesianConfig, CartesianController
from hitl_study.control.point_and_go import PointAndGoConfig, PointAndGoController
from hitl_study.control.shared import (
    SharedOrientationConfig,
    SharedOrientationController,
    orientation_error,
    orientation_law,
)
from hitl_study.control.policy_shared import (
    HitlDController,
    HitlHgdController,
    PolicySharedConfig,
    PolicySharedController,
)
from hitl_study.control.oracle import HitlOracleConfig, HitlOracleController, PlanOrientation
from hitl_study.control.six_dof import SixDofConfig, SixDofController
from hitl_study.control.sources import FixedOrientation, HoldOrientation, OrientationSource

__all__ = [
    "ANGULAR_CAP", "DOFS", "LINEAR_CAP", "CartesianConfig", "CartesianController", "Controller",
    "ControllerConfig", "FixedOrientation", "HitlDController", "HitlHgdController",
    "HitlOracleConfig", "HitlOracleController", "PlanOrientation",
    "PolicySharedConfig", "PolicySharedController", "HoldOrientation", "OrientationSource",
    "PointAndGoConfig", "PointAndGoController", "SharedOrientationConfig",
    "SharedOrientationController", "SixDofConfig", "SixDofController", "describe_controllers",
    "make_controller", "orientation_error", "orientation_law", "param",
]
