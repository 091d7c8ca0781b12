"""The end-to-end product: point-cloud I/O, back-projection of shape edits, ``EditPipeline`` and the
``edit_pointcloud`` / ``pointcloud_analogy`` commands."""
from .backproject import EditSummary, backproject
from .edit_pipeline import EditPipeline, EditResult
from segmentation.point_io import PointCloud, PointCloudError, read_cloud, write_cloud

__all__ = ["EditPipeline", "EditResult", "EditSummary", "PointCloud", "PointCloudError", "backproject",
           "read_cloud", "write_cloud"]
