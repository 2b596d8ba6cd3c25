"""HITL-D's observation is the same whichever arm meshes draw the scene: the self-filter drops the
arm's points, and the objects' points do not change (tests/sim/test_meshes.py). So checkpoints trained
on full-mesh observations see, at the home pose, exactly what they saw in training."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hitl_study.policy import keys as K
from hitl_study.policy.bench import labelled_observation
from hitl_study.policy.presets import make_config
from hitl_study.sim.camera import STUDY_CAMERA
from hitl_study.sim.scene import TaskScene


def _observation(task: str, arm_meshes: str, config) -> np.ndarray:
    width, height = config.camera_size
    camera = dataclasses.replace(STUDY_CAMERA, width=width, height=height)
    with TaskScene(task, seed=0, camera=camera, arm_meshes=arm_meshes) as scene:
        return labelled_observation(config, scene)[0][K.OBS_POINT_CLOUD]


@pytest.mark.parametrize("task", ["unstack", "screwdriver", "shape_match"])
def test_hitl_d_observation_is_identical_with_full_and_decimated_arm(task):
    config = make_config("hitl_d")
    assert np.array_equal(_observation(task, "full", config), _observation(task, "decimated", config))
