"""Point-cloud part segmentation: labelled training clouds, a PartNet-style detection-by-segmentation
network, instances -> oriented boxes -> part hierarchy, and PartNet's metrics.

``PartSegmenter.from_pretrained().segment(points) -> SegmentationResult`` (imported lazily, so
``import segmentation`` stays light).
"""
from __future__ import annotations

__all__ = ["PartSegmenter", "SegmentationResult"]


def __getattr__(name: str):
    if name in __all__:
        from . import segmenter

        return getattr(segmenter, name)
    raise AttributeError(f"module 'segmentation' has no attribute {name!r}")
