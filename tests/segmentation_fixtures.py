"""Shared fixtures of the segmentation tests: synthetic shapes, clean clouds and a tiny network."""
from __future__ import annotations

import dataclasses

import pytest

from segmentation.clouds import CloudConfig
from structedit.synthetic import SourceParams, build_shape
from structedit.synthetic.variants import encode_variant

PARAMS = SourceParams(leg_width=0.05, leg_height=0.3, seat_width=0.7, seat_depth=0.6, seat_height=0.05,
                      back_height=0.4, back_width=0.65, back_depth=0.05)
CLEAN = CloudConfig(n_points=2048, missing_prob=0.0, noise_max=0.0, outlier_max_fraction=0.0, yaw_max=0.0,
                    scale_range=(1.0, 1.0), shift_max=0.0, density=0.0)


def chair(back: int = 1, leg: int = 0, stretcher: int = 1, arm: int = 1, kind: str = "chair"):
    """A synthetic shape with the given variant sub-indices (default: the largest chair tree)."""
    return build_shape(kind, PARAMS, encode_variant({"back": back, "leg": leg, "stretcher": stretcher, "arm": arm}))


def clean_config(**changes) -> CloudConfig:
    """Clouds without noise, holes, outliers or transform (labels exactly on the part surfaces)."""
    return dataclasses.replace(CLEAN, **changes)


def tiny_model(seed: int = 0, n_points: int = 256):
    """A randomly initialised tiny network (hidden sizes 8-16) in eval mode."""
    import torch

    from segmentation.network import PartSegNet
    from segmentation.train import tiny_config

    torch.manual_seed(seed)
    return PartSegNet(tiny_config(n_points=n_points)).eval()


def write_tiny_synth(folder, sources: int = 2, kinds=("stool",)):
    """A small `structedit synth` folder (one train and one test source by default)."""
    from structedit.synthetic.writer import write_dataset

    write_dataset(folder, sources=sources, seed=0, kinds=list(kinds), workers=1, progress=False)
    return folder


@pytest.fixture
def one_thread():
    """Run a test on one torch thread (two threads on a shared 2-core machine spin and crawl)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
