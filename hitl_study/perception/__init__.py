"""Point-cloud processing and the HGD constraint state (no simulator imports)."""

from hitl_study.perception.hgd import alignment_error, constraint_vector
from hitl_study.perception.pointcloud import (
    centroids, crop_box, farthest_point_sample, farthest_point_sample_numpy, hgd_downsample,
    voxel_downsample,
)

__all__ = [
    "alignment_error", "centroids", "constraint_vector", "crop_box", "farthest_point_sample",
    "farthest_point_sample_numpy", "hgd_downsample", "voxel_downsample",
]
