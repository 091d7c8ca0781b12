"""Self-describing model checkpoints and the bundled weights.

A checkpoint is one file written by ``torch.save`` of a plain dict that ``torch.load(path,
weights_only=True)`` reads back (no code runs on load):

- ``"model"``: the state dict (tensors, float32 or float16 for bundling),
- ``"config"``: the model's config as a plain dict (``Config.to_dict()``),
- ``"model_class"``: ``"StructEdit"`` or ``"StructureNet"`` (optional; checked when present),
- ``"format_version"``: 1 (optional),
- anything else the trainer keeps (``"optimizer"``, ``"step"``, ...) is ignored by ``from_pretrained``.

A name without a path separator and without a file of that name, such as ``"structedit_vae"``,
resolves to ``structedit/weights/<name>.pt`` inside the installed package.
"""
from __future__ import annotations

import dataclasses
import os
import pickle
from importlib import resources
from pathlib import Path
from typing import Any

import torch

from .atomic import atomic_path
from .errors import InputError

FORMAT_VERSION = 1
BUNDLED = ("structedit_vae", "structedit_ae", "structurenet_vae", "structurenet_ae",  # the synthetic world
           *(f"real_{category}_{model}" for category in ("chair", "table", "storage")  # real PartNet structures
             for model in ("structedit_vae", "structurenet_ae", "structurenet_vae")))


def resolve_checkpoint(name_or_path: str | os.PathLike, package: str = "structedit", what: str = "checkpoint") -> Path:
    """The file a path or a bundled name (``<package>/weights/<name>.pt``) refers to.

    FileNotFoundError if there is none. Every package of the toolkit resolves its weights here.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    name = str(name_or_path)
    if "/" not in name and os.sep not in name:
        bundled = resources.files(package) / "weights" / f"{name.removesuffix('.pt')}.pt"
        if bundled.is_file():
            return Path(str(bundled))
    known = ", ".join(BUNDLED) if package == "structedit" else f"the files in {package}/weights/"
    raise FileNotFoundError(f"no {what} {name}: not a file and not a bundled name ({known})")


def load_checkpoint(name_or_path: str | os.PathLike, model_class: str | None = None) -> dict[str, Any]:
    """Read a checkpoint dict (``weights_only``); ValueError if it is not one of ``model_class``."""
    path = resolve_checkpoint(name_or_path)
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # unpickling errors of every kind: not a (safe) checkpoint
        if "Unsupported global" in str(e):  # torch's messages run to many lines
            reason = "it holds objects other than tensors and plain data, refused by weights_only loading"
        elif isinstance(e, (pickle.UnpicklingError, KeyError)):  # a KeyError: the first byte read as a pickle opcode
            reason = "not a torch save file"
        elif "central directory" in str(e) or "zip archive" in str(e):
            reason = "not a complete zip archive: truncated or damaged"
        else:
            reason = (str(e).strip().splitlines() or [type(e).__name__])[0][:120]
        raise InputError(f"{path}: not a readable model checkpoint ({reason})") from None
    if not isinstance(data, dict) or "config" not in data or "model" not in data:
        raise InputError(f"{path}: not a model checkpoint (needs the keys 'config' and 'model')")
    found = data.get("model_class")
    if model_class is not None and found is not None and found != model_class:
        raise InputError(f"{path}: a {found} checkpoint, not {model_class}")
    return data


def checkpoint_dict(model: torch.nn.Module, config: dict, half: bool = False, **extra: Any) -> dict[str, Any]:
    """The checkpoint dict of a model (``half`` stores floating tensors as float16)."""
    state = {k: (v.detach().cpu().half() if half and v.is_floating_point() else v.detach().cpu())
             for k, v in model.state_dict().items()}
    return {"format_version": FORMAT_VERSION, "model_class": type(model).__name__, "config": config,
            "model": state, **extra}


def save_checkpoint(path: str | os.PathLike, data: dict[str, Any]) -> None:
    """Write a checkpoint dict atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        torch.save(data, tmp)


class ConfigDict:
    """``to_dict`` / ``from_dict`` for a config dataclass (unknown keys are a ValueError)."""

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]):
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{cls.__name__}: unknown settings {', '.join(unknown)}")
        return cls(**data)


class PretrainedMixin:
    """``save_pretrained`` / ``from_pretrained`` for a module built from ``config_class``."""

    config_class: type
    default_weights: str

    def save_pretrained(self, path: str | os.PathLike, half: bool = False) -> None:
        """Write config and weights to one file (``half``: float16 weights, for bundling)."""
        save_checkpoint(path, checkpoint_dict(self, self.config.to_dict(), half=half))

    @classmethod
    def from_pretrained(cls, name_or_path: str | os.PathLike | None = None):
        """Rebuild the model from a checkpoint file or a bundled name (default: ``default_weights``);
        returned in eval mode."""
        data = load_checkpoint(cls.default_weights if name_or_path is None else name_or_path, cls.__name__)
        model = cls(cls.config_class.from_dict(data["config"]))
        state = {k: v.float() if v.is_floating_point() else v for k, v in data["model"].items()}
        model.load_state_dict(state)
        return model.eval()
