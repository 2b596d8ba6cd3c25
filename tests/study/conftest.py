"""Fixtures of the study-core tests: names of their own in the registries, small protocols."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import pytest
from pydantic import Field

from hitl_study.registry import CONTROLLERS, TASKS

TEST_CONTROLLERS = ("core_alpha", "core_beta", "core_gamma")
TEST_TASKS = ("core_reach", "core_place")


class SignatureOfATask:
    """What the registry checks of a task class, its constructor's parameters (those of
    ``hitl_study.sim.tasks.base.Task``), for the core install, which has no simulator."""

    def __init__(self, reset_on_drop: bool = True,
                 stuck_after_s: Annotated[float, Field(gt=0, le=600)] = 2.0) -> None:
        self.reset_on_drop, self.stuck_after_s = reset_on_drop, stuck_after_s


def register_stand_in_names(controllers=TEST_CONTROLLERS, tasks=TEST_TASKS) -> None:
    """Real components under names of their own: a protocol is checked against them (params,
    signature) before a session, and the session records their resolved configs; the stand-in
    apparatus never builds them. On the core install (no ``sim`` extra) a task's signature
    stands in for the task class."""
    from hitl_study.control import CartesianController

    try:
        from hitl_study.sim.tasks.unstack import Unstack as task_class
    except ModuleNotFoundError:
        task_class = SignatureOfATask
    for name in controllers:
        if name not in CONTROLLERS:
            CONTROLLERS.add(name, CartesianController)
    for name in tasks:
        if name not in TASKS:
            TASKS.add(name, task_class)


_register = register_stand_in_names


@pytest.fixture(autouse=True)
def core_names():
    _register()
    yield


PROTOCOL = """\
study: core_test
methods:
  - controller: core_alpha
  - controller: core_beta
  - controller: core_gamma
tasks:
  - task: core_reach
  - task: core_place
trials_per_block: 2
familiarization_s: 1
trial_timeout_s: 20
forms:
  after_block: [likert_teleop]
  after_method: [sus]
"""


@pytest.fixture
def protocol_file(tmp_path: Path) -> Path:
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL)
    return path
