"""Stage-1 tasks, registered in :data:`hitl_study.registry.TASKS` when imported."""

from hitl_study.sim.tasks import pour, scoop, screwdriver, shape_match, unstack  # noqa: F401  (registration)
from hitl_study.sim.tasks.base import Task, TaskStatus

__all__ = ["Task", "TaskStatus"]
