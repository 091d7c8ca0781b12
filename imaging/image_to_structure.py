"""Image -> part hierarchy: the image encoder's code decoded by the frozen StructureNet.

``ImageToStructure.from_pretrained()`` loads the bundled encoder (``imaging/weights/
image_encoder.pt``) and the StructureNet its codes belong to (the name stored in the encoder's
checkpoint; a different SHA-256 of those weights than at training time gives a warning).
``predict(image)`` takes a path or an array of any size (grey, RGB, RGBA composited on white),
crops the object by its difference to the border colour (``image_io.crop_to_foreground``),
resizes it to the encoder's input and decodes the predicted code into a ``Shape``.
"""
from __future__ import annotations

import os
import warnings
from typing import Sequence

import numpy as np
import torch

from structedit.errors import InputError
from structedit.shape import Shape

from .dataset import ShapeCodec
from .encoder import ImageEncoder, file_digest, images_to_tensor, load_encoder, prepare_image
from .image_io import ImageInput


class ImageToStructure:
    """An image encoder and the StructureNet decoder of its latent space."""

    def __init__(self, encoder: ImageEncoder, structurenet: ShapeCodec):
        self.encoder = encoder.eval()
        self.structurenet = structurenet

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None,
                        structurenet: ShapeCodec | str | os.PathLike | None = None) -> "ImageToStructure":
        """Encoder weights by bundled name or path (default ``image_encoder``); the StructureNet is
        the one named in the checkpoint unless ``structurenet`` (a model, name or path) is given."""
        from structedit.model_structurenet import StructureNet
        from structedit.pretrained import resolve_checkpoint

        encoder, meta = load_encoder(name_or_path)
        if structurenet is None or isinstance(structurenet, (str, os.PathLike)):
            target = meta.get("target", {})
            name = structurenet if structurenet is not None else target.get("structurenet", "structurenet_ae")
            path = resolve_checkpoint(name)
            if target.get("sha256") not in (None, file_digest(path)):  # named or by default: codes of another model
                warnings.warn(f"the image encoder was trained for other StructureNet weights than {path} "
                              f"({target.get('structurenet', 'unknown')}); its predictions will be poor until it is "
                              "retrained for them", stacklevel=2)
            structurenet = StructureNet.from_pretrained(path)
            latent = structurenet.config.feature_size
            if latent != encoder.config.latent_dim:
                raise InputError(f"the image encoder predicts codes of {encoder.config.latent_dim} numbers and the "
                                 f"StructureNet {path} reads codes of {latent}: name the StructureNet it was trained for")
        return cls(encoder, structurenet)

    def to(self, device: torch.device | str) -> "ImageToStructure":
        """Move the encoder and the StructureNet to ``device`` (in place; returns self)."""
        self.encoder.to(device)
        self.structurenet.to(device)
        return self

    @property
    def image_size(self) -> int:
        return self.encoder.config.image_size

    def prepare(self, images: Sequence[ImageInput]) -> torch.Tensor:
        """Paths or arrays -> (B, 3, S, S) float encoder input (cropped, resized); InputError for no
        images, or one that shows nothing (every pixel one colour)."""
        if isinstance(images, (str, os.PathLike, np.ndarray)) or not len(images):
            raise InputError("expected a list of one or more images (paths or arrays)")
        return images_to_tensor(np.stack([prepare_image(im, self.image_size) for im in images]))

    @torch.no_grad()
    def encode(self, images: Sequence[ImageInput]) -> torch.Tensor:
        """Paths or arrays -> (B, D) StructureNet codes."""
        return self.encoder(self.prepare(images).to(next(self.encoder.parameters()).device))

    def predict_batch(self, images: Sequence[ImageInput]) -> list[Shape]:
        """One decoded ``Shape`` per image."""
        return self.structurenet.decode(self.encode(images))

    def predict(self, image: ImageInput) -> Shape:
        """A path or (H, W[, C]) array -> the decoded ``Shape``."""
        return self.predict_batch([image])[0]
