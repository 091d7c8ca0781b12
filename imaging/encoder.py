"""A small CNN mapping an image to a code in the latent space of a frozen StructureNet.

As StructureNet's authors did for point clouds (regress the frozen autoencoder's code), the network
regresses the latent mean mu of the StructureNet autoencoder; it predicts the code standardised per
dimension by the training codes' mean and std (kept as buffers), and ``forward`` undoes that.
Architecture (a choice; the paper gives none): stride-2 conv blocks with GroupNorm and ReLU, the
first block one conv, the others two; global average pooling; a two-layer MLP head.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from structedit.pretrained import ConfigDict, checkpoint_dict, load_checkpoint, save_checkpoint

from .image_io import ImageInput, crop_to_foreground, load_photo

DEFAULT_WEIGHTS = "image_encoder"


@dataclass
class EncoderConfig(ConfigDict):
    image_size: int = 96  # input side in pixels (images are cropped and resized to it)
    channels: tuple[int, ...] = (24, 32, 48, 64, 96, 128)  # one stride-2 block per entry
    hidden: int = 256  # width of the MLP head
    latent_dim: int = 128  # StructureNet code size
    groups: int = 8  # GroupNorm groups (must divide every channel count)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "EncoderConfig":
        config = super().from_dict(data)
        config.channels = tuple(config.channels)
        return config


def _conv(cin: int, cout: int, stride: int, groups: int) -> list[nn.Module]:
    return [nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.GroupNorm(groups, cout), nn.ReLU(inplace=True)]


class ImageEncoder(nn.Module):
    """images (B, 3, S, S) float in [0, 1] -> codes (B, latent_dim)."""

    def __init__(self, config: EncoderConfig | None = None):
        super().__init__()
        self.config = config = config or EncoderConfig()
        layers: list[nn.Module] = []
        cin = 3
        for i, cout in enumerate(config.channels):
            layers += _conv(cin, cout, 2, config.groups)
            if i > 0:
                layers += _conv(cout, cout, 1, config.groups)
            cin = cout
        self.features = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Linear(cin, config.hidden), nn.ReLU(inplace=True),
                                  nn.Linear(config.hidden, config.latent_dim))
        self.register_buffer("code_mean", torch.zeros(config.latent_dim))
        self.register_buffer("code_std", torch.ones(config.latent_dim))

    def set_code_statistics(self, codes: torch.Tensor) -> None:
        """Standardise predictions by the (N, latent_dim) training codes."""
        self.code_mean.copy_(codes.mean(0))
        self.code_std.copy_(codes.std(0).clamp_min(1e-4))

    def normalize_codes(self, codes: torch.Tensor) -> torch.Tensor:
        """(B, D) codes -> the standardised codes the network regresses."""
        return (codes - self.code_mean) / self.code_std

    def forward_normalized(self, images: torch.Tensor) -> torch.Tensor:
        """(B, 3, S, S) -> standardised codes (B, D)."""
        x = self.features(images - 0.5)  # (B, C, S/32, S/32)
        return self.head(x.mean(dim=(2, 3)))  # (B, D)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """(B, 3, S, S) -> codes (B, D) in StructureNet's latent space."""
        return self.forward_normalized(images) * self.code_std + self.code_mean


def images_to_tensor(images: np.ndarray) -> torch.Tensor:
    """(B, S, S, 3) uint8 -> (B, 3, S, S) float32 in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float().div_(255.0)


def prepare_image(image: ImageInput, size: int) -> np.ndarray:
    """A path or array of any size and format -> (size, size, 3) uint8: RGB, object cropped
    (``load_photo``: InputError for an image of one colour, which shows no object)."""
    return crop_to_foreground(load_photo(image), size)


def resolve_weights(name_or_path: str | os.PathLike | None = None) -> Path:
    """A file path, or a bundled name (default ``image_encoder``) -> ``imaging/weights/<name>.pt``."""
    from structedit.pretrained import resolve_checkpoint

    return resolve_checkpoint(DEFAULT_WEIGHTS if name_or_path is None else name_or_path, "imaging", "image encoder weights")


def file_digest(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file (to tell which StructureNet weights an encoder was trained for)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def save_encoder(encoder: ImageEncoder, path: str | os.PathLike, target: dict[str, Any], half: bool = True,
                 **extra: Any) -> None:
    """Write the encoder's config, weights (float16 by default) and ``target`` (which StructureNet
    its codes belong to: {"structurenet": name or path, "sha256": digest of its weights file})."""
    save_checkpoint(path, checkpoint_dict(encoder, encoder.config.to_dict(), half=half, target=target, **extra))


def load_encoder(name_or_path: str | os.PathLike | None = None) -> tuple[ImageEncoder, dict[str, Any]]:
    """-> the encoder in eval mode and its checkpoint's other entries (``target``, ...)."""
    data = load_checkpoint(resolve_weights(name_or_path), "ImageEncoder")
    encoder = ImageEncoder(EncoderConfig.from_dict(data["config"]))
    encoder.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in data["model"].items()})
    meta = {k: v for k, v in data.items() if k not in ("model", "config")}
    return encoder.eval(), meta
