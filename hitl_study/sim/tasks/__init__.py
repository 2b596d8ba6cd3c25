"""The stage-1 and stage-2 tasks, registered in :data:`hitl_study.registry.TASKS` when imported."""

from hitl_study.sim.tasks import (  # noqa: F401  (registration)
    pick_place, pour, recycle, scoop, screwdriver, shape_match, unstack)
from hitl_study.sim.tasks.base import Task, TaskStatus

__all__ = ["Task", "TaskStatus"]
