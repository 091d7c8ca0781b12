"""Hand-made shapes for the imaging tests (synthetic taxonomy, identity rotations)."""
from __future__ import annotations

import numpy as np

from structedit.shape import Part, Shape

IDENTITY = [1.0, 0.0, 0.0, 0.0]


def box(center, size) -> np.ndarray:
    return np.array([*center, *size, *IDENTITY], dtype=np.float64)


def tiny_chair(leg: float = 0.5, back: float = 0.5) -> Shape:
    """A seat, four legs of height ``leg`` and a slab back of height ``back``."""
    seat = Part("chair_seat", box([0, 0, 0], [0.8, 0.08, 0.8]))
    legs = [Part("leg", box([x, -0.04 - leg / 2, z], [0.06, leg, 0.06])) for x in (-0.35, 0.35) for z in (-0.35, 0.35)]
    base = Part("chair_base", box([0, -0.04 - leg / 2, 0], [0.76, leg, 0.76]), legs)
    slab = Part("back_single_surface", box([0, 0.04 + back / 2, -0.36], [0.8, back, 0.08]))
    surface = Part("back_surface", slab.box.copy(), [slab])
    chair_back = Part("chair_back", slab.box.copy(), [surface])
    root = Part("chair", box([0, (back - leg) / 2, 0], [0.8, 0.08 + leg + back, 0.8]), [chair_back, base, seat])
    return Shape(root)


def single_box_shape(center, size) -> Shape:
    """A chair that is one seat box."""
    seat = Part("chair_seat", box(center, size))
    return Shape(Part("chair", box(center, size), [seat]))


def tiny_structurenet(feature: int = 16):
    """A randomly initialised StructureNet AE of the synthetic taxonomy (fixed seed)."""
    import torch

    from structedit.model_structurenet import StructureNet, StructureNetConfig

    torch.manual_seed(0)
    return StructureNet(StructureNetConfig(feature_size=feature, hidden_size=feature, variational=False)).eval()


def tiny_encoder(latent_dim: int = 16, image_size: int = 32):
    from imaging.encoder import EncoderConfig, ImageEncoder

    return ImageEncoder(EncoderConfig(image_size=image_size, channels=(8, 8, 16), hidden=16, latent_dim=latent_dim,
                                      groups=4))
