"""Control methods: device state + robot state -> mixed-frame twist.

Importing this package registers the built-in controllers in
:data:`hitl_study.registry.CONTROLLERS` and the orientation sources in
:data:`hitl_study.registry.SOURCES`; plugins register through the ``hitl_study.controllers`` and
``hitl_study.sources`` entry-point groups. Build a controller with :func:`make_controller`.
"""

from hitl_study.control.base import (
    ANGULAR_CAP,
    DOFS,
    LINEAR_CAP,
    Controller,
    ControllerConfig,
    describe_controllers,
    make_controller,
)
from hitl_study.control.cartesian import CartesianConfig, CartesianController
from hitl_study.control.point_and_go import PointAndGoConfig, PointAndGoController
from hitl_study.control.shared import (
    SharedLawConfig,
    SharedMethod,
    SharedOrientationConfig,
    SharedOrientationController,
    orientation_error,
    orientation_law,
)
from hitl_study.control.sources import (
    FixedOrientation,
    HoldOrientation,
    OrientationSource,
    SourceType,
)
from hitl_study.control.policy_source import PolicyMethodConfig, PolicySource, PolicySourceConfig
from hitl_study.control.oracle import HitlOracleConfig, PlanOrientation, PlanSourceConfig
from hitl_study.control.six_dof import SixDofConfig, SixDofController

__all__ = [
    "ANGULAR_CAP", "DOFS", "LINEAR_CAP", "CartesianConfig", "CartesianController", "Controller",
    "ControllerConfig", "FixedOrientation", "HitlOracleConfig", "HoldOrientation",
    "OrientationSource", "PlanOrientation", "PlanSourceConfig", "PointAndGoConfig",
    "PointAndGoController", "PolicyMethodConfig", "PolicySource", "PolicySourceConfig",
    "SharedLawConfig", "SharedMethod", "SharedOrientationConfig", "SharedOrientationController",
    "SixDofConfig", "SixDofController", "SourceType", "describe_controllers", "make_controller",
    "orientation_error", "orientation_law",
]
