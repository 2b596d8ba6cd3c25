"""hitl_study: run and analyse within-subject user studies of robot teleoperation methods."""

__version__ = "0.1.0"
