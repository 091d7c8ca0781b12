"""The end-to-end product: back-projection of shape edits, ``EditPipeline`` and the
``edit_pointcloud`` / ``pointcloud_analogy`` commands (point-cloud and mesh I/O is
``segmentation.point_io``, re-exported here)."""
from segmentation.point_io import PointCloud, PointCloudError, read_cloud, write_cloud
from segmentation.recogniser import NotFurnitureError

from .backproject import EditSummary, backproject
from .edit_pipeline import EditPipeline, EditResult

__all__ = ["EditPipeline", "EditResult", "EditSummary", "NotFurnitureError", "PointCloud", "PointCloudError",
           "backproject", "read_cloud", "write_cloud"]
