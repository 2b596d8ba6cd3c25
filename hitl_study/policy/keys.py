"""Key names of policy observations and of the demonstration dataset (one place, no literals)."""

from __future__ import annotations

# policy observation / training sample
OBS_POINT_CLOUD = "point_cloud"
OBS_STATE = "state"
ACTION = "action"

# demonstration dataset (zarr): arrays under ``data/``, episode bounds under ``meta/``
DATA_GROUP = "data"
META_GROUP = "meta"
POINT_CLOUD = "point_cloud"
POINT_LABELS = "point_labels"
EE_POSITION = "ee_position"
EE_QUATERNION = "ee_quaternion"
GRIPPER = "gripper"
JOINT_POSITIONS = "joint_positions"
CENTROIDS = "centroids"
TIME_S = "time_s"
EPISODE_ENDS = "episode_ends"

# dataset attributes
ATTR_FORMAT = "format"
ATTR_FORMAT_VERSION = "format_version"
ATTR_PROVENANCE = "provenance"
ATTR_PROMPTS = "prompts"
ATTR_TASK_OBJECTS = "task_objects"
ATTR_POINT_LABEL_PROMPTS = "point_label_prompts"
ATTR_CAMERA_TO_BASE = "camera_to_base"
ATTR_CHECKSUMS = "checksums"  # array path -> SHA-256 of its values (format version 2)

# prompts (dataset keys) whose points are the robot itself: HITL-D's self-filter drops them
ROBOT_PROMPT = "robot"
ROBOT_PROMPT_KEYS = (ROBOT_PROMPT, "gripper", "forearm_marker")
