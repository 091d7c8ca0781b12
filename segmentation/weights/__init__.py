"""Bundled segmenter weights (``segmenter.pt``, made by ``python -m segmentation.train``)."""
